"""Rigid-body maths shared by every part: quaternions (x, y, z, w, as ROS and PyBullet order them),
rotation matrices, 4x4 homogeneous transforms and yaws about world z.

The one home of these conversions (planner, simulator, perception and executive all import them
from here). Pure numpy; nothing here imports ROS or PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (x, y, z, w); it need not be normalised.

    :raises ValueError: a zero quaternion.
    """
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    if n < 1e-12:
        raise ValueError("zero quaternion")
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a 3x3 rotation matrix, with w >= 0 (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quat_tuple(r: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`matrix_to_quat` as a tuple of floats (for frozen dataclasses and memo keys)."""
    return tuple(float(v) for v in matrix_to_quat(r))


def rot_z(yaw: float) -> np.ndarray:
    """3x3 rotation by ``yaw`` (rad) about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` (rad) about world z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def yaw_of_quat(q: Sequence[float]) -> float:
    """Yaw about world z (rad) of the x axis of a frame with quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return math.atan2(2.0 * (x * y + z * w), 1.0 - 2.0 * (y * y + z * z))


def transform(position: Sequence[float], quat: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from a position (m) and a quaternion (x, y, z, w)."""
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix(quat)
    t[:3, 3] = position
    return t


def angle_between(a: Sequence[float], b: Sequence[float]) -> float:
    """Angle between two vectors (rad, in [0, pi])."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(math.acos(max(-1.0, min(1.0, c))))


def wrap_symmetric(angle: float, symmetry: int) -> float:
    """Distance (rad) of ``angle`` to the nearest multiple of the symmetry period 2*pi/symmetry.

    :param symmetry: order of rotational symmetry; 0 means any rotation (always 0), 1 means 2*pi.
    """
    if symmetry == 0:
        return 0.0
    period = 2 * math.pi / max(1, symmetry)
    a = math.fmod(angle, period)
    if a < 0:
        a += period
    return min(a, period - a)
