"""The executive's loop with fake robot, perception and planner: counting and belief bookkeeping."""

from typing import List

import numpy as np
import pytest

from dual_arm_htn.executive.observer import PIECE_EVENTS, RunObserver
from dual_arm_htn.executive.robot import GripperOutcome
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.belief import Belief
from dual_arm_htn.perception.book import RULED_OUT, BeliefBook, Observation

SHAPES = ["triangle", "octagram", "hexagon"]
TRAJ = Trajectory(
    tuple(f"picker_joint_{i}" for i in range(1, 8)),
    (TrajectoryPoint((0.0,) * 7, (0.0,) * 7, 0.0), TrajectoryPoint((0.1,) * 7, (0.0,) * 7, 2.0)),
)


class FakeWorld:
    """Three green pieces; `truth` maps blob -> shape; the perception mislabels blob 1."""

    def __init__(self):
        self.truth = {"0": "triangle", "1": "octagram", "2": "hexagon"}
        self.on_table = ["0", "1", "2"]
        self.held = ""
        self.target = ""
        self.picked_from = {}

    # Robot
    def joints(self):
        return {"picker": (0.0,) * 7, "catcher": (0.0,) * 7}

    def execute(self, traj):
        return True, "", traj.duration

    def dwell(self, seconds):
        return True, ""

    def gripper(self, command):
        if command == "close":
            self.held = self.target
            self.on_table.remove(self.target)
            return GripperOutcome(True, held=self.held, duration=0.5)
        blob, self.held = self.held, ""
        if self.truth[blob] == self.cavity:
            return GripperOutcome(True, inserted=blob, duration=0.5)
        self.on_table.append(blob)  # falls back to the table
        return GripperOutcome(True, mistake=True, duration=0.5)

    # Perception: blob 1 (octagram) looks like a hexagon from the ceiling, and 2 like an octagram.
    def observe(self):
        rows = sorted(self.on_table)
        table = {"0": [0.9, 0.2, 0.2], "1": [0.2, 0.5, 0.7], "2": [0.2, 0.7, 0.5]}
        S = np.array([table[r] for r in rows])
        blobs = [{"id": r, "colour": "green", "position": (0.5, 0.2, 0.7)} for r in rows]
        return Observation(blobs, rows, list(SHAPES), S)

    def examine(self, blob):
        return {s: (0.95 if s == self.truth[blob] else 0.2) for s in SHAPES}


class FakePlanner:
    """Plans the first row's argmax; with `examine` it adds the examination segment."""

    geometry = None

    def __init__(self, world: FakeWorld, examine: bool):
        self.world = world
        self.examine = examine
        self.calls = 0

    def examination_passes(self, belief: Belief, blob, shape):
        return belief.best(blob) == shape and belief.s(blob, shape) > 0.6

    def plan_next(self, state, strategy, rng=None):
        self.calls += 1
        blob = state.holding or state.pieces()[0]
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
        if self.examine:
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
                    Segment("trajectory", "picker", TRAJ, duration=2.0),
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


def _run(strategy, examine):
    w = FakeWorld()
    planner = FakePlanner(w, examine)
    events: List[str] = []
    ex = Executive(w, w, planner, realise=None, progress=lambda ph, *_: events.append(ph))
    return ex.run("fake", strategy, 0), w, events


def test_believing_the_ceiling_makes_mistakes_then_recovers():
    res, w, events = _run("A", examine=False)
    m = res.metrics
    assert res.solved, res.reason
    assert m.inserted == m.pieces == 3
    assert m.mistakes >= 1  # blob 1 is tried in the hexagon cavity first
    assert m.replans is None  # automata have no planner to re-plan
    assert "replan" in events


def test_examining_replaces_mistakes_by_replans():
    res, w, _ = _run("D", examine=True)
    m = res.metrics
    assert res.solved, res.reason
    assert m.mistakes == 0
    assert m.replans >= 1
    assert len(res.replan_times) == m.replans
    # exec time is the sum of what the fake robot reported: 3 pieces, each pick 2.5 + dwell 1 +
    # insert 2.5, plus the repeated examination and insertion segments after a re-plan.
    assert m.exec_s >= 3 * 6.0


def test_belief_book_deletes_inserted_columns_and_rules_out_mistakes():
    obs = Observation(
        [{"id": "0"}, {"id": "1"}],
        ["0", "1"],
        list(SHAPES),
        np.array([[0.9, 0.2, 0.3], [0.1, 0.5, 0.7]]),
    )
    book = BeliefBook(
        inserted_shapes=["triangle"],
        ruled_out={"1": ["hexagon"]},
        examined={"0": {"triangle": 0.1, "octagram": 0.9, "hexagon": 0.2}},
    )
    blobs, S = book.similarity(obs)
    assert S["cols"] == ["octagram", "hexagon"]
    data = np.array(S["data"]).reshape(2, 2)
    assert data[0].tolist() == [0.9, 0.2]  # examined row wins over the ceiling's
    assert data[1, 1] == pytest.approx(RULED_OUT)
    assert [b["id"] for b in blobs] == ["0", "1"]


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
        self.calls.append(("finished", metrics["inserted"]))


def test_observers_hear_every_event_in_order():
    w = FakeWorld()
    rec = Recorder()
    ex = Executive(w, w, FakePlanner(w, examine=True), realise=None, observers=[rec])
    res = ex.run("fake", "D", 0)
    assert res.solved, res.reason
    names = [c[0] for c in rec.calls]
    assert names[0] == "observed" and names[-1] == "finished"
    assert rec.calls[-1] == ("finished", 3)
    assert names.count("step_started") == names.count("step_finished")
    # Every step that starts finishes before the next starts.
    opened = 0
    for c in rec.calls:
        opened += {"step_started": 1, "step_finished": -1}.get(c[0], 0)
        assert opened in (0, 1)
    events = {(c[1], c[2]) for c in rec.calls if c[0] == "piece"}
    for blob in ("0", "1", "2"):
        assert {(blob, "picked"), (blob, "examined"), (blob, "inserted")} <= events
    # A failed examination ends its step not ok, and the plan with it.
    assert ("step_finished", "examine", False) in rec.calls
    assert names.index("planned") > names.index("observed")


def test_an_unknown_segment_kind_stops_the_run_with_a_reason():
    w = FakeWorld()
    planner = FakePlanner(w, examine=False)
    plan_next = planner.plan_next

    def odd_plan(state, strategy, rng=None):
        plan = plan_next(state, strategy, rng)
        plan.steps[0].segments.insert(0, Segment("teleport"))
        return plan

    planner.plan_next = odd_plan
    res = Executive(w, w, planner, realise=None).run("fake", "D", 0)
    assert not res.solved
    assert "unknown segment kind 'teleport'" in res.reason
    assert res.metrics.inserted == 0
