"""The simulated set-up as a ROS-free library: two WAMs, the table, the puzzle pieces and the ceiling
Kinect in PyBullet (DIRECT, no GUI).

Time is simulated and advances only inside :meth:`World.execute`, :meth:`World.gripper` and
:meth:`World.dwell` (240 Hz steps). The arms follow trajectories with PyBullet's position-control
motors (:mod:`~dual_arm_htn.sim.trajectory`); the pieces are dynamic bodies with friction, so a
finger swept against one pushes it (:mod:`~dual_arm_htn.sim.pieces`). A grasp is a fixed
constraint between the picker's tool frame and the piece, and a release at a cavity is decided by
the insertion rule (:mod:`~dual_arm_htn.sim.gripper`). The robot's bodies and collisions are
:mod:`~dual_arm_htn.sim.robot`, the camera :mod:`~dual_arm_htn.sim.camera`.

Used by the ``wam_driver`` node, the tests and the perception benchmark; not thread-safe (PyBullet is
not): call it from one thread.
"""

from __future__ import annotations

import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from dual_arm_htn.config import ARMS, Puzzle, load_puzzle, load_world, share_dir
from dual_arm_htn.sim import reference, trajectory
from dual_arm_htn.sim import scenarios as scen
from dual_arm_htn.sim.camera import OPTICAL_FRAME, Kinect
from dual_arm_htn.sim.gripper import Gripper, GripperResult
from dual_arm_htn.sim.params import SimError, load_sim_params
from dual_arm_htn.sim.pieces import Piece, Pieces
from dual_arm_htn.sim.robot import Robot, quiet
from dual_arm_htn.transforms import matrix_to_quat

URDF_PATH = share_dir() / "urdf" / "dual_arm_setup.urdf"


