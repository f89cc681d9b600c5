"""A motion's reference where it starts (no ROS): a trajectory checked from the measured state is
started from where the arm's motors hold it, the difference (the motors' steady-state error under
load) blended out within the joint limits, so that what the joints do stays within them."""

import numpy as np

from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim import trajectory as tr
from dual_arm_htn.sim.safety import SafetyMonitor, load_limits

DT = 1.0 / 240.0
AMAX = 1.0  # rad/s^2: the WAM's acceleration limit of config/joint_limits.yaml
#: A loaded joint rests this far (rad) short of its held target: twice the largest gap measured
#: in whole runs (2.7e-4 rad), the error the reference must not turn into a jolt.
SETTLE_GAP = 5e-4


def spline(points):
    """The arrays :func:`sample_reference` takes, from ``(t, q, qd)`` points."""
    times = np.array([p[0] for p in points])
    return (
        times,
        [np.asarray(p[1], float) for p in points],
        [np.asarray(p[2], float) for p in points],
    )


def accelerations(ref_qd, start_qd=0.0):
    """The reference's accelerations between ticks (rad/s^2), from rest at the start."""
    qd = np.vstack([np.full((1, ref_qd.shape[1]), start_qd), ref_qd])
    return np.diff(qd, axis=0) / DT


def test_a_held_start_is_blended_out_within_the_acceleration_limit():
    # A move timed at the limit, sampled every 50 ms (the planner's points are 0.1-0.3 s apart),
    # that starts SETTLE_GAP from where the arm is held.
    q0 = np.array([0.1, -0.4, 0.0, 2.2, -1.57, -0.2, 0.2])
    times, qs, vs = spline(ref.joint_move(q0, q0 + [0.6, 0.3, 0, -0.4, 0.5, 0.2, -0.3], dt=0.05))
    held = q0 + SETTLE_GAP * np.array([1, -1, 1, -1, -1, 1, -1])
    plain_q, plain_qd = tr.sample_reference(times, qs, vs, DT)
    ref_q, ref_qd = tr.sample_reference(times, qs, vs, DT, start=held)
    # It leaves the held target without a jump and ends at the goal, at rest.
    assert np.abs(ref_q[0] - held).max() < 0.01 * DT
    np.testing.assert_allclose(ref_q[-1], qs[-1], atol=1e-12)
    np.testing.assert_allclose(ref_qd[-1], 0.0, atol=1e-12)
    # Its accelerations are the trajectory's and at most START_BLEND_ACCELERATION more, while the
    # first segment taking up the gap at once would add 6 gap / h^2 (1.2 rad/s^2 here).
    extra = np.abs(accelerations(ref_qd) - accelerations(plain_qd)).max()
    assert extra <= tr.START_BLEND_ACCELERATION * 1.01
    start = slice(0, int(0.05 / DT))  # the first segment: the trajectory accelerates at AMAX
    assert np.abs(accelerations(ref_qd)[start]).max() <= AMAX + tr.START_BLEND_ACCELERATION
    # It follows the planned motion within the gap, and exactly once the blend is over.
    assert np.abs(ref_q - plain_q).max() <= SETTLE_GAP + 1e-12
    span = tr.start_blend(held - qs[0], times[-1])
    after = np.arange(1, len(ref_q) + 1) * DT >= span
    np.testing.assert_allclose(ref_q[after], plain_q[after], atol=1e-12)


def test_the_blend_takes_longer_for_a_larger_gap_but_never_longer_than_the_motion():
    assert tr.start_blend(np.zeros(7), 3.0) == tr.START_BLEND_MIN
    small, large = tr.start_blend(np.full(7, 1e-4), 3.0), tr.start_blend(np.full(7, 0.02), 3.0)
    assert tr.START_BLEND_MIN <= small < large <= 3.0
    assert tr.start_blend(np.full(7, 0.02), 0.4) == 0.4


def test_a_loaded_arm_goes_from_one_motion_into_the_next_within_its_limits(fresh):
    # The picker's loaded joints rest short of the targets its motors hold; each move is planned
    # from the measured joints, as the executive does, and timed at the limits. The measured joint
    # states of every physics step stay within the limits (the safety verdict of a run), and the
    # arm follows every move within a tight path tolerance.
    w = fresh
    joints = w.arm_joints["picker"]
    a = np.array([0.067, -0.396, 0.0, 2.256, -1.5708, -0.211, 0.198])
    b = np.array([0.4, -0.1, 0.0, 1.9, -1.2, 0.1, 0.5])
    tight = tr.Tolerances.defaults(w.params["control"]).overridden(
        joints, {n: (0.005, 0.0) for n in joints}, {}, 0.0
    )
    monitor = SafetyMonitor(load_limits())
    gaps = []
    for goal in (a, b, a, b, a):
        gaps.append(np.abs(w.joint_positions("picker") - w.robot.hold["picker"]).max())
        points = ref.joint_move(w.joint_positions("picker"), goal, dt=0.1)
        w.start_motion("picker", joints, points, tolerances=tight)
        outcome = None
        while w.busy():
            for out in w.tick():
                outcome = out
            names, q, qd, _ = w.joint_state()
            monitor.sample(w.sim_time, names, q, qd)
        assert outcome.status == tr.SUCCEEDED, outcome.error
    assert max(gaps) > 1e-4  # the case that matters: a start with a settle gap
    verdict = monitor.verdict("F", 0)
    assert verdict["limit_violations"] == 0, verdict["violations"]
