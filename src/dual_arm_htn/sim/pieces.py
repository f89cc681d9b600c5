"""The puzzle pieces as PyBullet bodies: their shapes, spawning a layout, placing and reading them,
and freezing the ones at rest.

A sleeping piece still costs PyBullet a narrow-phase test against the table every step (a fifth of a
step for ten pieces); a static one costs nothing. So a piece at rest with no robot part near is
frozen (mass 0) and thawed (its mass back, asleep) as soon as one comes within ``freeze_margin``:
the margin covers what a link can travel between two checks, so nothing ever touches a frozen
piece. Physically it is the same piece asleep.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb

from dual_arm_htn.config import Puzzle
from dual_arm_htn.sim.geometry import prism_mesh
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.robot import Robot, boxes_overlap
from dual_arm_htn.transforms import quat_to_matrix, yaw_quat

#: Physics steps a new layout settles before its pieces freeze (world time, not robot time).
SETTLE_STEPS = 24


@dataclass
class Piece:
    """One piece of the puzzle in the world."""

    id: str
    shape: str
    colour: str
    body: int
    inserted: bool = False
    static: bool = False  # floating at the close-look pose without the arm (mass 0)
    frozen: bool = False  # at rest with no robot part near: static until something comes near
    box: Optional[np.ndarray] = None  # its AABB (2x3) while frozen
    pick_pose: Optional[Tuple[np.ndarray, np.ndarray]] = None  # base pose when last grasped
    last_pose: Optional[Tuple[np.ndarray, np.ndarray]] = None  # kept once the body is removed


class Pieces:
    """The pieces of the current layout (``self.items``: id -> :class:`Piece`).

    :param client: the world's ``BulletClient``.
    :param robot: the robot (its parts thaw the pieces they come near).
    :param puzzle: the puzzle (shapes, height, colours).
    :param params: ``config/sim.yaml``.
    """

    def __init__(self, client, robot: Robot, puzzle: Puzzle, params: dict):
        self._p = client
        self.robot = robot
        self.puzzle = puzzle
        self._pp = params["pieces"]
        self._margin = float(params["physics"]["freeze_margin"])
        self.items: Dict[str, Piece] = {}
        #: ids of the pieces taken away since the last layout (:meth:`take_away`).
        self.removed: List[str] = []
        self._make_shapes()

    def _make_shapes(self) -> None:
        """One collision shape (convex hull of the prism: PyBullet's mesh shapes for dynamic bodies
        are convex, so the cross's corners are filled) per shape and its exact visual mesh for the
        pictures (:class:`~dual_arm_htn.sim.scenery.Scenery`), centred on the piece's centre of
        mass (mid-height)."""
        h = self.puzzle.height
        self.shape_ids: Dict[str, Tuple[int, float]] = {}  # shape -> (collision shape, mass)
        self.meshes: Dict[str, tuple] = {}
        for name, shape in self.puzzle.shapes.items():
            verts, idx, norms = prism_mesh(shape.polygon, -h / 2, h / 2)
            # The hull needs each corner once (the render mesh repeats them per face).
            corners = [[float(x), float(y), z] for z in (-h / 2, h / 2) for x, y in shape.polygon]
            col = self._p.createCollisionShape(pb.GEOM_MESH, vertices=corners)
            self.meshes[name] = (verts, idx, norms, list(self.puzzle.rgb(shape.colour)) + [1.0])
            mass = float(self._pp["density"]) * shape.area * h
            self.shape_ids[name] = (col, mass)

    # ----------------------------------------------------------------------------------------------
    # Layout
    # ----------------------------------------------------------------------------------------------
    def clear(self) -> None:
        """Remove every piece from the world."""
        for piece in self.items.values():
            if not piece.inserted:
                self._p.removeBody(piece.body)
        self.items.clear()
        self.removed.clear()

    def spawn(self, placements, top_z: float) -> None:
        """Add the pieces of a layout (:class:`~dual_arm_htn.sim.scenarios.Placement` list) on the
        table top at ``top_z``, let them settle and freeze them."""
        for pl in placements:
            col, mass = self.shape_ids[pl.shape]
            body = self._p.createMultiBody(
                baseMass=mass,
                baseCollisionShapeIndex=col,
                basePosition=[pl.x, pl.y, top_z + self.puzzle.height / 2 + 1e-4],
                baseOrientation=list(yaw_quat(pl.yaw)),
            )
            # Resting pieces sleep (a contact with a moving link wakes them): most of the physics
            # cost of a step is otherwise the pieces idling on the table.
            self._p.changeDynamics(
                body,
                -1,
                lateralFriction=float(self._pp["lateral_friction"]),
                spinningFriction=float(self._pp["spinning_friction"]),
                restitution=0.0,
                activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
            )
            self._p.setCollisionFilterPair(self.robot.id, body, -1, -1, 0)  # the twin carries it
            self.items[pl.id] = Piece(pl.id, pl.shape, self.puzzle.shapes[pl.shape].colour, body)
        # Let the new pieces settle on the table (world time, not robot time), then freeze them.
        for _ in range(SETTLE_STEPS):
            self.robot.pb_step()
        for piece in self.items.values():
            self.freeze(piece)

    def get(self, piece_id: str) -> Piece:
        """:raises SimError: no piece ``piece_id``."""
        if piece_id not in self.items:
            raise SimError(f"unknown piece {piece_id!r}; known: {sorted(self.items)}")
        return self.items[piece_id]

    def pose(self, piece_id: str) -> Tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of a piece's frame: centre of its base face, z along the extrusion
        (where it went in, once inserted)."""
        piece = self.get(piece_id)
        if piece.inserted:
            return piece.last_pose
        pos, quat = self._p.getBasePositionAndOrientation(piece.body)
        r = quat_to_matrix(quat)
        return np.asarray(pos) - r[:, 2] * self.puzzle.height / 2, np.asarray(quat)

    def centre(self, piece: Piece) -> np.ndarray:
        """A piece's centre of mass (world)."""
        return np.asarray(self._p.getBasePositionAndOrientation(piece.body)[0])

    def place(self, piece: Piece, base: np.ndarray, quat: np.ndarray) -> None:
        """Teleport a piece: the centre of its base face to ``base``, at rest."""
        self.thaw(piece)
        r = quat_to_matrix(quat)
        com = base + r[:, 2] * self.puzzle.height / 2
        self._p.resetBasePositionAndOrientation(piece.body, list(com), list(quat))
        self._p.resetBaseVelocity(piece.body, [0, 0, 0], [0, 0, 0])
        # A sleeping body stays where it is put, even in the air: wake it (it sleeps again at rest).
        self._p.changeDynamics(piece.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP)

    def check_pose(self, piece_id: str, position, quaternion) -> None:
        """:raises SimError: unknown or inserted piece, a pose that is not 3 and 4 finite values."""
        if self.get(piece_id).inserted:
            raise SimError(f"piece {piece_id} is inserted")
        pos, q = np.asarray(position, float), np.asarray(quaternion, float)
        if pos.shape != (3,) or q.shape != (4,) or not np.all(np.isfinite(np.r_[pos, q])):
            raise SimError("position needs 3 and quaternion 4 finite values")

    def set_pose(self, piece_id: str, position, quaternion) -> None:
        """Teleport a piece (checked by :meth:`check_pose`), dynamic again if it was static."""
        self.check_pose(piece_id, position, quaternion)
        piece, q = self.items[piece_id], np.asarray(quaternion, float)
        self.make_dynamic(piece)
        self.place(piece, np.asarray(position, float), q / np.linalg.norm(q))

    def state(self, held: str) -> List[dict]:
        """Every piece as ground truth: id, shape, colour, position, quaternion, inserted, held."""
        out = []
        for pid, piece in self.items.items():
            pos, quat = self.pose(pid)
            out.append(
                {
                    "id": pid,
                    "shape": piece.shape,
                    "colour": piece.colour,
                    "position": pos.tolist(),
                    "quaternion": quat.tolist(),
                    "inserted": piece.inserted,
                    "held": held == pid,
                }
            )
        return out

    def make_static(self, piece: Piece) -> None:
        """Mass 0: the piece floats where it is until :meth:`make_dynamic`."""
        self._p.changeDynamics(piece.body, -1, mass=0.0)
        piece.static = True

    def make_dynamic(self, piece: Piece) -> None:
        """Undo :meth:`make_static`."""
        if piece.static:
            self._p.changeDynamics(piece.body, -1, mass=self.shape_ids[piece.shape][1])
            piece.static = False

    def take_away(self, piece_id: str) -> None:
        """Someone takes the piece off the table: it leaves the layout (:attr:`removed` names it)."""
        piece = self.items.pop(piece_id)
        self._p.removeBody(piece.body)
        self.removed.append(piece_id)

    def touches_robot(self, piece_id: str) -> bool:
        """Whether the piece's body touches a moving part of the robot (within 1 mm); the fixed
        set-up (the base part, -1: the table among it) does not count."""
        body = self.get(piece_id).body
        return any(c[3] >= 0 for c in self._p.getClosestPoints(self.robot.id, body, 0.001))

    def remove(self, piece: Piece, where: Tuple[np.ndarray, np.ndarray]) -> None:
        """The piece leaves the world (inserted at the pose ``where``)."""
        piece.last_pose = where
        piece.inserted = True
        self._p.removeBody(piece.body)

    # ----------------------------------------------------------------------------------------------
    # Freezing
    # ----------------------------------------------------------------------------------------------
    def freeze(self, piece: Piece) -> None:
        """Make a piece at rest static (see the module's docstring)."""
        if piece.frozen or piece.static or piece.inserted:
            return
        self._p.changeDynamics(piece.body, -1, mass=0.0)
        # A static body keeps moving at the velocity it had (kinematically): stop it.
        self._p.resetBaseVelocity(piece.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        piece.frozen = True
        lo, hi = self.robot.pb_aabb(piece.body, -1)
        piece.box = np.array([lo, hi])

    def thaw(self, piece: Piece) -> None:
        """Make a frozen piece dynamic again."""
        if not piece.frozen:
            return
        # Dynamic again but asleep, as it was before it froze: a contact wakes it, nothing else
        # (awake at rest, the contact solver's jitter would creep it by tenths of a millimetre).
        self._p.changeDynamics(piece.body, -1, mass=self.shape_ids[piece.shape][1])
        self._p.changeDynamics(piece.body, -1, activationState=pb.ACTIVATION_STATE_SLEEP)
        piece.frozen = False
        piece.box = None

    def tend(self, held: str) -> None:
        """Thaw the frozen pieces that a robot part or a moving piece comes near; freeze the
        others at rest with nothing near (the held piece never)."""
        pieces = [q for q in self.items.values() if not (q.inserted or q.static)]
        if not pieces:
            return
        m = self._margin
        robot, aabb = self.robot.id, self.robot.pb_aabb
        parts = [aabb(robot, j) for j in self.robot.moving_parts]
        if all(q.frozen for q in pieces):
            # Most of the time: every piece frozen and the arms away from all of them.
            lo = np.min([q.box[0] for q in pieces], axis=0) - m
            hi = np.max([q.box[1] for q in pieces], axis=0) + m
            if not any(boxes_overlap((lo, hi), part) for part in parts):
                return
        parts = np.array(parts)
        boxes = np.array([q.box if q.frozen else aabb(q.body, -1) for q in pieces], dtype=float)
        moving = np.array([not q.frozen and self._moving(q) for q in pieces])
        near = _overlaps(boxes, parts, m).any(axis=1)
        if moving.any():  # near a moving piece (itself excepted)
            near |= _overlaps(boxes, boxes[moving], m).sum(axis=1) > moving
        for q, close, moves in zip(pieces, near, moving):
            if q.frozen and close:
                self.thaw(q)
            elif not (q.frozen or close or moves or q.id == held):
                self.freeze(q)

    def _moving(self, piece: Piece) -> bool:
        v, w = self._p.getBaseVelocity(piece.body)
        return max(map(abs, v)) >= 1e-3 or max(map(abs, w)) >= 1e-2

    def render_state(self) -> Dict[str, Tuple[str, Sequence[float], Sequence[float]]]:
        """id -> (shape, centre-of-mass position, quaternion) of the pieces not inserted."""
        out = {}
        for pid, piece in self.items.items():
            if not piece.inserted:
                pos, quat = self._p.getBasePositionAndOrientation(piece.body)
                out[pid] = (piece.shape, pos, quat)
        return out


def _overlaps(a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
    """(N, M) booleans: box i of ``a`` (N, 2, 3) grown by ``margin`` overlaps box j of ``b``."""
    if len(b) == 0:
        return np.zeros((len(a), 0), bool)
    lo, hi = a[:, None, 0] - margin, a[:, None, 1] + margin
    return np.all((lo <= b[None, :, 1]) & (b[None, :, 0] <= hi), axis=2)
