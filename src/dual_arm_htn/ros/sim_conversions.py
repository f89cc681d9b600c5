"""Conversions between the simulation's numpy values and ROS messages (images without cv_bridge,
camera info, joint states, poses, the ground truth)."""

from __future__ import annotations

from typing import List, Sequence, Tuple

import numpy as np
import rospy
from geometry_msgs.msg import Pose
from sensor_msgs.msg import CameraInfo, Image, JointState

from dual_arm_htn.msg import PieceState
from dual_arm_htn.srv import WorldStateResponse


def rgb_image(rgb: np.ndarray, stamp: rospy.Time, frame_id: str) -> Image:
    """An ``rgb8`` Image from an HxWx3 uint8 array."""
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = msg.width * 3
    msg.data = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes()
    return msg


def depth_image(depth: np.ndarray, stamp: rospy.Time, frame_id: str) -> Image:
    """A ``32FC1`` Image (metres along the optical axis) from an HxW float array."""
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(depth.shape[0]), int(depth.shape[1])
    msg.encoding = "32FC1"
    msg.is_bigendian = 0
    msg.step = msg.width * 4
    msg.data = np.ascontiguousarray(depth, dtype="<f4").tobytes()
    return msg


def image_to_array(msg: Image) -> np.ndarray:
    """The numpy array of an ``rgb8`` (HxWx3 uint8) or ``32FC1`` (HxW float32) Image."""
    if msg.encoding == "rgb8":
        return (
            np.frombuffer(msg.data, dtype=np.uint8)
            .reshape(msg.height, msg.step)[:, : msg.width * 3]
            .reshape(msg.height, msg.width, 3)
        )
    if msg.encoding == "32FC1":
        dt = ">f4" if msg.is_bigendian else "<f4"
        return (
            np.frombuffer(msg.data, dtype=dt)
            .reshape(msg.height, msg.step // 4)[:, : msg.width]
            .astype(np.float32)
        )
    raise ValueError(f"unsupported encoding {msg.encoding!r}")


def camera_info(
    k: np.ndarray, width: int, height: int, stamp: rospy.Time, frame_id: str
) -> CameraInfo:
    """CameraInfo of an ideal pinhole camera (no distortion)."""
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(width), int(height)
    msg.distortion_model = "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = [float(v) for v in np.asarray(k).ravel()]
    msg.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    msg.P = [k[0, 0], 0.0, k[0, 2], 0.0, 0.0, k[1, 1], k[1, 2], 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def joint_state(
    names: Sequence[str],
    q: Sequence[float],
    qd: Sequence[float],
    stamp: rospy.Time,
    effort: Sequence[float] = (),
) -> JointState:
    """A JointState with positions, velocities and (when given) efforts."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = [float(v) for v in q]
    msg.velocity = [float(v) for v in qd]
    msg.effort = [float(v) for v in effort]
    return msg


def piece_states(pieces) -> List[Tuple[str, Tuple[float, ...], Tuple[float, ...], bool]]:
    """dual_arm_htn/PieceState messages as ``(id, position, quaternion, inserted)``."""
    return [
        (
            p.id,
            (p.pose.position.x, p.pose.position.y, p.pose.position.z),
            (
                p.pose.orientation.x,
                p.pose.orientation.y,
                p.pose.orientation.z,
                p.pose.orientation.w,
            ),
            p.inserted,
        )
        for p in pieces
    ]


def pose_msg(position: Sequence[float], quaternion: Sequence[float]) -> Pose:
    """A geometry_msgs/Pose."""
    p = Pose()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (
        float(v) for v in quaternion
    )
    return p


def world_state_response(st: dict) -> WorldStateResponse:
    """The ``sim/world_state`` answer of :meth:`World.world_state
    <dual_arm_htn.sim.world.World.world_state>`'s ground truth."""
    pieces = [
        PieceState(
            id=p["id"],
            shape=p["shape"],
            colour=p["colour"],
            pose=pose_msg(p["position"], p["quaternion"]),
            inserted=p["inserted"],
            held=p["held"],
        )
        for p in st["pieces"]
    ]
    return WorldStateResponse(
        success=True,
        error="",
        pieces=pieces,
        held=st["held"],
        inserted=st["inserted"],
        mistakes=st["mistakes"],
        sim_time=st["sim_time"],
        scenario=st["scenario"],
        removed=st["removed"],
    )
