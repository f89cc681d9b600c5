"""Fakes of the executive's robot, perception and planner, shared by the executive's unit tests (no
ROS): a scripted world, geometry and planner, shadow views, an event recorder, and one run."""

from typing import List

import numpy as np

from dual_arm_htn.config import load_world
from dual_arm_htn.executive.observer import PIECE_EVENTS, RunObserver
from dual_arm_htn.executive.robot import GripperOutcome
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.htn import engine
from dual_arm_htn.htn.geometry import MotionResult
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.belief import Belief
from dual_arm_htn.perception.book import Observation

SHAPES = ["triangle", "octagram", "hexagon"]
PICKER = tuple(f"picker_joint_{i}" for i in range(1, 8))
BOTH = PICKER + tuple(f"catcher_joint_{i}" for i in range(1, 8))
TRAJ = Trajectory(
    PICKER,
    (TrajectoryPoint((0.0,) * 7, (0.0,) * 7, 0.0), TrajectoryPoint((0.1,) * 7, (0.0,) * 7, 2.0)),
)
#: The insertions end elsewhere than the grasps (a view may depend on where the picker is).
INSERT = Trajectory(
    PICKER,
    (TrajectoryPoint((0.1,) * 7, (0.0,) * 7, 0.0), TrajectoryPoint((0.2,) * 7, (0.0,) * 7, 2.0)),
)
GRIPPER_S = 0.5
HOME = {a: tuple(load_world()["arms"][a]["home"]) for a in ("picker", "catcher")}


class FakeWorld:
    """Three green pieces; `truth` maps blob -> shape; the perception mislabels blobs 1 and 2.

    The world keeps what no robot could tell (which release was a mistake) for the test to check.
    ``misalign`` holds blobs whose next release at their own cavity does not fit (once each).
    """

    def __init__(self, misalign=(), pieces=("0", "1", "2")):
        self.truth = {"0": "triangle", "1": "octagram", "2": "hexagon"}
        self.on_table = list(pieces)
        self.held = ""
        self.target = ""
        self.cavity = ""
        self.t = 100.0  # the clock does not start at 0
        self.q = dict(HOME)
        self.mistakes = 0
        self.inserted: List[str] = []
        self.misalign = set(misalign)
        self.trajectories: List[Trajectory] = []
        self.view = None  # what the camera sees past the arms (None: everything)
        self.put_downs: List[str] = []  # blobs put down on the table (not at the sphere)

    # Robot
    def now(self):
        return self.t

    def joints(self):
        return dict(self.q)

    def execute(self, traj):
        self.trajectories.append(traj)
        self.t += traj.duration
        end = traj.end
        if len(traj.joint_names) == 14:
            self.q = {"picker": tuple(end[:7]), "catcher": tuple(end[7:])}
        elif traj.joint_names[0].startswith("picker"):
            self.q["picker"] = tuple(end)
        return True, ""

    def gripper(self, command):
        self.t += GRIPPER_S
        if command == "close":
            self.held = self.target
            self.on_table.remove(self.target)
            return GripperOutcome(True, holding=True)
        blob, self.held = self.held, ""
        if not blob:
            return GripperOutcome(True)  # opening an empty gripper
        if self.cavity is None:  # put down on the table (FakeDomain's release)
            self.put_down(blob)
            return GripperOutcome(True)
        if self.truth[blob] != self.cavity:
            self.mistakes += 1
            self.on_table.append(blob)  # falls back to the table
        elif blob in self.misalign:
            self.misalign.discard(blob)
            self.on_table.append(blob)
        else:
            self.inserted.append(blob)
        return GripperOutcome(True)

    def put_down(self, blob):
        """A held piece let go over the table lies there again (where it was)."""
        self.put_downs.append(blob)
        self.on_table.append(blob)

    # Perception: blob 1 (octagram) looks like a hexagon from the ceiling, and 2 like an octagram.
    def observe(self):
        rows = sorted(
            b for b in self.on_table if self.view is None or self.view.sees(self.q, blob_at(b))
        )
        table = {"0": [0.9, 0.2, 0.2], "1": [0.2, 0.5, 0.7], "2": [0.2, 0.7, 0.5]}
        S = np.array([table[r] for r in rows]).reshape(len(rows), 3)
        blobs = [{"id": r, "colour": "green", "position": blob_at(r)} for r in rows]
        return Observation(blobs, rows, list(SHAPES), S)

    def in_view(self, spot):
        return self.view is None or self.view.sees(self.q, spot)

    def examine(self, blob):
        return {s: (0.95 if s == self.truth[blob] else 0.2) for s in SHAPES}


class TippedWorld(FakeWorld):
    """``tipped`` lies on its side until it is put down: held so, its close view fits no shape
    (every similarity 0.05) or, with ``looks_like``, sees it best as that shape (0.9, the others
    0.3), and it fits no cavity; put down on the table, it lies flat and is seen and held as the
    others. Every release at the sphere is recorded in ``releases`` (blob, cavity)."""

    def __init__(self, tipped="0", looks_like="", **kw):
        super().__init__(**kw)
        self.tipped = {tipped}
        self.looks_like = looks_like
        self.releases: List[tuple] = []

    def examine(self, blob):
        if blob not in self.tipped:
            return super().examine(blob)
        if not self.looks_like:
            return {s: 0.05 for s in self.truth.values()}
        return {s: (0.9 if s == self.looks_like else 0.3) for s in self.truth.values()}

    def gripper(self, command):
        if command == "open" and self.held and self.cavity is not None:
            self.releases.append((self.held, self.cavity))
            if self.held in self.tipped:
                self.t += 0.5
                blob, self.held = self.held, ""
                self.on_table.append(blob)  # does not go in, falls back
                return super().gripper("open")  # (nothing held now: an empty opening)
        return super().gripper(command)

    def put_down(self, blob):
        super().put_down(blob)
        self.tipped.discard(blob)


