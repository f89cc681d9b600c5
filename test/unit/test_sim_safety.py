"""The safety monitor (sim/safety.py): limits and contacts checked on published joint states."""

import numpy as np
import pytest

from dual_arm_htn.config import ARMS
from dual_arm_htn.sim import safety
from dual_arm_htn.sim.world import World
from dual_arm_htn.wam import WAM_LIMITS, joint_names

NAMES = [n for a in ARMS for n in joint_names(a)]
ZERO = np.zeros(len(NAMES))


def monitor(contact=None, **margins):
    return safety.SafetyMonitor(safety.load_limits(), safety.Margins(**margins), contact)


def ramp(m, accel, t_end, dt=0.1, joint=0):
    """Samples of one joint accelerating from rest at ``accel`` rad/s^2."""
    for t in np.arange(0.0, t_end + 1e-9, dt):
        q, v = ZERO.copy(), ZERO.copy()
        q[joint], v[joint] = 0.5 * accel * t * t, accel * t
        m.sample(t, NAMES, q, v)


def test_limits_come_from_the_wam_and_joint_limits_yaml():
    lim = safety.load_limits()
    assert lim.lower["catcher_joint_4"] == WAM_LIMITS[3][0]
    assert lim.upper["picker_joint_7"] == WAM_LIMITS[6][1]
    assert lim.velocity["picker_joint_1"] == 1.0
    assert lim.acceleration["catcher_joint_7"] == 1.0


def test_a_motion_within_the_limits_is_safe():
    m = monitor()
    ramp(m, 0.95, 1.0)
    v = m.verdict("F", 0)
    assert v["ok"], v
    assert v["samples"] == 11 and v["limit_violations"] == 0


def test_an_acceleration_above_the_limit_counts_once_while_it_lasts():
    m = monitor()
    ramp(m, 1.5, 0.6)
    v = m.verdict("F", 0)
    assert not v["ok"]
    assert v["limit_violations"] == 1  # one episode, not one per sample
    assert "picker_joint_1 accelerated" in v["violations"][0]


def test_velocity_and_position_violations_are_named():
    m = monitor()
    q, qd = ZERO.copy(), ZERO.copy()
    qd[3] = 1.2
    q[9] = WAM_LIMITS[2][1] + 0.01  # catcher_joint_3 past its upper limit
    m.sample(0.0, NAMES, ZERO, ZERO)
    m.sample(1.0, NAMES, q, qd)
    v = m.verdict("D", 0)
    assert v["limit_violations"] == 3  # picker_joint_4's velocity and acceleration, the position
    text = " ".join(v["violations"])
    assert "picker_joint_4 at 1.200 rad/s" in text and "catcher_joint_3 at" in text


def test_margins_are_measurement_slack_only():
    m = monitor(velocity=0.02)
    qd = ZERO.copy()
    qd[0] = 1.01  # 1 % over: tracking overshoot
    m.sample(0.0, NAMES, ZERO, qd)
    assert m.verdict("F", 0)["ok"]
    qd[0] = 1.05
    m.sample(1.0, NAMES, ZERO, qd)
    assert m.verdict("F", 0)["limit_violations"] == 1
    with pytest.raises(ValueError):
        safety.Margins.from_params({"velocity": -0.1})
    with pytest.raises(ValueError):
        safety.Margins.from_params({"acceleration_window": 0.0})


def test_nan_and_repeated_stamps():
    m = monitor()
    m.sample(0.0, NAMES, ZERO, ZERO)
    m.sample(0.0, NAMES, ZERO + 5.0, ZERO)  # the same stamp again: the same state, ignored
    assert m.samples == 1 and m.verdict("F", 0)["ok"]
    q = ZERO.copy()
    q[5] = float("nan")
    m.sample(0.1, NAMES, q, ZERO)
    assert m.verdict("F", 0)["limit_violations"] == 1


def test_short_gaps_do_not_make_accelerations():
    m = monitor(acceleration_window=0.05)
    qd = ZERO.copy()
    m.sample(0.0, NAMES, ZERO, qd)
    qd[0] = 0.01  # 0.01 rad/s of jitter 4 ms later: 2.5 rad/s^2 if it counted
    m.sample(0.004, NAMES, ZERO, qd)
    m.sample(0.1, NAMES, ZERO, qd)
    assert m.verdict("F", 0)["ok"]


def test_mistakes_are_forbidden_to_careful_strategies_only():
    m = monitor()
    m.sample(0.0, NAMES, ZERO, ZERO)
    assert m.verdict("A", 2)["ok"]
    v = m.verdict("C", 1)
    assert not v["ok"] and v["forbidden_mistakes"] == 1


def test_nothing_heard_is_not_safe():
    v = monitor().verdict("F", 0)
    assert not v["ok"] and "nothing was checked" in v["violations"][-1]


def test_contacts_count_once_per_episode_and_reported_collisions_count():
    hits = iter([None, "collision between a and b", "collision between a and b", None, "again"])
    m = monitor(contact=lambda joints: next(hits))
    for t in range(5):
        m.sample(float(t), NAMES, ZERO, ZERO)
    m.reported_collision("collision between picker_gripper_link and table at t=1.20 s")
    v = m.verdict("F", 0)
    assert v["collisions"] == 3 and v["contacts_checked"]
    assert any(d.startswith("controller:") for d in v["violations"])


def test_the_live_contact_check_is_the_drivers_collision_test_of_its_world():
    world = World("s1_five_pieces", 0)
    try:
        check = safety.live_contact_check(world)
        home = {a: world.joint_positions(a) for a in ARMS}
        world.tick()
        assert check(home) is None
        q = np.array(home["picker"])
        q[1], q[3] = 2.0, 0.0  # the picker's shoulder down: its wrist in the table
        world.robot.teleport("picker", q)
        world.tick()  # the physics' contacts of the new state
        assert "table" in check({**home, "picker": q})
        m = safety.SafetyMonitor(safety.load_limits(), safety.Margins(), check)
        m.sample(0.0, NAMES, np.concatenate([q, home["catcher"]]), ZERO)
        world.robot.teleport("picker", home["picker"])
        world.tick()
        m.sample(1.0, NAMES, np.concatenate([home["picker"], home["catcher"]]), ZERO)
        assert m.verdict("F", 0)["collisions"] == 1
    finally:
        world.close()
