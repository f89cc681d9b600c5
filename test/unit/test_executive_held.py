"""A piece in the hand after a close look (no ROS): the shape it is inserted as, and the wrist turn
that aligns it kept through the motions computed at execution time (strategies A-C)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from _executive_fixtures import HOME, PICKER, FakePlanner, FakeWorld

from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.htn.geometry import Pose
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.belief import Belief
from dual_arm_htn.perception.book import DOUBT, BeliefBook, Observation


def _belief(S):
    return Belief.from_similarity(S["rows"], S["cols"], np.reshape(S["data"], (len(S["rows"]), -1)))


def test_a_held_piece_is_the_shape_its_close_look_saw_whatever_the_table_rows_say():
    """Blob 1 is held; its close look says octagram (not the hexagon it was examined as). Blob 0 on
    the table looks like either from the ceiling, its hexagon doubted by a release that did not go
    in: through the scaling it claims the octagram, and would turn the held piece into the
    hexagon."""
    obs = Observation([{"id": "0"}], ["0"], ["octagram", "hexagon"], np.array([[1.0, 1.0]]))
    book = BeliefBook()
    book.did_not_go_in("0", "hexagon")
    book.examined["1"] = {"triangle": 0.05, "octagram": 0.9, "hexagon": 0.3}
    _, S = book.similarity(obs, held="1")
    belief = _belief(S)
    assert belief.best("1") == "octagram"
    assert belief.best("0") == "hexagon"  # the one left for the table piece
    # On the table (not held) the same close row is weighed against the others as it is.
    _, S = book.similarity(
        Observation([{"id": "0"}, {"id": "1"}], ["0", "1"], obs.cols, np.ones((2, 2)))
    )
    data = np.reshape(S["data"], (2, 2))
    assert data[1].tolist() == [0.9, 0.3] and data[0, 1] == DOUBT


# ---- the in-hand turn through symbolic steps -------------------------------------------------------

#: Where the fake symbolic steps take the picker (joint 7 last); the close look's tool yaw is 0.
PICK_Q, LOOK_Q = (0.1,) * 6 + (0.4,), (0.2,) * 6 + (0.0,)
HOME_Q, INSERT_Q = tuple(HOME["picker"]), (0.3,) * 6 + (0.5,)
LOOK = Pose((0.5, 0.3, 1.85), (0.0, 0.0, 0.0, 1.0))
VIEW_YAW_DEG = 20.0  # the close view's mirrored footprint: the piece sits at -20 deg in the hand


class LookingWorld(FakeWorld):
    """One triangle; its close view also says how it sits in the hand."""

    def examine(self, blob):
        return super().examine(blob), math.radians(VIEW_YAW_DEG)


class SymbolicPlanner(FakePlanner):
    """Strategy C's kind of plan: every step symbolic, its motions computed at execution time."""

    def plan_next(self, state, strategy, pieces=None, rng=None):
        blob = state.holding or state.pieces()[0]
        self.world.target, self.world.cavity = blob, "triangle"
        yaws = {"shape": "triangle", "piece_yaw": 0.3, "grasp_yaw": 0.3}

        def step(op, args, **spec):
            return Step(op, args, "picker", 1.0, blob, symbolic=True, spec=spec)

        steps = [
            step("pick", (blob,), to=PICK_Q, gripper="close", **yaws),
            step("examine", (blob, "triangle"), to=LOOK_Q, look=(blob, "triangle"), look_pose=LOOK),
            step("move_j_one", ("picker", "home"), to=HOME_Q),
            step("insert", (blob, "triangle"), to=INSERT_Q, gripper="open"),
        ]
        return Plan(True, strategy=strategy, order=[blob], shapes={blob: "triangle"}, steps=steps)


def fake_realise(step, joints, geometry):
    """A straight line from the joints to the step's target, then its gripper command or look."""
    spec = step.spec
    pts = (
        TrajectoryPoint(tuple(joints["picker"]), (0.0,) * 7, 0.0),
        TrajectoryPoint(tuple(spec["to"]), (0.0,) * 7, 2.0),
    )
    segs = [Segment("trajectory", "picker", Trajectory(PICKER, pts), duration=2.0)]
    if "gripper" in spec:
        segs.append(Segment("gripper", command=spec["gripper"], duration=0.5))
    if "look" in spec:
        segs.append(Segment("examine", blob=spec["look"][0], shape=spec["look"][1]))
    return replace(step, segments=segs, symbolic=False)


def test_the_in_hand_turn_is_kept_by_the_motions_computed_at_execution_time():
    """C's close look measures the triangle 20 deg off in the hand and the wrist turns by -20 deg;
    the way home and the insertion are computed after that from the joints: they must keep the
    turn (a joint-space move home would undo it), each starting where the last one ended."""
    w = LookingWorld(pieces=("0",))
    planner = SymbolicPlanner(w, examine=True)
    res = Executive(w, w, planner, realise=fake_realise).run("fake", "C", 0)
    assert res.solved and w.inserted == ["0"], res.reason
    turn = math.radians(-VIEW_YAW_DEG)
    ends = [t.end[6] for t in w.trajectories]
    # pick, look, the wrist's turn, home, insert
    assert ends == pytest.approx(
        [PICK_Q[6], LOOK_Q[6], LOOK_Q[6] + turn, HOME_Q[6] + turn, INSERT_Q[6] + turn]
    )
    for a, b in zip(w.trajectories, w.trajectories[1:]):
        assert b.points[0].positions == pytest.approx(a.end)
    assert w.trajectories[3].end[:6] == pytest.approx(HOME_Q[:6])  # only the wrist differs


def test_a_close_look_that_is_not_decisive_is_weighed_with_the_table_rows():
    obs = Observation([{"id": "0"}], ["0"], ["octagram", "hexagon"], np.array([[1.0, 1.0]]))
    book = BeliefBook()
    book.did_not_go_in("0", "hexagon")
    book.examined["1"] = {"octagram": 0.55, "hexagon": 0.45}  # below the bar, and close
    _, S = book.similarity(obs, held="1")
    assert np.reshape(S["data"], (2, 2))[1].tolist() == [0.55, 0.45]