def blob_at(blob):
    """Where a blob lies on the table (and falls back to)."""
    return (0.5, 0.1 * int(blob), 0.7)


class FakeGeometry:
    """Plans every motion as a 3 s straight line."""

    def plan(self, arm, start, goal=None, goal_poses=None, other_joints=None):
        pts = (
            TrajectoryPoint(tuple(start), (0.0,) * 14, 0.0),
            TrajectoryPoint(tuple(goal), (0.0,) * 14, 3.0),
        )
        return MotionResult(True, duration=3.0, trajectory=Trajectory(BOTH, pts))

    def update_scene(self, pieces):
        pass


class FakeDomain:
    """The domain's scene sync, and its ``tool_ready`` with a piece held (m11: put it down on the
    table, one 2 s step): the release tells the world the piece goes to the table."""

    def __init__(self, world=None):
        self.world = world
        self.domain = engine.Domain()
        self.domain.method("tool_ready", "m11", self._m11)
        self.domain.operator("release", self._release)

    def sync_scene(self, state):
        pass

    def _m11(self, state):
        if state.holding is None:
            return "nothing to put down"
        return [("release", state.holding)]

    def _release(self, state, blob):
        new = state.copy()
        new.holding, new.cost = None, state.cost + 2.5
        if self.world is not None:
            self.world.cavity = None
        segs = [
            Segment("trajectory", "picker", TRAJ, duration=2.0),
            Segment("gripper", command="open", duration=0.5),
        ]
        return new, Step("release", (blob,), "picker", 2.5, blob, segs)


class FakePlanner:
    """Plans the first row's argmax; with `examine` it adds the examination segment."""

    def __init__(self, world: FakeWorld, examine: bool, geometry=None):
        self.world = world
        self.examine = examine
        self.geometry = geometry
        self.calls = 0
        self.states = []

    def domain(self, strategy):
        return FakeDomain(self.world)

    def examination_passes(self, belief: Belief, blob, shape):
        return belief.best(blob) == shape and belief.s(blob, shape) > 0.6

    def plan_next(self, state, strategy, pieces=None, rng=None):
        self.calls += 1
        self.states.append(state)
        blob = state.holding or (pieces or state.pieces())[0]
        shape = state.best_shape(blob)
        self.world.target = blob
        self.world.cavity = shape
        steps = []
        if state.holding is None:
            steps.append(
                Step(
                    "pick",
                    (blob,),
                    "picker",
                    2.5,
                    blob,
                    [
                        Segment("trajectory", "picker", TRAJ, duration=2.0),
                        Segment("gripper", command="close", duration=0.5),
                    ],
                )
            )
        # m14: a blob verified as this shape (a held piece after its close look) is not looked at.
        looked = state.verified.get(blob) == shape
        if self.examine and not looked and (strategy != "C" or blob in state.must_examine):
            steps.append(
                Step(
                    "examine",
                    (blob, shape),
                    "",
                    1.0,
                    blob,
                    [Segment("dwell", seconds=1.0), Segment("examine", blob=blob, shape=shape)],
                )
            )
        steps.append(
            Step(
                "insert",
                (blob, shape),
                "picker",
                2.5,
                blob,
                [
                    Segment("trajectory", "picker", INSERT, duration=2.0),
                    Segment("gripper", command="open", duration=0.5),
                ],
            )
        )
        return Plan(
            True,
            strategy=strategy,
            order=[blob],
            shapes={blob: shape},
            steps=steps,
            total_cost=sum(s.cost for s in steps),
        )


class ShadowView:
    """An arm hides the spot of blob 0 unless both arms are home."""

    SPOT = (0.5, 0.0, 0.7)

    def sees(self, joints, spot):
        home = all(np.allclose(joints[a], HOME[a]) for a in HOME)
        return home or not np.allclose(spot, self.SPOT)


class InsertShadowView(ShadowView):
    """The picker, where it inserts, hides the spot of blob 0."""

    def sees(self, joints, spot):
        return not (np.allclose(joints["picker"], 0.2) and np.allclose(spot, self.SPOT))


class Recorder(RunObserver):
    """Records every call the executive makes to its observers."""

    def __init__(self):
        self.calls = []

    def observed(self, observation, belief):
        rows, cols, S = belief
        assert S.shape == (len(rows), len(cols))
        self.calls.append(("observed", tuple(rows)))

    def planned(self, plan):
        self.calls.append(("planned", plan.order[0]))

    def step_started(self, plan, index):
        self.calls.append(("step_started", plan.steps[index].op))

    def step_finished(self, plan, index, ok):
        self.calls.append(("step_finished", plan.steps[index].op, ok))

    def piece(self, blob, event):
        assert event in PIECE_EVENTS
        self.calls.append(("piece", blob, event))

    def finished(self, metrics):
        self.calls.append(("finished", metrics))


def run_executive(strategy, examine, world=None, **kw):
    w = world or FakeWorld()
    planner = FakePlanner(w, examine, kw.pop("geometry", None))
    events: List[tuple] = []
    ex = Executive(
        w,
        w,
        planner,
        realise=None,
        progress=lambda ph, piece, msg, m: events.append((ph, piece, msg)),
        **kw,
    )
    return ex.run("fake", strategy, 0), w, events
