"""The executive's ROS clients without a master: a two-arm trajectory split into one goal per arm
(an arm that stays where it is gets none), and the trajectory message."""

import pytest

from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.ros.executive_clients import split_by_arm, trajectory_msg
from dual_arm_htn.wam import joint_names

BOTH = joint_names("both")


def _traj(names, rows, times=(0.0, 1.5)):
    return Trajectory(
        tuple(names),
        tuple(TrajectoryPoint(tuple(r), tuple(0.1 * v for v in r), t) for r, t in zip(rows, times)),
    )


def test_a_two_arm_trajectory_is_one_per_arm_in_each_arms_joint_order():
    # Columns in a shuffled order: each part has its arm's joints in order, the values with them.
    names = list(reversed(BOTH))
    start = [float(i) for i in range(14)]
    end = [v + 0.5 for v in start]
    parts = split_by_arm(_traj(names, [start, end]))
    assert sorted(parts) == ["catcher", "picker"]
    for arm, part in parts.items():
        assert part.joint_names == joint_names(arm)
        want = [start[names.index(n)] for n in joint_names(arm)]
        assert list(part.start) == want
        assert list(part.points[0].velocities) == pytest.approx([0.1 * v for v in want])
        assert part.duration == 1.5


def test_an_arm_that_stays_put_gets_no_goal_unless_it_is_the_only_one():
    start = [0.0] * 14
    end = [0.3] * 7 + [0.0] * 7  # only the picker moves
    assert list(split_by_arm(_traj(BOTH, [start, end]))) == ["picker"]
    still = split_by_arm(_traj(BOTH, [start, start]))
    assert len(still) == 1  # a two-arm hold keeps one goal (it takes the time)
    one = split_by_arm(_traj(joint_names("catcher"), [[0.2] * 7, [0.2] * 7]))
    assert list(one) == ["catcher"]  # a one-arm hold is that arm's goal


def test_a_trajectory_with_part_of_an_arm_is_refused():
    with pytest.raises(ValueError, match="6 of its 7 joints"):
        split_by_arm(_traj(joint_names("picker")[:6], [[0.0] * 6, [0.1] * 6]))
    assert split_by_arm(_traj(("elbow",), [[0.0], [0.1]])) == {}


def test_the_message_carries_names_positions_velocities_and_times():
    t = _traj(joint_names("picker"), [[0.0] * 7, [0.2] * 7])
    msg = trajectory_msg(t)
    assert list(msg.joint_names) == list(joint_names("picker"))
    assert [p.time_from_start.to_sec() for p in msg.points] == [0.0, 1.5]
    assert list(msg.points[1].positions) == [0.2] * 7
    assert list(msg.points[1].velocities) == pytest.approx([0.02] * 7)
