"""The arms' motions stepped together (no ROS): start times, concurrency, preemption, tolerances,
and the gripper working while an arm moves."""

import numpy as np
import pytest

from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim import trajectory as tr
from dual_arm_htn.sim.world import SimError

STILL = 1e-6  # rad: an arm that holds still moves less than this


def run(w, limit=20000):
    """Step until nothing is going on; every outcome by arm (the gripper's under "gripper")."""
    out = {}
    for _ in range(limit):
        for o in w.tick():
            out[getattr(o, "arm", "gripper")] = o
        if not w.busy():
            return out
    raise AssertionError("still busy")


def move(w, arm, delta, **kw):
    q0 = w.joint_positions(arm)
    return ref.joint_move(q0, q0 + np.asarray(delta), **kw)


def test_two_motions_with_the_same_future_start_begin_in_the_same_step(fresh):
    w = fresh
    start = w.sim_time + 0.3
    w.start_motion("picker", w.arm_joints["picker"], move(w, "picker", [0.3] + [0] * 6), start)
    w.start_motion("catcher", w.arm_joints["catcher"], move(w, "catcher", [0.5] + [0] * 6), start)
    q0 = {a: w.joint_positions(a) for a in ("picker", "catcher")}
    began = {}
    while w.busy():
        t = w.sim_time
        w.tick()
        for a in q0:
            if a not in began and np.abs(w.joint_positions(a) - q0[a]).max() > STILL:
                began[a] = t  # the step that starts at t moved it
    assert began["picker"] == began["catcher"]
    assert abs(began["picker"] - start) <= w.dt / 2 + 1e-9


def test_motions_of_different_lengths_run_at_once_and_end_on_their_own(fresh):
    w = fresh
    short = move(w, "picker", [0.2, 0.2, 0, 0, 0, 0, 0])
    long = move(w, "catcher", [-0.8, 0.4, 0, -0.4, 0, 0, 0])
    t0 = w.sim_time
    w.start_motion(
        "picker", w.arm_joints["picker"][::-1], [(t, q[::-1], v[::-1]) for t, q, v in short]
    )
    w.start_motion("catcher", w.arm_joints["catcher"], long)
    out = run(w)
    assert out["picker"].status == tr.SUCCEEDED and out["catcher"].status == tr.SUCCEEDED
    assert abs(out["picker"].duration - short[-1][0]) < 0.05
    assert abs(out["catcher"].duration - long[-1][0]) < 0.05
    assert abs(w.sim_time - t0 - long[-1][0]) < 0.05  # together: as long as the longer one
    assert np.abs(w.joint_positions("picker") - short[-1][1]).max() < 0.01


def test_a_new_motion_preempts_the_arms_old_one(fresh):
    w = fresh
    w.start_motion("picker", w.arm_joints["picker"], move(w, "picker", [0.6] + [0] * 6))
    for _ in range(120):
        w.tick()
    old = w.start_motion("picker", w.arm_joints["picker"], move(w, "picker", [-0.1] + [0] * 6))
    assert old.status == tr.CANCELLED and "preempted" in old.error
    assert abs(old.duration - 120 * w.dt) < 1e-6
    assert run(w)["picker"].status == tr.SUCCEEDED


def test_a_start_in_the_past_skips_what_is_already_past(fresh):
    w = fresh
    pts = move(w, "picker", [0.4] + [0] * 6)
    w.start_motion("picker", w.arm_joints["picker"], pts, start=w.sim_time - 0.5)
    t0 = w.sim_time
    out = run(w)["picker"]
    assert out.status == tr.SUCCEEDED
    assert abs((w.sim_time - t0) - (pts[-1][0] - 0.5)) < 0.05
    assert abs(out.duration - pts[-1][0]) < 0.05  # counted from its start time


