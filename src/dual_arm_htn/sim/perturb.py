"""Someone else changes the world while the robot works (the paper's future work): a piece on the
table is moved, turned or taken away, as a person at the cell might. Simulation only (the driver's
``sim/perturb``); nothing tells the robot: it must notice at its next look, or when a grasp closes on
nothing or an insertion fails.

A change is refused (:class:`~dual_arm_htn.sim.params.SimError`, the world unchanged) for a piece
that is unknown, inserted or in the gripper, for values that are not finite or too large, and for a
move or turn that would leave the piece outside the pieces' region of the table, overlapping another
piece or touching the robot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dual_arm_htn.sim import scenarios as scen
from dual_arm_htn.sim.geometry import outline_distance
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.transforms import matrix_to_quat, quat_to_matrix, rot_z, yaw_of_quat

if TYPE_CHECKING:  # type hints only: the world imports nothing of this module
    from dual_arm_htn.sim.world import World

#: What a change may do.
ACTIONS = ("move", "turn", "remove")
#: The largest move (m, each of dx, dy) and turn (rad) asked of one change.
MAX_SHIFT = 0.3
MAX_TURN = 2 * math.pi
#: Smallest outline gap to the other pieces after a move or turn (m).
MIN_GAP = 0.003


def perturb(world: "World", piece_id: str, action: str, dx=0.0, dy=0.0, dyaw=0.0) -> str:
    """Move a piece by (dx, dy) on the table, turn it by ``dyaw`` about its vertical axis, or take
    it away; returns what was done, in words.

    :raises SimError: a change refused (the module's docstring says which); the world unchanged.
    """
    if action not in ACTIONS:
        raise SimError(f"unknown action {str(action)[:40]!r}: one of {', '.join(ACTIONS)}")
    values = (float(dx), float(dy), float(dyaw))
    if not all(math.isfinite(v) for v in values):
        raise SimError(f"dx, dy, dyaw must be finite, got {values}")
    dx, dy, dyaw = values
    if abs(dx) > MAX_SHIFT or abs(dy) > MAX_SHIFT or abs(dyaw) > MAX_TURN:
        raise SimError(f"a change moves at most {MAX_SHIFT} m and turns at most {MAX_TURN:.2f} rad")
    piece = world.piece_set.get(str(piece_id)[:100])
    if piece.inserted:
        raise SimError(f"piece {piece_id} is inserted")
    if world.held == piece_id:
        raise SimError(f"piece {piece_id} is in the gripper")
    if action == "remove":
        world.piece_set.take_away(piece_id)
        return f"piece {piece_id} ({piece.shape}) taken away"
    pos, quat = world.piece_pose(piece_id)
    new_pos = pos + (np.array([dx, dy, 0.0]) if action == "move" else 0.0)
    new_quat = quat if action == "move" else matrix_to_quat(rot_z(dyaw) @ quat_to_matrix(quat))
    _check_spot(world, piece_id, new_pos, new_quat)
    world.set_piece_pose(piece_id, new_pos, new_quat)
    if world.piece_set.touches_robot(piece_id):
        world.set_piece_pose(piece_id, pos, quat)
        raise SimError(f"piece {piece_id} would touch the robot there")
    if action == "move":
        return f"piece {piece_id} ({piece.shape}) moved by ({dx:+.3f}, {dy:+.3f}) m"
    return f"piece {piece_id} ({piece.shape}) turned by {math.degrees(dyaw):+.1f} deg"


def _check_spot(world: "World", piece_id: str, pos: np.ndarray, quat: np.ndarray) -> None:
    """The piece's new footprint lies in the pieces' region, clear of every other piece."""
    x, y = float(pos[0]), float(pos[1])
    if not (
        scen.REGION_X[0] <= x <= scen.REGION_X[1] and scen.REGION_Y[0] <= y <= scen.REGION_Y[1]
    ):
        raise SimError(
            f"piece {piece_id} would lie at ({x:.3f}, {y:.3f}), outside the pieces' region "
            f"x {scen.REGION_X}, y {scen.REGION_Y}"
        )
    puzzle = world.puzzle
    shape = world.pieces[piece_id].shape
    mine = scen.outline(scen.Placement(piece_id, shape, x, y, yaw_of_quat(quat)), puzzle)
    for other_id, other in world.pieces.items():
        if other_id == piece_id or other.inserted or other_id == world.held:
            continue
        p, q = world.piece_pose(other_id)
        theirs = scen.outline(
            scen.Placement(other_id, other.shape, float(p[0]), float(p[1]), yaw_of_quat(q)), puzzle
        )
        gap = outline_distance(mine, theirs)
        if gap < MIN_GAP:
            raise SimError(
                f"piece {piece_id} would be {gap * 1e3:.1f} mm from piece {other_id} "
                f"(at least {MIN_GAP * 1e3:.0f} mm)"
            )
