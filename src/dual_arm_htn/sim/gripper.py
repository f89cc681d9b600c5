"""The picker's gripper and the insertion rule.

A grasp is a fixed constraint between the picker's tool frame and the piece (no finger contact
model). A release at the sphere is decided by the insertion rule (:meth:`Gripper.release`): the
piece goes in when it is at its own cavity, aligned; at another shape's cavity it is a mistake
(counted, the piece goes back where it was picked up); anywhere else near the sphere it does not
fit; over the table it is put down under the tool.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np
import pybullet as pb

from dual_arm_htn.config import Puzzle
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.pieces import Piece, Pieces
from dual_arm_htn.sim.robot import Robot
from dual_arm_htn.transforms import (
    angle_between,
    matrix_to_quat,
    quat_to_matrix,
    transform,
    wrap_symmetric,
    yaw_quat,
)

#: Links of the picker's hand: the held piece does not collide with them (the open-hand model).
HAND_LINKS = ("picker_gripper_link", "picker_link_7", "picker_tool")


@dataclass
class GripperResult:
    """What a gripper command did.

    :param success: the command was carried out as asked (False also when a release at a cavity did
        not fit its own shape because it was misaligned).
    :param error: why not, or "".
    :param held: id of the piece held afterwards ("" none).
    :param inserted: id of the piece this release inserted ("" none).
    :param mistake: this release put a piece at the cavity of another shape.
    :param duration: simulated seconds the command took.
    """

    success: bool
    error: str
    held: str
    inserted: str
    mistake: bool
    duration: float


@dataclass
class Release:
    """What the insertion rule made of a release: (success, error, inserted id, mistake)."""

    success: bool
    error: str
    inserted: str
    mistake: bool


class Gripper:
    """The picker's gripper: what it holds and what a release does.

    :param client: the world's ``BulletClient``.
    :param robot: the robot.
    :param pieces: the pieces.
    :param puzzle: the puzzle (cavities, sphere, symmetries).
    :param world_cfg: ``config/world.yaml`` (the table).
    :param params: ``config/sim.yaml`` (sections ``gripper``, ``insertion``).
    """

    def __init__(
        self, client, robot: Robot, pieces: Pieces, puzzle: Puzzle, world_cfg: dict, params: dict
    ):
        self._p = client
        self.robot = robot
        self.pieces = pieces
        self.puzzle = puzzle
        self.world_cfg = world_cfg
        self.params = params
        self.held = ""
        self.mistakes = 0
        self._grasp: Optional[Tuple[int, str]] = None  # (constraint id, piece id)
        self._time = float(params["gripper"]["time"])
        # The command under way: (command, start time, end time, what its release did).
        self._job: Optional[Tuple[str, float, float, Optional[Release]]] = None
        #: a command is under way
        self.busy = False

    def reset(self) -> None:
        """Let go of the held piece (before the pieces are removed), forget a command under way
        and clear the mistake count."""
        self.release_constraint()
        self.held = ""
        self.mistakes = 0
        self._job = None
        self.busy = False

    # ----------------------------------------------------------------------------------------------
    # Commands
    # ----------------------------------------------------------------------------------------------
    def start(self, command: str, now: float, dt: float) -> None:
        """Start ``"open"`` (a held piece is let go at once: :meth:`release`) or ``"close"`` (what
        is at the tool is held when the command ends) at simulated time ``now``; the command ends
        ``gripper.time`` later, rounded to physics steps of ``dt``.

        :raises SimError: an unknown command, or the last one is still under way.
        """
        if command not in ("open", "close"):
            raise SimError(f"unknown gripper command {command!r}; use 'open' or 'close'")
        if self._job is not None:
            raise SimError("the gripper is still carrying out its last command")
        release = self.release() if command == "open" and self.held else None
        self._job = (command, now, now + int(round(self._time / dt)) * dt, release)
        self.busy = True

    def poll(self, now: float, dt: float) -> Optional[GripperResult]:
        """After a physics step: the result of the command under way once its time is up."""
        command, t0, end, release = self._job
        if now < end - dt / 2:
            return None
        self._job = None
        self.busy = False
        if command == "close":
            if not self.held:
                pid = self.piece_at_tool()
                if pid:
                    self.attach(pid)
            return GripperResult(True, "", self.held, "", False, now - t0)
        if release is None:
            return GripperResult(True, "", "", "", False, now - t0)
        return GripperResult(
            release.success, release.error, "", release.inserted, release.mistake, now - t0
        )

    # ----------------------------------------------------------------------------------------------
    # Grasp
    # ----------------------------------------------------------------------------------------------
    def piece_at_tool(self) -> str:
        """The piece whose centre is nearest picker_tool within ``grasp_radius`` ("" none)."""
        tcp = self.robot.tool_pose("picker")[:3, 3]
        best, best_d = "", float(self.params["gripper"]["grasp_radius"])
        for pid, piece in self.pieces.items.items():
            if piece.inserted:
                continue
            d = float(np.linalg.norm(self.pieces.centre(piece) - tcp))
            if d <= best_d:
                best, best_d = pid, d
        return best

    def attach(self, pid: str) -> None:
        """Hold piece ``pid`` where it is relative to the tool (a fixed constraint)."""
        piece = self.pieces.items[pid]
        self.pieces.thaw(piece)
        piece.pick_pose = self.pieces.pose(pid)
        part = self.robot.link["picker_tool"]
        com, quat = self._p.getBasePositionAndOrientation(piece.body)
        rel = np.linalg.inv(self.robot.part_com(part)) @ transform(com, quat)
        cid = self._p.createConstraint(
            self.robot.id,
            part,
            piece.body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=list(rel[:3, 3]),
            childFramePosition=[0, 0, 0],
            parentFrameOrientation=list(matrix_to_quat(rel[:3, :3])),
        )
        self._p.changeConstraint(cid, maxForce=500.0)
        # The gripper model is the open hand: the held piece must not fight its fingers.
        for part in self._hand_parts():
            self._p.setCollisionFilterPair(self.robot.id, piece.body, part, -1, 0)
        self._grasp = (cid, pid)
        self.held = pid

    def release_constraint(self) -> None:
        """Remove the grasp's constraint (the piece is free; ``held`` is left to the caller)."""
        if self._grasp is None:
            return
        cid, pid = self._grasp
        self._p.removeConstraint(cid)
        items = self.pieces.items
        if pid in items and not items[pid].inserted:
            for part in self._hand_parts():
                self._p.setCollisionFilterPair(self.robot.id, items[pid].body, part, -1, 1)
        self._grasp = None

    def drop(self) -> None:
        """Let go of the held piece where it is (no insertion rule)."""
        self.release_constraint()
        self.held = ""

    def _hand_parts(self) -> List[int]:
        return sorted({self.robot.link[n] for n in HAND_LINKS})

    def sync_held(self) -> None:
        """After a teleport of the picker, carry the held piece along (the constraint alone would
        drag it over several steps)."""
        if not self._grasp:
            return
        cid, pid = self._grasp
        info = self._p.getConstraintInfo(cid)
        rel = transform(info[6], info[8])
        t = self.robot.part_com(self.robot.link["picker_tool"]) @ rel
        body = self.pieces.items[pid].body
        self._p.resetBasePositionAndOrientation(
            body, list(t[:3, 3]), list(matrix_to_quat(t[:3, :3]))
        )
        self._p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])

    # ----------------------------------------------------------------------------------------------
    # The fingers' gap
    # ----------------------------------------------------------------------------------------------
    def finger_gap(self, pid: str) -> float:
        """The gap (m) at which the fingers close on piece ``pid``: its footprint's extent along
        the tool x, the axis along which the fingers close."""
        piece = self.pieces.items[pid]
        _, quat = self.pieces.pose(pid)
        r = quat_to_matrix(quat)
        poly = np.asarray(self.puzzle.shapes[piece.shape].polygon, dtype=float)
        x = self.robot.tool_pose("picker")[:3, 0]
        along = poly @ (r[:, :2].T @ x)
        return float(along.max() - along.min())

    def between_fingers(self) -> Optional[str]:
        """The piece held, or else the one at the tool (a close would hold it), or None."""
        return self.held or self.piece_at_tool() or None

    def command_for_gap(self, gap: float) -> str:
        """What commanding the fingers to ``gap`` (m) does: ``"close"`` when it is narrower than
        the piece between the fingers (it is held) or, with none, than the open gap; ``"open"``
        otherwise (a held piece is let go)."""
        pid = self.between_fingers()
        width = self.finger_gap(pid) if pid else float(self.params["gripper"]["open_gap"])
        return "close" if gap < width else "open"

    # ----------------------------------------------------------------------------------------------
    # Release and insertion
    # ----------------------------------------------------------------------------------------------
    def cavity_poses(self) -> Dict[str, np.ndarray]:
        """World 4x4 poses of the cavity frames (z = outward normal, x = footprint x) now."""
        t_s = self.robot.tool_pose("catcher")
        out = {}
        for name, cav in self.puzzle.cavities.items():
            t = np.eye(4)
            t[:3, :3] = cav.rotation
            t[:3, 3] = cav.position
            out[name] = t_s @ t
        return out

    def release(self) -> Release:
        """Let go of the held piece and apply the insertion rule to it."""
        piece = self.pieces.items[self.held]
        self.drop()
        ins = self.params["insertion"]
        base, quat = self.pieces.pose(piece.id)
        r = quat_to_matrix(quat)
        sphere = self.robot.tool_pose("catcher")[:3, 3]
        near_sphere = np.linalg.norm(base - sphere) <= self.puzzle.sphere_radius + float(
            ins["sphere_margin"]
        )
        cav_name, cav_t, cav_d = None, None, float("inf")
        for name, t in self.cavity_poses().items():
            d = float(np.linalg.norm(base - t[:3, 3]))
            if d < cav_d:
                cav_name, cav_t, cav_d = name, t, d
        axis_err = angle_between(r[:, 2], cav_t[:3, 2])
        if cav_d <= float(ins["position_tolerance"]) and axis_err <= math.radians(
            float(ins["axis_tolerance_deg"])
        ):
            if cav_name != piece.shape:
                self.mistakes += 1
                self._put_back(piece)
                return Release(True, "", "", True)
            # Yaw of the piece x about the normal, relative to the cavity x.
            n, cx = cav_t[:3, 2], cav_t[:3, 0]
            px = r[:, 0] - np.dot(r[:, 0], n) * n
            yaw = math.atan2(np.dot(np.cross(cx, px), n), np.dot(cx, px))
            yaw_err = wrap_symmetric(yaw, self.puzzle.shapes[piece.shape].symmetry)
            if yaw_err <= math.radians(float(ins["yaw_tolerance_deg"])):
                self.pieces.remove(piece, (cav_t[:3, 3].copy(), matrix_to_quat(cav_t[:3, :3])))
                return Release(True, "", piece.id, False)
            self._put_back(piece)
            return Release(
                False,
                f"piece {piece.id} did not fit its {cav_name} cavity: yaw off by "
                f"{math.degrees(yaw_err):.1f} deg (> {ins['yaw_tolerance_deg']}); put back where "
                "it was picked up",
                "",
                False,
            )
        if near_sphere:
            self._put_back(piece)
            return Release(
                False,
                f"piece {piece.id} released at the sphere but not at a cavity (nearest {cav_name}: "
                f"{cav_d * 1000:.0f} mm, axis {math.degrees(axis_err):.0f} deg); put back where it "
                "was picked up",
                "",
                False,
            )
        tcp = self.robot.tool_pose("picker")[:3, 3]
        t = self.world_cfg["table"]
        (cx0, cy0), (sx, sy) = t["center"], t["size"]
        if abs(tcp[0] - cx0) <= sx / 2 - 0.02 and abs(tcp[1] - cy0) <= sy / 2 - 0.02:
            yaw = math.atan2(r[1, 0], r[0, 0]) if abs(r[2, 0]) < 0.99 else 0.0
            self.pieces.place(
                piece, np.array([tcp[0], tcp[1], float(t["top_z"]) + 1e-4]), yaw_quat(yaw)
            )
            return Release(True, "", "", False)
        self._put_back(piece)
        return Release(
            False,
            f"piece {piece.id} released away from the table and the sphere; put back where it was "
            "picked up",
            "",
            False,
        )

    def _put_back(self, piece: Piece) -> None:
        if piece.pick_pose is not None:
            self.pieces.place(
                piece, piece.pick_pose[0] + np.array([0, 0, 1e-4]), piece.pick_pose[1]
            )
