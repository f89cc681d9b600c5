"""The step log: every step timed on the robot's clock, the breakdown by step kind and the
prediction error of the plan costs (no ROS)."""

import json

import pytest

from dual_arm_htn.benchmark.steps import errors, read_run, summary
from dual_arm_htn.executive.step_log import StepLog, breakdown, step_kind
from dual_arm_htn.htn.plan import Plan, Step


class Clock:
    """A clock the test advances by hand."""

    def __init__(self):
        self.t = 10.0

    def __call__(self):
        return self.t


def _run(tmp_path):
    clock = Clock()
    log = StepLog(clock, tmp_path / "steps.jsonl")
    plan = Plan(
        True,
        steps=[
            Step("move_j_one", ("picker", ("pre-grasp", "0")), "picker", 4.0, piece="0"),
            Step("pick", ("0",), "picker", 2.0, piece="0"),
            Step("move_j_both", (("home",), ("home",)), "both", 5.0, piece="0"),
        ],
        order=["0"],
    )
    log.observed(None, None)
    log.planned(plan)
    for i, executed in enumerate((4.1, 1.5, 5.0)):
        log.step_started(plan, i)
        clock.t += executed
        log.step_finished(plan, i, True)
        clock.t += 1.0  # something between the steps (e.g. the arms clearing the view)
    log.piece("0", "inserted")
    log.finished({})
    return log


def test_steps_are_timed_on_the_clock_and_written(tmp_path):
    log = _run(tmp_path)
    steps = [r for r in log.records if r["event"] == "step"]
    assert [s["executed"] for s in steps] == pytest.approx([4.1, 1.5, 5.0])
    assert [s["expected"] for s in steps] == [4.0, 2.0, 5.0]
    assert steps[0]["t0"] == pytest.approx(10.0) and steps[0]["plan"] == 1
    written = [json.loads(x) for x in (tmp_path / "steps.jsonl").read_text().splitlines()]
    assert written == log.records


def test_breakdown_by_kind_with_the_time_between_steps(tmp_path):
    log = _run(tmp_path)
    assert step_kind(log.records[2]) == "move_j_one picker"
    b = breakdown(log.records)
    assert b["move_j_one picker"] == {"n": 1, "executed": pytest.approx(4.1), "expected": 4.0}
    assert b["pick"]["executed"] == pytest.approx(1.5)
    # Three steps of 10.6 s in a span of 13.6 s: 3 s between them.
    assert b["between"]["executed"] == pytest.approx(3.0)


def test_prediction_error_distribution(tmp_path):
    _run(tmp_path)
    (tmp_path / "metrics.json").write_text(json.dumps({"exec_s": 13.6}))
    run = read_run(tmp_path)
    rel = [e["rel"] for e in errors(run["records"])]
    assert rel == pytest.approx([0.025, -0.25, 0.0])
    out = summary([run])
    assert out["error"]["steps"] == 3
    assert out["error"]["within_5pct"] == pytest.approx(2 / 3, abs=1e-3)
    assert out["error"]["max_abs_rel"] == pytest.approx(0.25)
    assert out["error_by_kind"]["pick"]["mean_rel"] == pytest.approx(-0.25)


def test_the_step_log_compares_each_motion_with_the_fastest_move_between_its_ends():
    from dual_arm_htn.executive.step_log import StepLog
    from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint

    pts = (
        TrajectoryPoint((0.0, 0.0), (0.0, 0.0), 0.0),
        TrajectoryPoint((0.5, 1.5), (0.0, 0.0), 2.5),
        TrajectoryPoint((0.25, 3.0), (0.0, 0.0), 5.0),
    )
    seg = Segment("trajectory", "picker", trajectory=Trajectory(("a", "b"), pts), duration=5.0)
    step = Step("move_j_one", ("picker", "home"), "picker", 5.0, segments=[seg])
    plan = Plan(True, steps=[step], order=[])
    clock = iter([0.0, 5.0]).__next__
    log = StepLog(clock)
    log.step_started(plan, 0)
    log.step_finished(plan, 0, True)
    # The slowest joint moves 3 rad: 1 s up to 1 rad/s, 2 s at it, 1 s down (joint_limits.yaml).
    assert log.records[-1]["motions"] == [
        {"arms": "picker", "points": 3, "duration": 5.0, "bound": 4.0}
    ]
