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

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from dual_arm_htn.config import ARMS, Puzzle, load_puzzle, load_world, share_dir
from dual_arm_htn.sim import scenarios as scen
from dual_arm_htn.sim import trajectory
from dual_arm_htn.sim.blocking import BlockingCalls
from dual_arm_htn.sim.camera import Kinect
from dual_arm_htn.sim.gripper import Gripper, GripperResult
from dual_arm_htn.sim.params import SimError, load_sim_params  # noqa: F401 (the world's error)
from dual_arm_htn.sim.pieces import Piece, Pieces
from dual_arm_htn.sim.robot import Robot, quiet
from dual_arm_htn.sim.trajectory import RUNNING, SETTLING, WAITING

URDF_PATH = share_dir() / "urdf" / "dual_arm_setup.urdf"


class World:
    """The PyBullet world of the set-up.

    :param scenario: a scenario name of ``config/scenarios``, a file path or ``"random[-N][-clutter]"``.
    :param seed: seed of the random generator (for ``"random"``) and of the camera noise.
    :param urdf: the set-up's URDF as text (the ``robot_description`` parameter); default: the
        committed ``urdf/dual_arm_setup.urdf``.
    :param params: overrides of ``config/sim.yaml`` by section, e.g.
        ``camera_noise={"pixel_sigma": 0.0}``.
    """

    def __init__(
        self,
        scenario: str = "s1_five_pieces",
        seed: int = 0,
        urdf: Optional[str] = None,
        **params,
    ):
        self.params = load_sim_params(params)
        # PyBullet loads a URDF from a file only: a given text goes to one of this world's own.
        self._urdf_file = None
        if urdf is not None:
            self._urdf_file = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
            self._urdf_file.write(urdf)
            self._urdf_file.close()
        urdf_path = Path(self._urdf_file.name) if self._urdf_file else URDF_PATH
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
        self.robot = Robot(p, urdf_path, self.params, home)
        self.piece_set = Pieces(p, self.robot, self.puzzle, self.params)
        self.hand = Gripper(p, self.robot, self.piece_set, self.puzzle, self.world_cfg, self.params)
        self.camera = Kinect(
            self.world_cfg, self.params["camera_noise"], urdf_path, self.robot, self.piece_set
        )
        # The robot's description, by the names the tests and the driver use.
        self.urdf = self.robot.urdf
        self.arm_joints = self.robot.arm_joints
        self.joint_index = self.robot.joint_index
        self.limits = self.robot.limits
        self.link = self.robot.link
        self._control = self.params["control"]
        #: arm -> its :class:`~dual_arm_htn.sim.trajectory.Motion` (waiting or running).
        self.motions: Dict[str, trajectory.Motion] = {}
        # The motor call of each arm's joints and of both (key None), bound once.
        self._motor = {a: self.robot.motor_call([a]) for a in ARMS}
        self._motor[None] = self.robot.motor_call(ARMS)
        self._half_dt = self.dt / 2
        self.sim_time = 0.0
        self.scenario_name = ""
        self._blocking = BlockingCalls(self)
        self.reset(scenario, seed)

    @property
    def pieces(self) -> Dict[str, Piece]:
        """id -> :class:`~dual_arm_htn.sim.pieces.Piece` of the current layout."""
        return self.piece_set.items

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
        for arm in list(self.motions):
            self.cancel(arm, "the simulation was reset")
        self.hand.reset()
        self.piece_set.clear()
        self.sim_time = 0.0
        self.seed = int(seed)
        self.camera.reseed(self.seed)
        self.scenario_name = sc.name
        #: the layout of the last reset
        self.layout = sc
        for arm in ARMS:
            self.robot.teleport(arm, np.asarray(self.world_cfg["arms"][arm]["home"], float))
        self.piece_set.spawn(sc.pieces, float(self.world_cfg["table"]["top_z"]))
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
        self.piece_set.tend(self.held)  # the arm may have jumped next to a frozen piece

    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a URDF link frame (``world`` is the identity)."""
        return self.robot.link_pose(link)

    def link_poses(self) -> Dict[str, np.ndarray]:
        """4x4 world poses of every URDF link frame (one PyBullet call)."""
        return self.robot.link_poses()

    def joint_state(self) -> Tuple[List[str], np.ndarray, np.ndarray, np.ndarray]:
        """Both arms' joints, picker first: (names, positions rad, velocities rad/s, the motors'
        efforts N m), in one PyBullet call."""
        idx = self.robot.motor_args[0]
        names = [n for a in ARMS for n in self.arm_joints[a]]
        states = self.robot.pb_states(self.robot.id, [j for a in ARMS for j in idx[a]])
        q, qd, effort = (np.array([s[i] for s in states]) for i in (0, 1, 3))
        return names, q, qd, effort

    def tool_pose(self, arm: str) -> np.ndarray:
        """4x4 world pose of an arm's tool frame (picker_tool / catcher_tool)."""
        return self.robot.tool_pose(arm)

    def cavity_poses(self) -> Dict[str, np.ndarray]:
        """World 4x4 poses of the cavity frames (z = outward normal, x = footprint x) now."""
        return self.hand.cavity_poses()

    def in_collision(self) -> Optional[str]:
        """The collision of the current configuration, without stepping (None = free)."""
        return self.robot.in_collision()

    def contact(self) -> Optional[str]:
        """The robot's collision as the physics saw it at its last step (its contacts) and the
        explicit pairs now, as text (None = free): the test :meth:`tick` stops an arm with. Unlike
        :meth:`in_collision`, no new collision detection between two steps (it would change the
        contacts the next step starts from)."""
        hit = self.robot.collision(0)
        return hit.text if hit else None

    def piece_pose(self, piece_id: str) -> Tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of a piece's frame: centre of its base face, z along the extrusion."""
        return self.piece_set.pose(piece_id)

    def set_piece_pose(
        self, piece_id: str, position: Sequence[float], quaternion: Sequence[float]
    ) -> None:
        """Teleport a piece (its base-face centre to ``position``); releases it if held.

        :raises SimError: unknown or inserted piece, non-finite pose.
        """
        self.piece_set.check_pose(piece_id, position, quaternion)
        if self.held == piece_id:
            self.hand.drop()
        self.piece_set.set_pose(piece_id, position, quaternion)

    def world_state(self) -> dict:
        """Ground truth (tests and metrics only): pieces (id, shape, colour, position, quaternion,
        inserted, held), held id, inserted count, mistakes, sim time, scenario name, the ids of
        the pieces taken away (:mod:`~dual_arm_htn.sim.perturb`)."""
        return {
            "removed": list(self.piece_set.removed),
            "pieces": self.piece_set.state(self.held),
            "held": self.held,
            "inserted": sum(p.inserted for p in self.pieces.values()),
            "mistakes": self.mistakes,
            "sim_time": self.sim_time,
            "scenario": self.scenario_name,
        }

    # ----------------------------------------------------------------------------------------------
    # Stepping: the arms' motions and the gripper, step by step
    # ----------------------------------------------------------------------------------------------
    def advance(self) -> None:
        """One physics step of simulated time; every ``freeze_check_every`` steps the pieces
        are tended (frozen or thawed)."""
        self.robot.pb_step()
        self.sim_time += self.dt
        self._ticks += 1
        if self._ticks % self._freeze_every == 0:
            self.piece_set.tend(self.hand.held)

    def busy(self) -> bool:
        """Something is going on: an arm's motion (waiting for its start or running) or a gripper
        command."""
        return bool(self.motions) or self.hand.busy

    def moving(self) -> bool:
        """An arm moves (its motion started) or the gripper works: time passes as fast as the
        physics goes, not at the wall rate of a motion that waits for its start."""
        return self.hand.busy or any(m.phase is not WAITING for m in self.motions.values())

    def next_start(self) -> Optional[float]:
        """The earliest start time of the motions that wait (simulated s), or None."""
        starts = [m.start for m in self.motions.values() if m.phase is WAITING]
        return min(starts) if starts else None

    def start_motion(
        self,
        arm: str,
        joint_names: Sequence[str],
        points: Sequence[trajectory.Point],
        start: Optional[float] = None,
        tolerances: Optional[trajectory.Tolerances] = None,
    ) -> Optional[trajectory.Outcome]:
        """Let one arm follow a trajectory from simulated time ``start`` (default: now), holding
        still until then; a motion the arm had is preempted (it stops where it is).

        :param joint_names: the arm's 7 joints, any order.
        :param points: as :meth:`execute`'s.
        :param tolerances: default :meth:`Tolerances.defaults
            <dual_arm_htn.sim.trajectory.Tolerances.defaults>`.
        :returns: the preempted motion's outcome, or None.
        :raises JointNamesError: not the arm's 7 joints. :raises SimError: any other problem.
        """
        self.robot.check_arm(arm)
        joints = self.arm_joints[arm]
        if sorted(joint_names) != sorted(joints):
            raise trajectory.JointNamesError(
                f"a trajectory of the {arm} names its 7 joints {joints} (any order), got "
                f"{list(joint_names)}"
            )
        checked = trajectory.check_trajectory(
            self.robot, joint_names, points, float(self._control["start_tolerance"]), self.dt
        )
        old = self.cancel(arm, "preempted by a new trajectory")
        self.add_motion(arm, checked, self.sim_time if start is None else float(start), tolerances)
        return old

    def add_motion(self, arm: str, checked, start: float, tolerances=None) -> None:
        """The arm's part of a checked trajectory (:func:`~dual_arm_htn.sim.trajectory.
        check_trajectory`) as its motion from ``start``."""
        names, times, qs, vs = checked
        joints = self.arm_joints[arm]
        cols = [names.index(n) for n in joints]
        tol = tolerances or trajectory.Tolerances.defaults(self._control)
        self.motions[arm] = trajectory.Motion(
            arm, times, [q[cols] for q in qs], [v[cols] for v in vs], start, tol, self.dt, joints
        )

    def cancel(self, arm: str, why: str = "cancelled") -> Optional[trajectory.Outcome]:
        """Stop an arm's motion where the arm is; its outcome (:data:`CANCELLED`), or None."""
        m = self.motions.pop(arm, None)
        if m is None:
            return None
        return m.stop(self.robot, trajectory.CANCELLED, why, self.sim_time)

    def start_gripper(self, command: str) -> None:
        """Start opening or closing the picker's gripper (see :meth:`gripper`); it ends
        ``gripper.time`` later, in :meth:`tick`. A release applies the insertion rule at once.

        :raises SimError: an unknown command, or the gripper is still busy.
        """
        self.hand.start(command, self.sim_time, self.dt)

    def tick(self) -> List[Union[trajectory.Outcome, GripperResult]]:
        """One physics step of everything going on: a waiting motion begins when its start time
        comes (two motions with the same start in the same step), the running ones drive their
        arm's motors (one motor call for both), a collision stops the motions of the arms in it.

        :returns: what ended in this step: the motions' outcomes, the gripper's result.
        """
        motions, ended = self.motions, []
        if not motions:
            self.advance()
        else:
            self._step_motions(motions, ended)
        if self.hand.busy:
            result = self.hand.poll(self.sim_time, self.dt)
            if result is not None:
                ended.append(result)
        return ended

    def _step_motions(self, motions: Dict[str, trajectory.Motion], ended: list) -> None:
        # The hot loop of a motion (a few microseconds a step matter here): phases are compared by
        # identity, the running motions' targets go out in one motor call.
        robot, now = self.robot, self.sim_time
        running, moving = [], False
        for m in motions.values():
            if m.phase is WAITING:
                if now < m.start - self._half_dt:
                    continue
                m.begin(now, robot.hold.get(m.arm, robot.joint_positions(m.arm)))
                if m.phase is SETTLING:  # begun after its end: it holds its goal
                    robot.hold[m.arm] = m.goal
                    robot.command(m.arm, m.goal, np.zeros(len(m.goal)))
            moving = True
            if m.phase is RUNNING:
                running.append(m)
        if len(running) == 1:
            m = running[0]
            self._motor[m.arm](targetPositions=m.ql[m.k], targetVelocities=m.qdl[m.k])
        elif running:
            a, b = running if running[0].arm == ARMS[0] else running[::-1]
            self._motor[None](
                targetPositions=a.ql[a.k] + b.ql[b.k], targetVelocities=a.qdl[a.k] + b.qdl[b.k]
            )
        self.advance()
        if not moving:
            return
        now = self.sim_time
        hit = robot.collision(self._ticks)
        if hit:
            started = [a for a, m in motions.items() if m.phase is not WAITING]
            for arm in [a for a in hit.arms if a in started] or started:
                m = motions.pop(arm)
                where = (
                    f"at t={now - m.start:.2f} s of the trajectory"
                    if m.phase is RUNNING
                    else "while settling"
                )
                ended.append(m.stop(robot, trajectory.PATH_TOLERANCE, f"{hit.text} {where}", now))
        for arm, m in list(motions.items()):
            if m.phase is RUNNING:
                m.k += 1
                if m.k < m.n and not m.check_path:
                    continue
            elif m.phase is WAITING:
                continue
            out = m.stepped(robot, now)
            if out is not None:
                del motions[arm]
                ended.append(out)

    # ----------------------------------------------------------------------------------------------
    # Blocking calls (tests, benchmarks, the world demo): each steps until it is done
    # ----------------------------------------------------------------------------------------------
    def dwell(self, seconds: float, on_tick: Optional[Callable[[float], None]] = None) -> float:
        """Let simulated time pass with the robot holding still: :meth:`BlockingCalls.dwell
        <dual_arm_htn.sim.blocking.BlockingCalls.dwell>`."""
        return self._blocking.dwell(seconds, on_tick)

    def execute(self, joint_names, points, on_tick=None, should_stop=None):
        """Follow a joint trajectory now, until it ends: :meth:`BlockingCalls.execute
        <dual_arm_htn.sim.blocking.BlockingCalls.execute>`."""
        return self._blocking.execute(joint_names, points, on_tick, should_stop)

    def gripper(self, command: str, on_tick=None) -> GripperResult:
        """Open or close the picker's gripper now and wait: :meth:`BlockingCalls.gripper
        <dual_arm_htn.sim.blocking.BlockingCalls.gripper>`."""
        return self._blocking.gripper(command, on_tick)

    # ----------------------------------------------------------------------------------------------
    # Camera
    # ----------------------------------------------------------------------------------------------
    def camera_model(self) -> Tuple[np.ndarray, np.ndarray, int, int]:
        """(K 3x3, T_world_optical 4x4, width, height) of the ceiling Kinect."""
        return self.camera.model()

    def render_camera(
        self, noise: bool = True
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Render the ceiling Kinect (TinyRenderer) with the ``camera_noise`` model.

        :returns: (rgb HxWx3 uint8, depth HxW float32 metres along the optical axis, K 3x3,
            T_world_optical 4x4).
        """
        # The frame's noise from the seed and the moment it shows (simulated µs), not from how
        # many frames were rendered before: the same moment of the same run looks the same.
        return self.camera.render(noise, frame=int(round(self.sim_time * 1e6)))

    def render_view(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """A picture of the world now: :func:`~dual_arm_htn.sim.scenery.render_view` (eye, target,
        up, width, height, fov_deg, near, far, shadow) of the render-only copy, synced first."""
        return self.camera.render_view(*view, **options)

    def close(self) -> None:
        """Disconnect from PyBullet."""
        self.camera.close()
        try:
            self.client.disconnect()
        except pb.error:
            pass
        if self._urdf_file is not None:
            with contextlib.suppress(OSError):
                os.unlink(self._urdf_file.name)
            self._urdf_file = None
