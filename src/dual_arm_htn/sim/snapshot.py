"""Pictures of the set-up: an oblique view of the whole scene (arms, table, sphere, pieces) rendered
from a :class:`~dual_arm_htn.sim.world.World`, and a way to copy a remote simulation's state (joint
states and ground-truth piece poses) into a local world to render it."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, Sequence, Tuple

import cv2
import numpy as np

from dual_arm_htn.sim.world import World

#: Default oblique camera: in front of the table (world +x), above, looking at the space between the
#: arms, so that both arms, the sphere and the pieces are in view.
EYE = (2.25, 0.6, 1.95)
TARGET = (0.45, 0.0, 0.95)


def render_scene(
    world: World,
    width: int = 960,
    height: int = 720,
    eye: Sequence[float] = EYE,
    target: Sequence[float] = TARGET,
    fov_deg: float = 48.0,
) -> np.ndarray:
    """An oblique RGB view of the world (HxWx3 uint8), with shadows."""
    rgb, _ = world.render_view(
        eye, target, (0, 0, 1), width, height, fov_deg, 0.05, 8.0, shadow=True
    )
    return rgb


def mirror(
    world: World,
    joints: Dict[str, Sequence[float]],
    pieces: Iterable[Tuple[str, Sequence[float], Sequence[float], bool]],
) -> None:
    """Copy a state into ``world``: arm joints (``{"picker": q, "catcher": q}``) and pieces
    ``(id, position, quaternion, inserted)``; inserted pieces are moved out of sight."""
    for arm, q in joints.items():
        world.set_joint_positions(arm, q)
    for pid, pos, quat, inserted in pieces:
        if pid not in world.pieces or world.pieces[pid].inserted:
            continue
        if inserted:
            world.set_piece_pose(pid, [0.0, 0.0, -5.0], [0, 0, 0, 1])
        else:
            world.set_piece_pose(pid, pos, quat)


def save_png(path: Path, rgb: np.ndarray) -> Path:
    """Write an RGB array as PNG (OpenCV wants BGR)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1])):
        raise OSError(f"could not write {path}")
    return path