class World:
    """The PyBullet world of the set-up.

    :param scenario: a scenario name of ``config/scenarios``, a file path or ``"random"``.
    :param seed: seed of the random generator (for ``"random"``) and of the camera noise.
    :param params: overrides of ``config/sim.yaml`` by section, e.g.
        ``camera_noise={"pixel_sigma": 0.0}``.
    """

    def __init__(self, scenario: str = "s1_five_pieces", seed: int = 0, **params):
        self.params = load_sim_params(params)
        self.puzzle: Puzzle = load_puzzle()
        self.world_cfg = load_world()
        with quiet():  # PyBullet prints its build banner on fd 1
            self.client = p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        ph = self.params["physics"]
        self.dt = float(ph["time_step"])
        p.setTimeStep(self.dt)
        p.setGravity(0, 0, float(ph["gravity"]))
        p.setPhysicsEngineParameter(numSolverIterations=int(ph["solver_iterations"]))
        self._ticks = 0
        self._freeze_every = int(ph["freeze_check_every"])
        home = {a: self.world_cfg["arms"][a]["home"] for a in ARMS}
        self.robot = Robot(p, URDF_PATH, self.params, home)
        self._pieces = Pieces(p, self.robot, self.puzzle, self.params)
        self.hand = Gripper(p, self.robot, self._pieces, self.puzzle, self.world_cfg, self.params)
        self.camera = Kinect(
            self.world_cfg, self.params["camera_noise"], URDF_PATH, self._pieces.meshes, self._view
        )
        # The robot's description, by the names the tests and the driver use.
        self.urdf = self.robot.urdf
        self.arm_joints = self.robot.arm_joints
        self.joint_index = self.robot.joint_index
        self.limits = self.robot.limits
        self.link = self.robot.link
        self.sim_time = 0.0
        self.scenario_name = ""
        self.reset(scenario, seed)

    @property
    def pieces(self) -> Dict[str, Piece]:
        """id -> :class:`~dual_arm_htn.sim.pieces.Piece` of the current layout."""
        return self._pieces.items

    @property
    def held(self) -> str:
        """Id of the piece the picker holds ("" none)."""
        return self.hand.held

    @property
    def mistakes(self) -> int:
        """Releases at the cavity of another shape since the last reset."""
        return self.hand.mistakes

    # ----------------------------------------------------------------------------------------------
    # Reset and state
    # ----------------------------------------------------------------------------------------------
    def reset(self, scenario: str = "s1_five_pieces", seed: int = 0) -> List[str]:
        """Put the arms at home, remove every piece and spawn the scenario's pieces.

        :returns: the piece ids.
        :raises scenarios.ScenarioError: unknown scenario or invalid layout (the world is unchanged).
        """
        sc = (
            scenario
            if isinstance(scenario, scen.Scenario)
            else scen.load(str(scenario), int(seed), self.puzzle)
        )
        self.hand.reset()
        self._pieces.clear()
        self.sim_time = 0.0
        self.seed = int(seed)
        self.camera.reseed(self.seed)
        self.scenario_name = sc.name
        for arm in ARMS:
            self.robot.teleport(arm, np.asarray(self.world_cfg["arms"][arm]["home"], float))
        self._pieces.spawn(sc.pieces, float(self.world_cfg["table"]["top_z"]))
        return list(self.pieces)

    def joint_positions(self, arm: str) -> np.ndarray:
        """The 7 joint positions of one arm (rad)."""
        return self.robot.joint_positions(arm)

    def joint_velocities(self, arm: str) -> np.ndarray:
        """The 7 joint velocities of one arm (rad/s)."""
        return self.robot.joint_velocities(arm)

    def set_joint_positions(self, arm: str, q: Sequence[float]) -> None:
        """Teleport one arm to ``q`` (no time passes; for tests and set-up).

        :raises SimError: unknown arm, wrong length, NaN or a value outside the limits.
        """
        self.robot.check_arm(arm)
        q = self.robot.validate_positions(self.arm_joints[arm], q)
        self.robot.teleport(arm, q)
        self.hand.sync_held()
        self._pieces.tend(self.held)  # the arm may have jumped next to a frozen piece

    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a URDF link frame (``world`` is the identity)."""
        return self.robot.link_pose(link)

    def link_poses(self) -> Dict[str, np.ndarray]:
        """4x4 world poses of every URDF link frame (one PyBullet call)."""
        return self.robot.link_poses()

    def joint_links(self) -> List[Tuple[str, str, str, bool]]:
        """(joint name, parent link, child link, moves) of every URDF joint."""
        return [(j.name, j.parent, j.child, j.kind != "fixed") for j in self.urdf.joints.values()]

    def tool_pose(self, arm: str) -> np.ndarray:
        """4x4 world pose of an arm's tool frame (picker_tool / catcher_tool)."""
        return self.robot.tool_pose(arm)

    def cavity_poses(self) -> Dict[str, np.ndarray]:
        """World 4x4 poses of the cavity frames (z = outward normal, x = footprint x) now."""
        return self.hand.cavity_poses()

    def in_collision(self) -> Optional[str]:
        """The collision of the current configuration, without stepping (None = free)."""
        return self.robot.in_collision()

    def piece_pose(self, piece_id: str) -> Tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of a piece's frame: centre of its base face, z along the extrusion."""
        return self._pieces.pose(piece_id)

    def set_piece_pose(
        self, piece_id: str, position: Sequence[float], quaternion: Sequence[float]
    ) -> None:
        """Teleport a piece (its base-face centre to ``position``); releases it if held.

        :raises SimError: unknown or inserted piece, non-finite pose.
        """
        piece = self._pieces.get(piece_id)
        if piece.inserted:
            raise SimError(f"piece {piece_id} is inserted")
        pos, q = np.asarray(position, float), np.asarray(quaternion, float)
        if (
            pos.shape != (3,)
            or q.shape != (4,)
            or not (np.all(np.isfinite(pos)) and np.all(np.isfinite(q)))
        ):
            raise SimError("position needs 3 and quaternion 4 finite values")
        if self.held == piece_id:
            self.hand.drop()
        self._pieces.make_dynamic(piece)  # made static by hold_at_close_look without the arm
        self._pieces.place(piece, pos, q / np.linalg.norm(q))

    def world_state(self) -> dict:
        """Ground truth (tests and metrics only): pieces (id, shape, colour, position, quaternion,
        inserted, held), held id, inserted count, mistakes, sim time, scenario name."""
        out = []
        for pid, piece in self.pieces.items():
            pos, quat = self.piece_pose(pid)
            out.append(
                {
                    "id": pid,
                    "shape": piece.shape,
                    "colour": piece.colour,
                    "position": pos.tolist(),
                    "quaternion": quat.tolist(),
                    "inserted": piece.inserted,
                    "held": self.held == pid,
                }
            )
        return {
            "pieces": out,
            "held": self.held,
            "inserted": sum(p.inserted for p in self.pieces.values()),
            "mistakes": self.mistakes,
            "sim_time": self.sim_time,
            "scenario": self.scenario_name,
        }

    # ----------------------------------------------------------------------------------------------
    # Stepping
    # ----------------------------------------------------------------------------------------------
    def _advance(self) -> None:
        """One physics step of simulated time; every ``freeze_check_every`` steps the pieces
        are tended (frozen or thawed)."""
        self.robot.pb_step()
        self.sim_time += self.dt
        self._ticks += 1
        if self._ticks % self._freeze_every == 0:
            self._pieces.tend(self.hand.held)

    def step(self, tick: int) -> Optional[str]:
        """One physics step; a collision of the robot as text, or None (``tick`` counts the steps
        of the current motion: the explicit self-collision pairs are checked every few)."""
        self._advance()
        return self.robot.collision(tick)

    def _run(self, seconds: float, on_tick: Optional[Callable[[float], None]]) -> None:
        """Let ``seconds`` of simulated time pass with the arms holding their targets."""
        n = int(round(seconds / self.dt))
        self.robot.hold_still()
        for _k in range(n):
            self._advance()
            if on_tick:
                on_tick(self.sim_time)

    def dwell(self, seconds: float, on_tick: Optional[Callable[[float], None]] = None) -> float:
        """Let simulated time pass with the robot holding still.

        :raises SimError: seconds not in [0, 60].
        :returns: the simulated seconds that passed.
        """
        if not (math.isfinite(seconds) and 0.0 <= seconds <= 60.0):
            raise SimError(f"dwell seconds must be in [0, 60], got {seconds}")
        t0 = self.sim_time
        self._run(seconds, on_tick)
        return self.sim_time - t0

    def execute(
        self,
        joint_names: Sequence[str],
        points: Sequence[trajectory.Point],
        on_tick: Optional[Callable[[float], None]] = None,
        should_stop: Optional[Callable[[], bool]] = None,
    ) -> Tuple[bool, str, float]:
        """Follow a joint trajectory in simulated time with position control at the physics rate.

        :param joint_names: the 7 joints of one arm or the 14 of both, any order.
        :param points: ``(time_from_start, positions, velocities or None)`` with strictly increasing
            times; between points the reference is a cubic Hermite spline (velocities estimated when
            absent). If the first point is at t=0 it may differ from the current state by up to
            ``start_tolerance`` and is replaced by it; a first point at t>0 is reached from the
            current state.
        :param on_tick: called with the sim time after every step (the driver publishes /clock).
        :param should_stop: polled every ``cancel_check_every`` steps; True cancels (the arms stop
            where they are).
        :returns: (success, error, duration in simulated seconds).
        """
        return trajectory.follow(self, joint_names, points, on_tick, should_stop)

    # ----------------------------------------------------------------------------------------------
    # Gripper
    # ----------------------------------------------------------------------------------------------
    def gripper(
        self, command: str, on_tick: Optional[Callable[[float], None]] = None
    ) -> GripperResult:
        """Open or close the picker's gripper (takes ``gripper.time`` simulated seconds).

        Close: grasps the piece whose centre is within ``grasp_radius`` of picker_tool (a fixed
        constraint keeping the relative pose). Open: releases the held piece. At the sphere: if its
        base centre is within ``position_tolerance`` of a cavity's centre and its axis within
        ``axis_tolerance_deg`` of that cavity's normal, it goes in when the cavity is its own shape
        and its yaw matches the cavity's x modulo the shape's symmetry (inserted: it leaves the
        world); the cavity of another shape is a mistake (counted; the piece goes back where it was
        picked up); its own cavity misaligned, or anywhere else near the sphere, does not fit (back
        where picked up, success False). Elsewhere over the table it is put down on the table under
        the TCP, upright with its yaw kept.
        """
        t0 = self.sim_time
        gt = float(self.params["gripper"]["time"])
        if command == "close":
            self._run(gt, on_tick)
            if not self.held:
                pid = self.hand.piece_at_tool()
                if pid:
                    self.hand.attach(pid)
            return GripperResult(True, "", self.held, "", False, self.sim_time - t0)
        if command != "open":
            return GripperResult(
                False,
                f"unknown gripper command {command!r}; use 'open' or 'close'",
                self.held,
                "",
                False,
                0.0,
            )
        if not self.held:
            self._run(gt, on_tick)
            return GripperResult(True, "", "", "", False, self.sim_time - t0)
        r = self.hand.release()
        self._run(gt, on_tick)
        return GripperResult(r.success, r.error, "", r.inserted, r.mistake, self.sim_time - t0)

    def hold_at_close_look(self, piece_id: str, use_arm: bool = True) -> bool:
        """Put a piece at the close-look pose as if the picker held it there after a top grasp:
        tool z up at ``close_look.position``, the piece's base face up towards the camera.

        With ``use_arm`` the picker is moved there (reference IK, teleport) and grasps the piece; if
        IK fails, or without ``use_arm``, only the piece is teleported and made static (mass 0)
        until the next reset or :meth:`set_piece_pose`.

        :returns: True when the arm holds it.
        """
        piece = self._pieces.get(piece_id)
        if piece.inserted:
            raise SimError(f"piece {piece_id} is inserted")
        pos = np.asarray(self.world_cfg["close_look"]["position"], float)
        if self.held:
            self.hand.drop()
        h = self.puzzle.height
        # Tool z up; its yaw is free, so try a few. The piece is the grasp's mirror: z down, x along
        # the tool x, centre at the TCP.
        for yaw in (0.0, math.pi / 2, -math.pi / 2, math.pi) if use_arm else ():
            c, s = math.cos(yaw), math.sin(yaw)
            tool_r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            q = reference.ik(
                self,
                "picker",
                pos,
                matrix_to_quat(tool_r),
                seed=[0.0, -0.4, 0.0, 1.8, 0.0, -0.6, 0.0],
            )
            if q is None:
                continue
            piece_r = tool_r @ np.diag([1.0, -1.0, -1.0])
            self.robot.teleport("picker", q)
            pick = piece.pick_pose or self.piece_pose(piece_id)
            self._pieces.place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
            self.hand.attach(piece_id)
            piece.pick_pose = pick
            return True
        piece_r = np.diag([1.0, -1.0, -1.0])
        self._pieces.place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
        self._pieces.make_static(piece)
        return False

    # ----------------------------------------------------------------------------------------------
    # Camera
    # ----------------------------------------------------------------------------------------------
    def camera_model(self) -> Tuple[np.ndarray, np.ndarray, int, int]:
        """(K 3x3, T_world_optical 4x4, width, height) of the ceiling Kinect."""
        return self.camera.model(self.link_pose(OPTICAL_FRAME))

    def render_camera(
        self, noise: bool = True
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Render the ceiling Kinect (TinyRenderer) with the ``camera_noise`` model.

        :returns: (rgb HxWx3 uint8, depth HxW float32 metres along the optical axis, K 3x3,
            T_world_optical 4x4).
        """
        return self.camera.render(self.link_pose(OPTICAL_FRAME), noise)

    def render_view(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """A picture of the world now: :func:`~dual_arm_htn.sim.scenery.render_view` (eye, target,
        up, width, height, fov_deg, near, far, shadow) of the render-only copy, synced first."""
        return self.camera.render_view(*view, **options)

    def _view(self):
        """What the pictures show: every arm joint by name, the pieces not inserted."""
        states = self.robot.pb_states
        joints = {
            n: s[0]
            for a in ARMS
            for n, s in zip(self.arm_joints[a], states(self.robot.id, self.robot.motor_args[0][a]))
        }
        return joints, self._pieces.render_state()

    def close(self) -> None:
        """Disconnect from PyBullet."""
        self.camera.close()
        try:
            self.client.disconnect()
        except pb.error:
            pass
