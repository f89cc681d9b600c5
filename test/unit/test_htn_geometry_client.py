"""The motion planner's trajectory answers as the HTN's geometry client reads them: straight from
the wire into the same plain trajectories genpy's reading and ``trajectory_from_msg`` give."""

import io
import random

import pytest

rospy = pytest.importorskip("rospy")
srv = pytest.importorskip("dual_arm_htn.srv")

from trajectory_msgs.msg import JointTrajectoryPoint  # noqa: E402

from dual_arm_htn.htn.plan import Trajectory  # noqa: E402
from dual_arm_htn.ros import geometry_client  # noqa: E402
from dual_arm_htn.ros.plan_responses import (  # noqa: E402
    PlanCartesianPlain,
    PlanCartesianPlainResponse,
    PlanMotionPlain,
    PlanMotionPlainResponse,
    trajectory_from_msg,
)

CASES = [
    (srv.PlanMotionResponse, PlanMotionPlainResponse, ("duration", "planning_time")),
    (
        srv.PlanCartesianResponse,
        PlanCartesianPlainResponse,
        ("duration", "fraction", "planning_time"),
    ),
]


def _response(cls, joints: int, points, rng: random.Random, velocities=True):
    r = cls()
    r.success, r.error, r.cached = True, "straight line: ok", True
    r.duration, r.planning_time = rng.uniform(0, 5), rng.uniform(0, 0.1)
    if hasattr(r, "fraction"):
        r.fraction = 0.5
    r.trajectory.header.frame_id = "world"
    r.trajectory.joint_names = [f"picker_joint_{i + 1}" for i in range(joints)]
    for k in range(points):
        r.trajectory.points.append(
            JointTrajectoryPoint(
                positions=[rng.uniform(-3, 3) for _ in range(joints)],
                velocities=[rng.uniform(-1, 1) for _ in range(joints)] if velocities else [],
                time_from_start=rospy.Duration.from_sec(k * 0.0173 + rng.uniform(0, 0.01)),
            )
        )
    return r


def _wire(msg) -> bytes:
    b = io.BytesIO()
    msg.serialize(b)
    return b.getvalue()


def _genpy_reading(cls, data: bytes):
    m = cls()
    m.deserialize(data)
    return m, trajectory_from_msg(m.trajectory)


@pytest.mark.parametrize("cls,plain,floats", CASES)
@pytest.mark.parametrize("joints,points", [(14, 176), (7, 37), (7, 1)])
def test_plain_reading_equals_genpy_and_conversion(cls, plain, floats, joints, points):
    rng = random.Random(joints * 1000 + points)
    data = _wire(_response(cls, joints, points, rng))
    ref, traj = _genpy_reading(cls, data)
    got = plain().deserialize(data)
    assert isinstance(got.trajectory, Trajectory)
    assert got.trajectory == traj  # bit for bit: the same float64 values and times
    assert len(got.trajectory.points) == points
    for name in floats + ("success", "error", "cached"):
        assert getattr(got, name) == getattr(ref, name), name


@pytest.mark.parametrize("cls,plain,floats", CASES)
def test_points_without_velocities_read_as_zero_velocities(cls, plain, floats):
    data = _wire(_response(cls, 7, 5, random.Random(3), velocities=False))
    got = plain().deserialize(data)
    assert got.trajectory == _genpy_reading(cls, data)[1]
    assert all(p.velocities == (0.0,) * 7 for p in got.trajectory.points)


@pytest.mark.parametrize("cls,plain,floats", CASES)
def test_points_of_varying_length_fall_back_to_genpy(cls, plain, floats):
    r = _response(cls, 7, 6, random.Random(4))
    r.trajectory.points[2].velocities = []
    r.trajectory.points[4].accelerations = [0.5] * 7
    data = _wire(r)
    got = plain().deserialize(data)
    assert got.trajectory == _genpy_reading(cls, data)[1]
    assert got.trajectory.points[2].velocities == (0.0,) * 7


@pytest.mark.parametrize("cls,plain,floats", CASES)
def test_failure_without_points(cls, plain, floats):
    r = cls()
    r.success, r.error = False, "goal pose of the picker: no IK solution"
    got = plain().deserialize(_wire(r))
    assert not got.success and got.error == r.error
    assert got.trajectory.points == ()


def test_service_classes_speak_the_planner_types():
    for fast, ref in ((PlanMotionPlain, srv.PlanMotion), (PlanCartesianPlain, srv.PlanCartesian)):
        assert fast._type == ref._type and fast._md5sum == ref._md5sum
        assert fast._request_class is ref._request_class


def test_geometry_client_passes_the_plain_trajectory_on():
    """RosGeometry hands the response's plain trajectory to its MotionResult unchanged."""
    rng = random.Random(5)
    data = _wire(_response(srv.PlanMotionResponse, 14, 20, rng))
    answer = PlanMotionPlainResponse().deserialize(data)
    geo = geometry_client.RosGeometry.__new__(geometry_client.RosGeometry)
    geo.time_limit = 0.0
    geo._plan = lambda **req: answer
    out = geo.plan("both", [0.0] * 14, goal=[0.1] * 14)
    assert out.success and out.trajectory is answer.trajectory
    assert out.duration == answer.duration and out.end == answer.trajectory.points[-1].positions


def test_a_response_laid_out_otherwise_is_read_by_genpy_whole():
    """A field added to the services' answers changes what follows the trajectory: the plain
    reading then leaves the whole response to genpy rather than misread it."""
    from dual_arm_htn.ros.plan_responses import floats_after_trajectory

    assert floats_after_trajectory(srv.PlanMotionResponse) == ("duration", "planning_time")
    assert floats_after_trajectory(srv.PlanCartesianResponse) == (
        "duration",
        "fraction",
        "planning_time",
    )

    class Other:
        __slots__ = ["success", "error", "trajectory", "duration", "note", "cached"]
        _slot_types = ["bool", "string", "trajectory_msgs/JointTrajectory", "float64"]
        _slot_types += ["string", "bool"]

    assert floats_after_trajectory(Other) is None

    class Unread(PlanMotionPlainResponse):
        __slots__ = ()
        _after = None

    data = _wire(_response(srv.PlanMotionResponse, 7, 4, random.Random(6)))
    got = Unread().deserialize(data)
    ref, traj = _genpy_reading(srv.PlanMotionResponse, data)
    assert got.trajectory == traj and got.duration == ref.duration
