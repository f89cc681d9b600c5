"""The ceiling Kinect: its pinhole model, its noise model and the pictures of the world.

Pictures are drawn from a render-only copy of the set-up (:mod:`dual_arm_htn.sim.scenery`), brought
to the world's state first.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Optional, Tuple

import cv2
import numpy as np

from dual_arm_htn.config import ARMS
from dual_arm_htn.sim.pieces import Pieces
from dual_arm_htn.sim.robot import Robot, quiet
from dual_arm_htn.sim.scenery import Scenery

#: The noise images of a frame (each its own draw).
_NOISE_KEYS = ("rgb", "depth")

#: The optical frame of the ceiling camera (a URDF link).
OPTICAL_FRAME = "kinect_rgb_optical_frame"


class Kinect:
    """The ceiling camera of the world.

    :param world_cfg: ``config/world.yaml`` (section ``camera``).
    :param noise: ``config/sim.yaml``'s ``camera_noise``.
    :param urdf_path: the set-up's URDF (for the render-only copy).
    :param robot: the robot (the camera's frame, the arms to draw).
    :param pieces: the pieces to draw.
    """

    def __init__(self, world_cfg: dict, noise: dict, urdf_path: Path, robot: Robot, pieces: Pieces):
        self.cfg = world_cfg["camera"]
        self.noise = noise
        self._urdf = urdf_path
        self._robot = robot
        self._pieces = pieces
        self._scenery: Optional[Scenery] = None
        self.reseed(0)

    def reseed(self, seed: int) -> None:
        """Restart the noise from ``seed`` (every reset)."""
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._noise_buf: Dict[str, np.ndarray] = {}
        self._frame: Optional[int] = None

    def model(self) -> Tuple[np.ndarray, np.ndarray, int, int]:
        """(K 3x3, T_world_optical 4x4, width, height)."""
        w, h = int(self.cfg["width"]), int(self.cfg["height"])
        f = (h / 2) / math.tan(math.radians(float(self.cfg["vertical_fov_deg"])) / 2)
        k = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])
        return k, self._robot.link_pose(OPTICAL_FRAME), w, h

    def render(
        self, noise: bool = True, frame: Optional[int] = None
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Render the camera (TinyRenderer) with the ``camera_noise`` model.

        :param frame: what names the frame (e.g. its simulated time in µs): its noise is drawn from
            the seed and this alone, so that a frame's noise does not depend on how many frames
            came before it; None: the next draws of the seed's stream.

        :returns: (rgb HxWx3 uint8, depth HxW float32 metres along the optical axis, K 3x3,
            T_world_optical 4x4).
        """
        k, t, w, h = self.model()
        near, far = float(self.cfg["near"]), float(self.cfg["far"])
        rgb, depth = self.render_view(
            t[:3, 3],
            t[:3, 3] + t[:3, 2],
            -t[:3, 1],
            w,
            h,
            float(self.cfg["vertical_fov_deg"]),
            near,
            far,
        )
        if noise:
            self._frame = frame
            rgb, depth = self._apply_noise(rgb, depth)
        return rgb, depth, k, t

    def _apply_noise(self, rgb: np.ndarray, depth: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        n = self.noise
        out = rgb.astype(np.float32)
        blur = float(n["blur_sigma"])
        if blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), blur)
        sigma = float(n["pixel_sigma"])
        if sigma > 0:
            out += sigma * self._draw("rgb", out.shape)
        rgb = np.clip(out + 0.5, 0, 255).astype(np.uint8)
        dsig = float(n["depth_sigma"])
        if dsig > 0:
            depth = (depth + dsig * self._draw("depth", depth.shape)).astype(np.float32)
        return rgb, depth

    def _draw(self, key: str, shape) -> np.ndarray:
        """Standard normal noise of ``shape`` for one frame: a window at a random offset into a
        buffer of three frames' worth drawn once per reset (drawing 0.9 M normals for every frame
        took 15 ms of the ~60 ms frame budget). Every frame is i.i.d. Gaussian pixel by pixel;
        successive frames are shifted windows of the same buffer, seeded by the reset's seed (and
        the frame's name, when it has one)."""
        size = int(np.prod(shape))
        buf = self._noise_buf.get(key)
        if buf is None or buf.size < 3 * size:
            buf = self._noise_buf[key] = self.rng.standard_normal(3 * size, dtype=np.float32)
        if self._frame is None:
            rng = self.rng
        else:
            rng = np.random.default_rng([self.seed, int(self._frame), _NOISE_KEYS.index(key)])
        off = int(rng.integers(0, buf.size - size + 1))
        return buf[off : off + size].reshape(shape)

    def render_view(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """A picture of the world now: :func:`~dual_arm_htn.sim.scenery.render_view` (eye, target,
        up, width, height, fov_deg, near, far, shadow) of the render-only copy, synced first."""
        if self._scenery is None:
            with quiet():
                self._scenery = Scenery(self._urdf, self._pieces.meshes)
        robot = self._robot
        joints = {
            n: s[0]
            for a in ARMS
            for n, s in zip(robot.arm_joints[a], robot.pb_states(robot.id, robot.motor_args[0][a]))
        }
        self._scenery.sync(joints, self._pieces.render_state())
        return self._scenery.render(*view, **options)

    def close(self) -> None:
        """Disconnect the render-only copy."""
        if self._scenery is not None:
            self._scenery.close()
            self._scenery = None