def test_path_tolerance_breaks_with_the_joint_named(fresh):
    w = fresh
    # A step of 0.3 rad in 0.1 s: far faster than the motors follow.
    q0 = w.joint_positions("picker")
    pts = [(0.0, q0, None), (0.1, q0 + np.array([0.3] + [0] * 6), None)]
    tol = tr.Tolerances.defaults(w.params["control"]).overridden(
        w.arm_joints["picker"], {"picker_joint_1": (0.001, 0.0)}, {}, 0.0
    )
    w.start_motion("picker", w.arm_joints["picker"], pts, tolerances=tol)
    out = run(w)["picker"]
    assert out.status == tr.PATH_TOLERANCE and "picker_joint_1" in out.error, out
    assert out.duration < 0.1


def test_goal_tolerance_breaks_after_the_goal_time(fresh):
    w = fresh
    tol = tr.Tolerances.defaults(w.params["control"]).overridden(
        w.arm_joints["picker"], {}, {n: (1e-9, 0.0) for n in w.arm_joints["picker"]}, 0.2
    )
    pts = move(w, "picker", [0.3] + [0] * 6)
    w.start_motion("picker", w.arm_joints["picker"], pts, tolerances=tol)
    out = run(w)["picker"]
    assert out.status == tr.GOAL_TOLERANCE and "did not arrive" in out.error
    assert abs(out.duration - (pts[-1][0] + 0.2)) < 2 * w.dt


def test_a_collision_stops_only_the_arm_in_it(fresh):
    w = fresh
    # The picker swings down through the table; the catcher moves on.
    w.start_motion(
        "picker",
        w.arm_joints["picker"],
        ref.joint_move(w.joint_positions("picker"), [0, 1.9] + [0] * 5),
    )
    w.start_motion("catcher", w.arm_joints["catcher"], move(w, "catcher", [0.4] + [0] * 6))
    out = run(w)
    assert out["picker"].status == tr.PATH_TOLERANCE and "table" in out["picker"].error
    assert out["catcher"].status == tr.SUCCEEDED


def test_wrong_joints_and_bad_tolerances_are_refused(fresh):
    w = fresh
    with pytest.raises(tr.JointNamesError):
        w.start_motion("picker", w.arm_joints["catcher"], move(w, "catcher", [0.1] * 7))
    with pytest.raises(SimError, match="limits"):
        w.start_motion("picker", w.arm_joints["picker"], [(1.0, [0, 0, 0, 3.5, 0, 0, 0], None)])
    base = tr.Tolerances.defaults(w.params["control"])
    with pytest.raises(SimError, match="not a joint"):
        base.overridden(w.arm_joints["picker"], {"elbow": (0.1, 0.0)}, {}, 0.0)
    with pytest.raises(SimError, match="finite"):
        base.overridden(w.arm_joints["picker"], {}, {"picker_joint_2": (float("nan"), 0)}, 0.0)
    assert not w.busy()


def test_tolerances_follow_control_msgs_conventions(world):
    base = tr.Tolerances.defaults(world.params["control"])
    names = world.arm_joints["picker"]
    t = base.overridden(
        names, {"picker_joint_2": (0.05, -1.0)}, {"picker_joint_3": (-1.0, 0.2)}, 1.5
    )
    assert t.path_position[1] == 0.05 and np.isinf(t.path_position[0])  # default: unchecked
    assert np.isinf(t.path_velocity[1])
    assert np.isinf(t.goal_position[2]) and t.goal_position[0] == base.goal_position[0]
    assert t.goal_velocity[2] == 0.2 and t.goal_time == 1.5
    assert base.overridden(names, {}, {}, 0.0).goal_time == base.goal_time


def test_the_gripper_closes_while_the_other_arm_moves(fresh):
    w = fresh
    w.start_motion("catcher", w.arm_joints["catcher"], move(w, "catcher", [0.4] + [0] * 6))
    w.start_gripper("close")
    with pytest.raises(SimError, match="still"):
        w.start_gripper("open")
    out = run(w)
    assert out["gripper"].success and abs(out["gripper"].duration - 0.5) < 1e-6
    assert out["catcher"].status == tr.SUCCEEDED
    # The blocking calls refuse while something is going on.
    w.start_motion("catcher", w.arm_joints["catcher"], move(w, "catcher", [-0.1] + [0] * 6))
    ok, err, _ = w.execute(w.arm_joints["picker"], move(w, "picker", [0.1] + [0] * 6))
    assert not ok and "busy" in err
    run(w)
