"""Pinhole camera model of the ceiling Kinect: projection, back-projection and the local mapping from a
horizontal world plane to image pixels (used to align footprints with blobs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from dual_arm_htn.config import load_world

# The URDF's kinect_optical_joint: optical frame (z forward, x right, y down) in kinect_link (which is
# aligned with the world frame), as roll-pitch-yaw. Used only when TF is not available.
_OPTICAL_RPY = (math.pi, 0.0, -math.pi / 2)


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass
class Camera:
    """A calibrated pinhole camera.

    :param K: 3x3 intrinsics (pixels).
    :param T_world_optical: 4x4 pose of the optical frame in the world frame.
    :param width: image width (pixels).
    :param height: image height (pixels).
    """

    K: np.ndarray
    T_world_optical: np.ndarray
    width: int
    height: int

    def __post_init__(self):
        self.K = np.asarray(self.K, dtype=float).reshape(3, 3)
        self.T_world_optical = np.asarray(self.T_world_optical, dtype=float).reshape(4, 4)
        if self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise ValueError(
                f"camera intrinsics need positive focal lengths, got K={self.K.tolist()}"
            )
        self.K_inv = np.linalg.inv(self.K)
        self.R_wo = self.T_world_optical[:3, :3]
        self.t_wo = self.T_world_optical[:3, 3]

    @property
    def position(self) -> np.ndarray:
        """Optical centre in the world frame."""
        return self.t_wo

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) (u right, v down)."""
        p = np.atleast_2d(points_world) - self.t_wo
        pc = p @ self.R_wo  # = (R_wo^T p^T)^T: coordinates in the optical frame
        uvw = pc @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]

    def depth_of(self, points_world: np.ndarray) -> np.ndarray:
        """Depth along the optical axis of world points (N,)."""
        p = np.atleast_2d(points_world) - self.t_wo
        return p @ self.R_wo[:, 2]

    def backproject(self, uv: np.ndarray, depth) -> np.ndarray:
        """Pixels (N, 2) at depths along the optical axis (N,) or scalar -> world points (N, 3)."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        d = np.broadcast_to(np.asarray(depth, dtype=float), (len(uv),))
        rays = np.hstack([uv, np.ones((len(uv), 1))]) @ self.K_inv.T
        pc = rays * d[:, None]
        return pc @ self.R_wo.T + self.t_wo

    def plane_to_image(self, depth: float) -> np.ndarray:
        """2x2 linear map from a world xy offset (m) on a horizontal plane at ``depth`` to a pixel
        offset. Exact for a camera looking straight down (the plane is fronto-parallel), a first-order
        approximation otherwise."""
        A = self.R_wo.T[:2, :2]  # optical x, y components of world x, y
        return np.diag([self.K[0, 0], self.K[1, 1]]) @ A / depth

    def pixel_area(self, depth: float) -> float:
        """World area (m^2) covered by one pixel of a fronto-parallel surface at ``depth``."""
        return (depth / self.K[0, 0]) * (depth / self.K[1, 1])


def camera_from_world_yaml(world: Optional[dict] = None) -> Camera:
    """The camera of ``config/world.yaml`` (intrinsics from the vertical field of view, principal
    point at the image centre; pose from the camera position and the URDF's optical rotation).

    Used as the fallback when camera_info or TF are not available.
    """
    world = world or load_world()
    cam = world["camera"]
    w, h = int(cam["width"]), int(cam["height"])
    f = (h / 2.0) / math.tan(math.radians(float(cam["vertical_fov_deg"])) / 2.0)
    # Pixel centres at integer coordinates: the principal point of a symmetric frustum is (w-1)/2.
    K = np.array([[f, 0.0, (w - 1) / 2.0], [0.0, f, (h - 1) / 2.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(*_OPTICAL_RPY)
    T[:3, 3] = cam["position"]
    return Camera(K, T, w, h)
