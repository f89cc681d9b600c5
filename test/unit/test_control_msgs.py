"""control_msgs/ of this repository is wire-compatible with control_msgs 1.5 (Noetic): the MD5 sums
that ROS compares when a client and a controller connect are those of the real package."""

import pytest

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryActionGoal,
    FollowJointTrajectoryActionResult,
    GripperCommandAction,
    GripperCommandActionGoal,
    JointTolerance,
)

#: `rosmsg md5` of control_msgs 1.5.x as built on ROS Noetic.
NOETIC_MD5 = [
    (FollowJointTrajectoryAction, "bc4f9b743838566551c0390c65f1a248"),
    (FollowJointTrajectoryActionGoal, "cff5c1d533bf2f82dd0138d57f4304bb"),
    (FollowJointTrajectoryActionResult, "c4fb3b000dc9da4fd99699380efcc5d9"),
    (GripperCommandAction, "950b2a6ebe831f5d4f4ceaba3d8be01e"),
    (GripperCommandActionGoal, "aa581f648a35ed681db2ec0bf7a82bea"),
    (JointTolerance, "f544fe9c16cf04547e135dd6063ff5be"),
]


@pytest.mark.parametrize("cls,md5", NOETIC_MD5, ids=[c._type for c, _ in NOETIC_MD5])
def test_md5_matches_control_msgs_1_5(cls, md5):
    assert cls._md5sum == md5


def test_error_codes_are_the_standard_ones():
    from control_msgs.msg import FollowJointTrajectoryResult as R

    assert (R.SUCCESSFUL, R.INVALID_GOAL, R.INVALID_JOINTS) == (0, -1, -2)
    assert (R.OLD_HEADER_TIMESTAMP, R.PATH_TOLERANCE_VIOLATED, R.GOAL_TOLERANCE_VIOLATED) == (
        -3,
        -4,
        -5,
    )
