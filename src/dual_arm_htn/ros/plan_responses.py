"""The motion planner's trajectory answers read straight from the wire into plain data.

A planner asks hundreds of motion plans per plan; each answer carries a trajectory of tens to
hundreds of points. genpy builds a message object per point and a tuple per array, then
:func:`trajectory_from_msg` copies it all again into a
:class:`~dual_arm_htn.htn.plan.Trajectory` (1.6 ms and 0.16 ms for 176 points of both arms).
The service types here read the same bytes once, the points as one numpy record array, and give the
plain trajectory itself in the response's ``trajectory`` field (the same values, in the same
float64 arithmetic as the message path). Points whose arrays differ in length from the first's
are read by genpy and converted as before, and so is a whole response whose fields are no longer
laid out as read here (:func:`floats_after_trajectory`).

``PlanMotionPlain`` and ``PlanCartesianPlain`` are drop-in service classes for
:class:`rospy.ServiceProxy` (same type name and md5sum as ``PlanMotion`` / ``PlanCartesian``).
"""

from __future__ import annotations

import struct
from typing import Optional, Tuple

import numpy as np

from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.srv import (
    PlanCartesian,
    PlanCartesianRequest,
    PlanCartesianResponse,
    PlanMotion,
    PlanMotionRequest,
    PlanMotionResponse,
)

_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")


def trajectory_from_msg(msg) -> Trajectory:
    """Plain :class:`Trajectory` of a trajectory_msgs/JointTrajectory."""
    pts = tuple(
        TrajectoryPoint(
            tuple(pt.positions),
            tuple(pt.velocities) or (0.0,) * len(pt.positions),
            pt.time_from_start.to_sec(),
        )
        for pt in msg.points
    )
    return Trajectory(tuple(msg.joint_names), pts)


def _string(buf: bytes, off: int) -> Tuple[str, int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    return buf[off : off + n].decode("utf-8", "replace"), off + n


def read_trajectory(buf: bytes, off: int) -> Tuple[Trajectory, int]:
    """A serialised trajectory_msgs/JointTrajectory at ``off`` as a plain :class:`Trajectory`
    (velocities all 0 where a point has none, as :func:`trajectory_from_msg`).

    :returns: the trajectory and the offset after it.
    :raises ValueError: the points' array lengths vary (the caller falls back to genpy).
    """
    off += 12  # header: seq, stamp
    _, off = _string(buf, off)  # header.frame_id
    (count,) = _U32.unpack_from(buf, off)
    off += 4
    names = []
    for _ in range(count):
        name, off = _string(buf, off)
        names.append(name)
    (count,) = _U32.unpack_from(buf, off)
    off += 4
    if count == 0:
        return Trajectory(tuple(names), ()), off
    # The first point's array lengths give the record layout; every point must share it.
    lengths, o = [], off
    for _ in range(4):  # positions, velocities, accelerations, effort
        (n,) = _U32.unpack_from(buf, o)
        lengths.append(n)
        o += 4 + 8 * n
    fields = []
    for key, n in zip(("p", "v", "a", "e"), lengths):
        fields.append(("n" + key, "<u4"))
        if n:
            fields.append((key, "<f8", (n,)))
    fields += [("secs", "<i4"), ("nsecs", "<i4")]
    dtype = np.dtype(fields)
    if off + count * dtype.itemsize > len(buf):
        raise ValueError("trajectory points of varying length")
    rec = np.frombuffer(buf, dtype=dtype, count=count, offset=off)
    for key, n in zip(("p", "v", "a", "e"), lengths):
        if not (rec["n" + key] == n).all():
            raise ValueError("trajectory points of varying length")
    # genpy's Duration.to_sec(): float(secs) + float(nsecs) / 1e9.
    times = (rec["secs"].astype(np.float64) + rec["nsecs"].astype(np.float64) / 1e9).tolist()
    positions = [tuple(p) for p in rec["p"].tolist()] if lengths[0] else [()] * count
    if lengths[1]:
        velocities = [tuple(v) for v in rec["v"].tolist()]
    else:
        velocities = [(0.0,) * lengths[0]] * count
    points = tuple(map(TrajectoryPoint, positions, velocities, times))
    return Trajectory(tuple(names), points), off + count * dtype.itemsize


def floats_after_trajectory(response_class) -> Optional[Tuple[str, ...]]:
    """The float64 fields between ``trajectory`` and a final ``cached`` of a response whose
    fields are ``success``, ``error``, ``trajectory``, float64 ..., ``cached`` (the layout read
    here); None for any other layout (then genpy reads it all)."""
    names, types = list(response_class.__slots__), list(response_class._slot_types)
    head = (
        ["success", "error", "trajectory"],
        ["bool", "string", "trajectory_msgs/JointTrajectory"],
    )
    if (names[:3], types[:3]) != head or names[-1:] != ["cached"] or types[-1:] != ["bool"]:
        return None
    if any(t != "float64" for t in types[3:-1]):
        return None
    return tuple(names[3:-1])


def _fields_after(buf: bytes, off: int, response, names) -> int:
    """The float64 fields ``names`` and the final ``cached`` bool of a response."""
    for name in names:
        (value,) = _F64.unpack_from(buf, off)
        setattr(response, name, value)
        off += 8
    response.cached = bool(buf[off])
    return off + 1


class _PlainTrajectory:
    """A response whose ``trajectory`` is read as a plain :class:`Trajectory` (mixin)."""

    __slots__ = ()
    #: The float64 fields after the trajectory (None: a layout this does not read).
    _after: Optional[Tuple[str, ...]] = None

    def deserialize(self, str):  # noqa: A002 - genpy's name for the buffer
        """Read the response; the trajectory as plain data."""
        buf = bytes(str)
        try:
            if self._after is None:
                raise ValueError("a response layout read by genpy")
            self.success = bool(buf[0])
            self.error, off = _string(buf, 1)
            self.trajectory, off = read_trajectory(buf, off)
            _fields_after(buf, off, self, self._after)
        except (ValueError, struct.error, IndexError):
            # Not the layout read here: genpy's reading, then the usual conversion.
            super().deserialize(buf)
            self.trajectory = trajectory_from_msg(self.trajectory)
        return self


class PlanMotionPlainResponse(_PlainTrajectory, PlanMotionResponse):
    """``PlanMotion``'s response with ``trajectory`` a plain :class:`Trajectory`."""

    __slots__ = ()
    _after = floats_after_trajectory(PlanMotionResponse)


class PlanCartesianPlainResponse(_PlainTrajectory, PlanCartesianResponse):
    """``PlanCartesian``'s response with ``trajectory`` a plain :class:`Trajectory`."""

    __slots__ = ()
    _after = floats_after_trajectory(PlanCartesianResponse)


class PlanMotionPlain:
    """Service class of ``motion/plan`` answering :class:`PlanMotionPlainResponse`."""

    _type = PlanMotion._type
    _md5sum = PlanMotion._md5sum
    _request_class = PlanMotionRequest
    _response_class = PlanMotionPlainResponse


class PlanCartesianPlain:
    """Service class of ``motion/plan_cartesian`` answering :class:`PlanCartesianPlainResponse`."""

    _type = PlanCartesian._type
    _md5sum = PlanCartesian._md5sum
    _request_class = PlanCartesianRequest
    _response_class = PlanCartesianPlainResponse


__all__ = [
    "PlanCartesianPlain",
    "PlanCartesianPlainResponse",
    "PlanMotionPlain",
    "PlanMotionPlainResponse",
    "read_trajectory",
    "trajectory_from_msg",
]
