"""A tiny RGB-D renderer of extruded footprints through the pinhole camera, with no physics engine:
for unit tests of the perception on images whose truth is known exactly, and for debugging the
pipeline apart from the simulator. Pieces are drawn as prisms (side walls darker, top face in the
piece's colour), painter's order by depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import cv2
import numpy as np

from dual_arm_htn.config import Puzzle
from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.xor import fill_polygon


@dataclass(frozen=True)
class SyntheticPiece:
    """A piece to draw.

    :param shape: shape name.
    :param position: base centre in the world (m).
    :param yaw: rotation about world z (rad).
    :param flipped: base face up (z down), as held at the close-look pose; ``position`` is then the
        base centre, on top.
    """

    shape: str
    position: Sequence[float]
    yaw: float = 0.0
    flipped: bool = False


def _fill(img: np.ndarray, pts_px: np.ndarray, value) -> None:
    # Degenerate side quads (edges seen end-on) are skipped: nothing of them is visible.
    u, v = pts_px[:, 0], pts_px[:, 1]
    if abs(np.sum(u * np.roll(v, -1) - np.roll(u, -1) * v)) < 1e-6:
        return
    fill_polygon(img, pts_px, value)


def render(
    camera: Camera,
    puzzle: Puzzle,
    pieces: Sequence[SyntheticPiece],
    table_z: float = 0.70,
    table_rgb=(0.62, 0.48, 0.33),
    noise_sigma: float = 0.0,
    blur_sigma: float = 0.0,
    depth_sigma: float = 0.0,
    seed: int = 0,
    extra_disc: Optional[tuple] = None,
):
    """Render an RGB (uint8) and depth (float32, m along the optical axis) image.

    :param extra_disc: optional ((x, y, z), radius, rgb) drawn as a flat disc (e.g. the orange
        sphere seen from above) to check that it is not taken for a piece.
    """
    w, h = camera.width, camera.height
    rgb = np.zeros((h, w, 3), np.float32)
    rgb[:] = table_rgb
    depth = np.full((h, w), float(camera.depth_of(np.array([[0.5, 0.0, table_z]]))[0]), np.float32)
    items = []
    for p in pieces:
        shape = puzzle.shapes[p.shape]
        poly = shape.polygon * (np.array([1.0, -1.0]) if p.flipped else 1.0)
        c, s = math.cos(p.yaw), math.sin(p.yaw)
        xy = poly @ np.array([[c, s], [-s, c]]) + np.asarray(p.position[:2])
        z0 = float(p.position[2])
        # Top face (the one the camera sees): base + h for a lying piece, the base itself if flipped.
        z_face = z0 if p.flipped else z0 + shape.height
        z_far = z0 - shape.height if p.flipped else z0
        face = np.hstack([xy, np.full((len(xy), 1), z_face)])
        far = np.hstack([xy, np.full((len(xy), 1), z_far)])
        col = np.asarray(puzzle.rgb(shape.colour), np.float32)
        items.append((float(camera.depth_of(face).mean()), face, far, col))
    if extra_disc is not None:
        (cx, cy, cz), r, col = extra_disc
        ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        disc = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang), np.full(40, cz)], axis=1)
        items.append((float(camera.depth_of(disc).mean()), disc, disc, np.asarray(col, np.float32)))
    # Far to near so that nearer surfaces overwrite.
    for _d, face, far, col in sorted(items, key=lambda t: -t[0]):
        f_px, b_px = camera.project(face), camera.project(far)
        d_face = float(camera.depth_of(face).mean())
        d_far = float(camera.depth_of(far).mean())
        n = len(face)
        for i in range(n):
            j = (i + 1) % n
            quad = np.array([f_px[i], f_px[j], b_px[j], b_px[i]])
            _fill(rgb, quad, tuple(float(v) for v in 0.7 * col))
            _fill(depth, quad, (d_face + d_far) / 2.0)
        _fill(rgb, f_px, tuple(float(v) for v in col))
        _fill(depth, f_px, d_face)
    img = rgb * 255.0
    rng = np.random.default_rng(seed)
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    if noise_sigma > 0:
        img = img + rng.normal(0.0, noise_sigma, img.shape)
    if depth_sigma > 0:
        depth = depth + rng.normal(0.0, depth_sigma, depth.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8), depth
