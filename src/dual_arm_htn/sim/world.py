"""The simulated set-up as a ROS-free library: two WAMs, the table, the puzzle pieces and the ceiling
Kinect in PyBullet (DIRECT, no GUI).

Time is simulated and advances only inside :meth:`World.execute`, :meth:`World.gripper` and
:meth:`World.dwell` (240 Hz steps). The arms follow trajectories with PyBullet's position-control
motors; the pieces are dynamic bodies with friction, so a finger swept against one pushes it. A grasp
is a fixed constraint between the picker's tool frame and the piece (no finger contact model), and a
release at a cavity is decided by the insertion rule of :meth:`World.gripper`.

The physics merges the URDF's fixed links into the moving links that carry them (a third off every
step); a static twin of the fixed set-up carries the pieces and meets the arms, and the pictures are
drawn from a render-only copy (:mod:`dual_arm_htn.sim.scenery`).

Used by the ``wam_driver`` node, the tests and the perception benchmark; not thread-safe (PyBullet is
not): call it from one thread.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb
import yaml
from pybullet_utils import bullet_client

from dual_arm_htn.config import ARMS, CONFIG_DIR, N_JOINTS, Puzzle, load_puzzle, load_world
from dual_arm_htn.sim import scenarios as scen
from dual_arm_htn.sim.geometry import prism_mesh
from dual_arm_htn.sim.scenery import Scenery
from dual_arm_htn.sim.urdf_tree import UrdfTree
from dual_arm_htn.transforms import (
    angle_between,
    matrix_to_quat,
    quat_to_matrix,
    transform,
    wrap_symmetric,
    yaw_quat,
)

URDF_PATH = Path(__file__).resolve().parents[3] / "urdf" / "dual_arm_setup.urdf"
SIM_YAML = "sim.yaml"
#: Physics steps a new layout settles before its pieces freeze (world time, not robot time).
SETTLE_STEPS = 24
#: Robot parts overlapping by more than this (m) are in collision (contact slop is not).
PENETRATION = 1e-4


class SimError(ValueError):
    """A request to the simulation is invalid (unknown joint, wrong length, NaN, out of limits...)."""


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
class _Piece:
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


def load_sim_params(overrides: Optional[dict] = None) -> dict:
    """``config/sim.yaml`` with ``overrides`` merged in (section dicts merge key by key).

    :raises SimError: an override names an unknown section or key.
    """
    with open(CONFIG_DIR / SIM_YAML) as f:
        params = yaml.safe_load(f)
    for section, value in (overrides or {}).items():
        if section not in params:
            raise SimError(f"unknown sim parameter section {section!r}; known: {sorted(params)}")
        if not isinstance(value, dict):
            raise SimError(f"sim parameter {section!r} must be a mapping of its keys")
        for key, v in value.items():
            if key not in params[section]:
                raise SimError(
                    f"unknown sim parameter {section}.{key}; known: {sorted(params[section])}"
                )
            params[section][key] = v
    return params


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
        self._hold: Dict[str, np.ndarray] = {}
        self._scenery: Optional[Scenery] = None
        with _quiet():  # PyBullet prints its build banner and URDF warnings on fd 1
            self._p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        ph = self.params["physics"]
        self.dt = float(ph["time_step"])
        self._p.setTimeStep(self.dt)
        self._p.setGravity(0, 0, float(ph["gravity"]))
        self._p.setPhysicsEngineParameter(numSolverIterations=int(ph["solver_iterations"]))
        self._ticks = 0
        self._freeze_every = int(ph["freeze_check_every"])
        self._freeze_margin = float(ph["freeze_margin"])
        # The fixed links merge into their moving parents (see _index_robot); self-collision is
        # between parts that are not ancestor and descendant: the picker's links and the catcher's.
        flags = (
            pb.URDF_MERGE_FIXED_LINKS
            | pb.URDF_USE_IMPLICIT_CYLINDER
            | pb.URDF_USE_SELF_COLLISION
            | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        )
        with _quiet():
            self.robot = self._p.loadURDF(str(URDF_PATH), useFixedBase=True, flags=flags)
        self._bind()
        self._index_robot()
        self._make_fixed_twin()
        self._build_collision_pairs()
        self._make_piece_shapes()
        self.pieces: Dict[str, _Piece] = {}
        self.sim_time = 0.0
        self.mistakes = 0
        self.held: str = ""
        self._grasp = None  # (constraint id, piece id)
        self.scenario_name = ""
        self.reset(scenario, seed)

    # ----------------------------------------------------------------------------------------------
    # Set-up
    # ----------------------------------------------------------------------------------------------
    def _index_robot(self) -> None:
        """Name the robot's parts.

        PyBullet merges the URDF's fixed links into their moving parents: the articulated body has
        14 links instead of 26, and every constraint row of the solver costs about half.
        ``self.link`` maps every URDF link to the PyBullet link index of the rigid part that
        carries it (-1: the base, i.e. world, table, pedestals, bases, camera), ``self._offset`` to
        its frame in that part's frame (the identity for the moving links themselves).
        """
        p = self._p
        self.urdf = tree = UrdfTree.from_file(URDF_PATH)
        self.joint_index: Dict[str, int] = {}
        self.limits: Dict[str, Tuple[float, float]] = {}
        parts = {tree.root: -1}
        for j in range(p.getNumJoints(self.robot)):
            info = p.getJointInfo(self.robot, j)
            parts[info[12].decode()] = j
            if info[2] == pb.JOINT_REVOLUTE:
                self.joint_index[info[1].decode()] = j
                self.limits[info[1].decode()] = (info[8], info[9])
        self.link: Dict[str, int] = {}
        self._offset: Dict[str, np.ndarray] = {}
        self._members: Dict[int, Dict[str, np.ndarray]] = {}  # part -> {URDF link: frame in it}
        for name in tree.links:
            carrier, t = tree.carrier(name, parts)
            self.link[name] = parts[carrier]
            self._offset[name] = t
            self._members.setdefault(parts[carrier], {})[name] = t
        self._part_name = {idx: name for name, idx in parts.items()}
        self._moving_parts = sorted(j for j in self._members if j >= 0)
        self.arm_joints = {
            arm: [f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1)] for arm in ARMS
        }
        for arm in ARMS:
            missing = [n for n in self.arm_joints[arm] if n not in self.joint_index]
            if missing:
                raise SimError(f"URDF lacks joints {missing}")

    def _make_fixed_twin(self) -> None:
        """A static body with the collision primitives of the fixed set-up (table top and legs,
        pedestals, arm bases, camera), where the URDF's base part has them.

        The arms cannot collide with the robot's own base part (it is every link's ancestor, and the
        physics leaves ancestors out) and the pieces must not rest on it (the multibody is always
        awake, its motors run: pieces on it could never sleep). So the robot's base part collides
        with nothing, and this twin carries the pieces and meets the arms: the physics reports an
        arm touching the table or a pedestal as a contact with it, every step.
        """
        p = self._p
        kinds = {"box": pb.GEOM_BOX, "cylinder": pb.GEOM_CYLINDER, "sphere": pb.GEOM_SPHERE}
        prims = [
            (prim, t @ prim.pose)
            for name, t in self._members[-1].items()
            for prim in self.urdf.primitives.get(name, [])
        ]
        col = p.createCollisionShapeArray(
            shapeTypes=[kinds[prim.kind] for prim, _ in prims],
            radii=[prim.dims[0] if prim.kind != "box" else 0.0 for prim, _ in prims],
            halfExtents=[
                [d / 2 for d in prim.dims] if prim.kind == "box" else [0.0] * 3 for prim, _ in prims
            ],
            lengths=[prim.dims[1] if prim.kind == "cylinder" else 0.0 for prim, _ in prims],
            collisionFramePositions=[list(t[:3, 3]) for _, t in prims],
            collisionFrameOrientations=[list(matrix_to_quat(t[:3, :3])) for _, t in prims],
        )
        self.support = p.createMultiBody(0.0, col, -1, [0.0, 0.0, 0.0])
        p.changeDynamics(
            self.support, -1, lateralFriction=float(self.params["pieces"]["table_friction"])
        )
        p.setCollisionFilterPair(self.robot, self.support, -1, -1, 0)

    def _build_collision_pairs(self) -> None:
        """The pairs of robot parts checked explicitly, and the parts the twin ignores.

        The physics reports the arms against each other and against the fixed set-up (the twin);
        what it leaves out is an arm's end effector against its own shoulder (links 1 and 2),
        checked every ``self_check_every`` steps. (The wrist against the upper arm is not checked:
        the enclosing primitives of a folded WAM overlap there.) A part touching the fixed set-up
        in the home configuration (link 1 stands on its base) does not collide with the twin.
        """
        pairs = []
        for arm in ARMS:
            ee = self.link[f"{arm}_tool"]
            for b in (f"{arm}_link_1", f"{arm}_link_2"):
                if self.link[b] != ee:
                    pairs.append((ee, self.link[b]))
        self._self_pairs = pairs
        for arm in ARMS:
            self._teleport(arm, np.asarray(self.world_cfg["arms"][arm]["home"], float))
        self._p.performCollisionDetection()
        # Drop what touches at home (a link resting on its base, a folded WAM's wrist near its
        # shoulder by design): not collisions the driver should report.
        for c in self._p.getContactPoints(self.robot, self.support):
            if c[8] < -PENETRATION:
                self._p.setCollisionFilterPair(self.robot, self.support, c[3], -1, 0)
        touching = {(a, b) for a, b, _ in self._check_pairs(pairs)}
        self._self_pairs = [pq for pq in pairs if pq not in touching]

    def _bind(self) -> None:
        """Bind the hot PyBullet calls once (the bullet_client wrapper costs microseconds a call)."""
        cid = self._p._client
        self._pb_step = functools.partial(pb.stepSimulation, physicsClientId=cid)
        self._pb_contacts = functools.partial(pb.getContactPoints, self.robot, physicsClientId=cid)
        self._pb_closest = functools.partial(pb.getClosestPoints, physicsClientId=cid)
        self._pb_aabb = functools.partial(pb.getAABB, physicsClientId=cid)
        self._pb_motor = functools.partial(pb.setJointMotorControlArray, physicsClientId=cid)
        self._pb_states = functools.partial(pb.getJointStates, physicsClientId=cid)

    def _make_piece_shapes(self) -> None:
        """One collision shape (convex hull of the prism: PyBullet's mesh shapes for dynamic bodies
        are convex, so the cross's corners are filled) per shape and its exact visual mesh for the
        pictures (:class:`~dual_arm_htn.sim.scenery.Scenery`), centred on the piece's centre of
        mass (mid-height)."""
        p = self._p
        h = self.puzzle.height
        self._shape_ids = {}
        self._meshes = {}
        for name, shape in self.puzzle.shapes.items():
            verts, idx, norms = prism_mesh(shape.polygon, -h / 2, h / 2)
            # The hull needs each corner once (the render mesh repeats them per face).
            corners = [[float(x), float(y), z] for z in (-h / 2, h / 2) for x, y in shape.polygon]
            col = p.createCollisionShape(pb.GEOM_MESH, vertices=corners)
            self._meshes[name] = (verts, idx, norms, list(self.puzzle.rgb(shape.colour)) + [1.0])
            mass = float(self.params["pieces"]["density"]) * shape.area * h
            self._shape_ids[name] = (col, mass)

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
        self._release_constraint()
        for piece in self.pieces.values():
            if not piece.inserted:
                self._p.removeBody(piece.body)
        self.pieces = {}
        self.held = ""
        self.mistakes = 0
        self.sim_time = 0.0
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._noise_buf: Dict[str, np.ndarray] = {}
        self.scenario_name = sc.name
        for arm in ARMS:
            self._teleport(arm, np.asarray(self.world_cfg["arms"][arm]["home"], float))
        top = float(self.world_cfg["table"]["top_z"])
        pp = self.params["pieces"]
        for pl in sc.pieces:
            col, mass = self._shape_ids[pl.shape]
            body = self._p.createMultiBody(
                baseMass=mass,
                baseCollisionShapeIndex=col,
                basePosition=[pl.x, pl.y, top + self.puzzle.height / 2 + 1e-4],
                baseOrientation=list(yaw_quat(pl.yaw)),
            )
            # Resting pieces sleep (a contact with a moving link wakes them): most of the physics
            # cost of a step is otherwise the pieces idling on the table.
            self._p.changeDynamics(
                body,
                -1,
                lateralFriction=float(pp["lateral_friction"]),
                spinningFriction=float(pp["spinning_friction"]),
                restitution=0.0,
                activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
            )
            self._p.setCollisionFilterPair(self.robot, body, -1, -1, 0)  # the twin carries it
            self.pieces[pl.id] = _Piece(pl.id, pl.shape, self.puzzle.shapes[pl.shape].colour, body)
        # Let the new pieces settle on the table (world time, not robot time), then freeze them.
        for _ in range(SETTLE_STEPS):
            self._pb_step()
        for piece in self.pieces.values():
            self._freeze(piece)
        return list(self.pieces)

    def _check_arm(self, arm: str) -> None:
        if arm not in ARMS:
            raise SimError(f"unknown arm {arm!r}; known: {list(ARMS)}")

    def joint_positions(self, arm: str) -> np.ndarray:
        """The 7 joint positions of one arm (rad)."""
        self._check_arm(arm)
        idx = [self.joint_index[n] for n in self.arm_joints[arm]]
        return np.array([s[0] for s in self._p.getJointStates(self.robot, idx)])

    def joint_velocities(self, arm: str) -> np.ndarray:
        """The 7 joint velocities of one arm (rad/s)."""
        self._check_arm(arm)
        idx = [self.joint_index[n] for n in self.arm_joints[arm]]
        return np.array([s[1] for s in self._p.getJointStates(self.robot, idx)])

    def _validate_positions(self, names: Sequence[str], q: Sequence[float]) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (len(names),):
            raise SimError(f"expected {len(names)} joint values, got {q.size}")
        if not np.all(np.isfinite(q)):
            raise SimError("joint values must be finite (got NaN or inf)")
        for n, v in zip(names, q):
            lo, hi = self.limits[n]
            if not lo - 1e-6 <= v <= hi + 1e-6:
                raise SimError(f"{n} = {v:.4f} rad is outside its limits [{lo}, {hi}]")
        return q

    def set_joint_positions(self, arm: str, q: Sequence[float]) -> None:
        """Teleport one arm to ``q`` (no time passes; for tests and set-up).

        :raises SimError: unknown arm, wrong length, NaN or a value outside the limits.
        """
        self._check_arm(arm)
        q = self._validate_positions(self.arm_joints[arm], q)
        self._teleport(arm, q)
        self._sync_held()
        self._tend_pieces()  # the arm may have jumped next to a frozen piece

    def _teleport(self, arm: str, q: np.ndarray) -> None:
        for n, v in zip(self.arm_joints[arm], q):
            self._p.resetJointState(self.robot, self.joint_index[n], float(v), 0.0)
        self._hold[arm] = np.array(q, dtype=float)
        self._command(arm, q, np.zeros(N_JOINTS))

    def _command(self, arm: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Set one arm's position-control motors to ``q`` with velocity feed-forward ``qd``."""
        if not hasattr(self, "_motor_args"):
            c = self.params["control"]
            self._motor_args = (
                {a: [self.joint_index[n] for n in self.arm_joints[a]] for a in ARMS},
                [float(c["max_force"])] * N_JOINTS,
                [float(c["position_gain"])] * N_JOINTS,
                [float(c["velocity_gain"])] * N_JOINTS,
            )
        idx, forces, kp, kd = self._motor_args
        self._pb_motor(
            self.robot,
            idx[arm],
            pb.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=forces,
            positionGains=kp,
            velocityGains=kd,
        )

    def _part_pose(self, part: int) -> np.ndarray:
        """4x4 world pose of a robot part's frame (the URDF frame of its moving link)."""
        if part < 0:
            return np.eye(4)  # the fixed base is the world frame
        st = self._p.getLinkState(self.robot, part, computeForwardKinematics=True)
        return transform(st[4], st[5])

    def _part_com(self, part: int) -> np.ndarray:
        """4x4 world pose of a robot part's inertial frame (constraints are anchored there)."""
        st = self._p.getLinkState(self.robot, part, computeForwardKinematics=True)
        return transform(st[0], st[1])

    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a URDF link frame (``world`` is the identity)."""
        if link not in self.link:
            raise SimError(f"unknown link {link!r}")
        return self._part_pose(self.link[link]) @ self._offset[link]

    def link_poses(self) -> Dict[str, np.ndarray]:
        """4x4 world poses of every URDF link frame (one PyBullet call)."""
        idx = list(range(self._p.getNumJoints(self.robot)))
        states = self._p.getLinkStates(self.robot, idx, computeForwardKinematics=True)
        parts = {-1: np.eye(4)}
        for j, st in zip(idx, states):
            parts[j] = transform(st[4], st[5])
        return {name: parts[j] @ self._offset[name] for name, j in self.link.items()}

    def joint_links(self) -> List[Tuple[str, str, str, bool]]:
        """(joint name, parent link, child link, moves) of every URDF joint."""
        return [(j.name, j.parent, j.child, j.kind != "fixed") for j in self.urdf.joints.values()]

    def tool_pose(self, arm: str) -> np.ndarray:
        """4x4 world pose of an arm's tool frame (picker_tool / catcher_tool)."""
        self._check_arm(arm)
        return self.link_pose(f"{arm}_tool")

    def piece_pose(self, piece_id: str) -> Tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of a piece's frame: centre of its base face, z along the extrusion."""
        piece = self._piece(piece_id)
        if piece.inserted:
            return piece.last_pose
        pos, quat = self._p.getBasePositionAndOrientation(piece.body)
        r = quat_to_matrix(quat)
        return np.asarray(pos) - r[:, 2] * self.puzzle.height / 2, np.asarray(quat)

    def _piece(self, piece_id: str) -> _Piece:
        if piece_id not in self.pieces:
            raise SimError(f"unknown piece {piece_id!r}; known: {sorted(self.pieces)}")
        return self.pieces[piece_id]

    def set_piece_pose(
        self, piece_id: str, position: Sequence[float], quaternion: Sequence[float]
    ) -> None:
        """Teleport a piece (its base-face centre to ``position``); releases it if held.

        :raises SimError: unknown or inserted piece, non-finite pose.
        """
        piece = self._piece(piece_id)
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
            self._release_constraint()
            self.held = ""
        if piece.static:  # made static by hold_at_close_look without the arm: dynamic again
            self._p.changeDynamics(piece.body, -1, mass=self._shape_ids[piece.shape][1])
            piece.static = False
        self._place(piece, pos, q / np.linalg.norm(q))

    def _place(self, piece: _Piece, base: np.ndarray, quat: np.ndarray) -> None:
        self._thaw(piece)
        r = quat_to_matrix(quat)
        com = base + r[:, 2] * self.puzzle.height / 2
        self._p.resetBasePositionAndOrientation(piece.body, list(com), list(quat))
        self._p.resetBaseVelocity(piece.body, [0, 0, 0], [0, 0, 0])
        # A sleeping body stays where it is put, even in the air: wake it (it sleeps again at rest).
        self._p.changeDynamics(piece.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP)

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
    # Stepping and collisions
    # ----------------------------------------------------------------------------------------------
    def _advance(self) -> None:
        """One physics step of simulated time; every ``freeze_check_every`` steps the pieces
        are tended (:meth:`_tend_pieces`)."""
        self._pb_step()
        self.sim_time += self.dt
        self._ticks += 1
        if self._ticks % self._freeze_every == 0:
            self._tend_pieces()

    def _step(self, tick: int) -> Optional[str]:
        """One physics step; a collision message or None."""
        self._advance()
        return self._collision(tick)

    # A sleeping piece still costs PyBullet a narrow-phase test against the table every step (a
    # fifth of a step for ten pieces); a static one costs nothing. So a piece at rest with no robot
    # part near is frozen (mass 0) and thawed (its mass back, asleep) as soon as one comes within
    # ``freeze_margin``: the margin covers what a link can travel between two checks, so nothing
    # ever touches a frozen piece. Physically it is the same piece asleep.
    def _freeze(self, piece: _Piece) -> None:
        if piece.frozen or piece.static or piece.inserted:
            return
        self._p.changeDynamics(piece.body, -1, mass=0.0)
        # A static body keeps moving at the velocity it had (kinematically): stop it.
        self._p.resetBaseVelocity(piece.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        piece.frozen = True
        lo, hi = self._pb_aabb(piece.body, -1)
        piece.box = np.array([lo, hi])

    def _thaw(self, piece: _Piece) -> None:
        if not piece.frozen:
            return
        # Dynamic again but asleep, as it was before it froze: a contact wakes it, nothing else
        # (awake at rest, the contact solver's jitter would creep it by tenths of a millimetre).
        self._p.changeDynamics(piece.body, -1, mass=self._shape_ids[piece.shape][1])
        self._p.changeDynamics(piece.body, -1, activationState=pb.ACTIVATION_STATE_SLEEP)
        piece.frozen = False
        piece.box = None

    def _tend_pieces(self) -> None:
        """Thaw the frozen pieces that a robot part or a moving piece comes near; freeze the
        others at rest with nothing near (the held piece never)."""
        pieces = [q for q in self.pieces.values() if not (q.inserted or q.static)]
        if not pieces:
            return
        m = self._freeze_margin
        parts = [self._pb_aabb(self.robot, j) for j in self._moving_parts]
        if all(q.frozen for q in pieces):
            # Most of the time: every piece frozen and the arms away from all of them.
            lo = np.min([q.box[0] for q in pieces], axis=0) - m
            hi = np.max([q.box[1] for q in pieces], axis=0) + m
            if not any(_overlap((lo, hi), part) for part in parts):
                return
        parts = np.array(parts)
        boxes = np.array(
            [q.box if q.frozen else self._pb_aabb(q.body, -1) for q in pieces], dtype=float
        )
        moving = np.array([not q.frozen and self._moving(q) for q in pieces])
        near = _overlaps(boxes, parts, m).any(axis=1)
        if moving.any():  # near a moving piece (itself excepted)
            near |= _overlaps(boxes, boxes[moving], m).sum(axis=1) > moving
        for q, close, moves in zip(pieces, near, moving):
            if q.frozen and close:
                self._thaw(q)
            elif not (q.frozen or close or moves or q.id == self.held):
                self._freeze(q)

    def _moving(self, piece: _Piece) -> bool:
        v, w = self._p.getBaseVelocity(piece.body)
        return max(map(abs, v)) >= 1e-3 or max(map(abs, w)) >= 1e-2

    def _collision(self, tick: int = 0) -> Optional[str]:
        """The first collision of the robot, as text, or None: the physics' contacts between the
        arms and with the fixed set-up every step, the explicit pairs every ``self_check_every``."""
        for c in self._pb_contacts():  # one call: the robot's contacts with anything
            if c[8] < -PENETRATION and (c[2] == self.robot or c[2] == self.support):
                return self._contact_text(
                    c[3], c[4] if c[2] == self.robot else -1, c[8], c[5], c[6]
                )
        if tick % int(self.params["physics"]["self_check_every"]) == 0:
            hits = self._check_pairs(self._self_pairs)
            if hits:
                a, b, c = hits[0]
                return self._contact_text(a, b, c[8], c[5], c[6])
        return None

    def _check_pairs(self, pairs) -> List[Tuple[int, int, tuple]]:
        """(part a, part b, deepest PyBullet closest point) of the pairs of robot parts that
        penetrate by more than :data:`PENETRATION`; an AABB overlap test first keeps this cheap."""
        boxes = {j: self._pb_aabb(self.robot, j) for j in {x for pq in pairs for x in pq}}
        hits = []
        for a, b in pairs:
            if not _overlap(boxes[a], boxes[b]):
                continue
            # A positive query distance: with 0, PyBullet misses the overlap of two compound parts.
            near = self._pb_closest(self.robot, self.robot, 0.01, a, b)
            pts = [c for c in near if c[8] < -PENETRATION]
            if pts:
                hits.append((a, b, min(pts, key=lambda c: c[8])))
        return hits

    def _part_at(self, part: int, point) -> str:
        """The URDF link of a (possibly merged) robot part at a world point on it."""
        members = self._members[part]
        if len(members) == 1:
            return next(iter(members))
        t = np.eye(4) if part < 0 else self._part_pose(part)
        local = (np.linalg.inv(t) @ np.append(np.asarray(point, float), 1.0))[:3]
        return self.urdf.part_at(self._part_name[part], members, local)

    def _contact_text(self, a: int, b: int, depth: float, on_a, on_b) -> str:
        return (
            f"collision between {self._part_at(a, on_a)} and {self._part_at(b, on_b)}"
            f" (depth {-depth * 1000:.1f} mm)"
        )

    def in_collision(self) -> Optional[str]:
        """The collision of the current configuration, without stepping (None = free)."""
        self._p.performCollisionDetection()
        return self._collision(0)

    def _run(self, seconds: float, on_tick: Optional[Callable[[float], None]]) -> None:
        """Let ``seconds`` of simulated time pass with the arms holding their targets."""
        n = int(round(seconds / self.dt))
        for arm in ARMS:
            self._command(arm, self._hold[arm], np.zeros(N_JOINTS))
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

    # ----------------------------------------------------------------------------------------------
    # Trajectories
    # ----------------------------------------------------------------------------------------------
    def execute(
        self,
        joint_names: Sequence[str],
        points: Sequence[Tuple[float, Sequence[float], Optional[Sequence[float]]]],
        on_tick: Optional[Callable[[float], None]] = None,
        should_stop: Optional[Callable[[], bool]] = None,
    ) -> Tuple[bool, str, float]:
        """Follow a joint trajectory in simulated time with position control at the physics rate.

        :param joint_names: the 7 joints of one arm or the 14 of both, any order.
        :param points: ``(time_from_start, positions, velocities or None)`` with strictly increasing
            times; between points the reference is a cubic Hermite spline (velocities estimated when
            absent). If the first point is at t=0 it may differ from the current state by up to
            ``start_tolerance`` and is replaced by it; a first point at t>0 is reached from the current
            state.
        :param on_tick: called with the sim time after every step (the driver publishes /clock).
        :param should_stop: polled every step; True cancels (the arms stop where they are).
        :returns: (success, error, duration in simulated seconds).
        """
        t_start = self.sim_time
        try:
            names, times, qs, vs = self._check_trajectory(joint_names, points)
        except SimError as e:
            return False, str(e), 0.0
        arms = [a for a in ARMS if any(n.startswith(a + "_") for n in names)]
        idx = [self.joint_index[n] for n in names]
        c = self.params["control"]
        n_ticks = int(math.ceil(times[-1] / self.dt - 1e-9))
        # Per-arm ordering of the commanded columns.
        cols = {a: [names.index(n) for n in self.arm_joints[a]] for a in arms}
        # The whole reference sampled at once (vectorised Hermite), so that a tick only indexes it.
        tk = np.minimum(np.arange(1, n_ticks + 1) * self.dt, times[-1])
        seg = np.clip(np.searchsorted(times, tk, side="left") - 1, 0, len(times) - 2)
        coeffs = [
            _hermite_coeffs(times[i], times[i + 1], qs[i], qs[i + 1], vs[i], vs[i + 1])
            for i in range(len(times) - 1)
        ]
        a_, b_, c_, d_ = (np.array([cf[j] for cf in coeffs])[seg] for j in range(4))
        t0 = np.array([cf[4] for cf in coeffs])[seg][:, None]
        h = np.array([cf[5] for cf in coeffs])[seg][:, None]
        sv = (tk[:, None] - t0) / h
        ref_q = a_ + sv * (b_ + sv * (c_ + sv * d_))
        ref_qd = (b_ + sv * (2.0 * c_ + 3.0 * sv * d_)) / h
        # Every commanded arm in one motor call a tick (columns in the motors' order).
        motor_idx, forces, kp, kd = self._motor_args
        order = [c for a in arms for c in cols[a]]
        joints = [j for a in arms for j in motor_idx[a]]
        ql, qdl = ref_q[:, order].tolist(), ref_qd[:, order].tolist()
        forces, kp, kd = forces * len(arms), kp * len(arms), kd * len(arms)
        motor = functools.partial(
            self._pb_motor,
            self.robot,
            joints,
            pb.POSITION_CONTROL,
            forces=forces,
            positionGains=kp,
            velocityGains=kd,
        )
        poll = int(self.params["control"]["cancel_check_every"])
        for k in range(1, n_ticks + 1):
            motor(targetPositions=ql[k - 1], targetVelocities=qdl[k - 1])
            hit = self._step(k)
            if on_tick:
                on_tick(self.sim_time)
            if hit:
                self._stop_here(arms)
                return (
                    False,
                    f"{hit} at t={self.sim_time - t_start:.2f} s of the trajectory",
                    self.sim_time - t_start,
                )
            if should_stop and k % poll == 0 and should_stop():
                self._stop_here(arms)
                return False, "cancelled", self.sim_time - t_start
        goal = qs[-1]
        for a in arms:
            self._hold[a] = goal[cols[a]]
            self._command(a, goal[cols[a]], np.zeros(N_JOINTS))
        tol = float(c["arrival_tolerance"])
        extra = int(round(float(c["settle_time"]) / self.dt))
        for k in range(extra + 1):
            cur = np.array([s[0] for s in self._pb_states(self.robot, idx)])
            err = np.abs(cur - goal)
            if err.max() <= tol:
                return True, "", self.sim_time - t_start
            if k == extra:
                break
            hit = self._step(n_ticks + k + 1)
            if on_tick:
                on_tick(self.sim_time)
            if hit:
                self._stop_here(arms)
                return False, f"{hit} while settling", self.sim_time - t_start
        worst = int(np.argmax(err))
        return (
            False,
            f"did not arrive: {names[worst]} is {err[worst]:.4f} rad from its goal after settling",
            self.sim_time - t_start,
        )

    def _stop_here(self, arms) -> None:
        for a in arms:
            q = self.joint_positions(a)
            self._hold[a] = q
            self._command(a, q, np.zeros(N_JOINTS))

    def _check_trajectory(self, joint_names, points):
        names = list(joint_names)
        if len(names) not in (N_JOINTS, 2 * N_JOINTS) or len(set(names)) != len(names):
            raise SimError(
                f"a trajectory names 7 joints of one arm or 14 of both, got {len(names)} ({names})"
            )
        unknown = [n for n in names if n not in self.joint_index]
        if unknown:
            raise SimError(f"unknown joint names {unknown}")
        arms = [a for a in ARMS if any(n.startswith(a + "_") for n in names)]
        if sorted(names) != sorted(n for a in arms for n in self.arm_joints[a]):
            raise SimError(f"the joints must be all 7 of each moved arm, got {names}")
        if len(points) == 0:
            raise SimError("the trajectory has no points")
        cur = np.concatenate([self.joint_positions(a) for a in ARMS])
        all_names = self.arm_joints["picker"] + self.arm_joints["catcher"]
        cur = np.array([cur[all_names.index(n)] for n in names])
        times, qs, vs = [], [], []
        for i, pt in enumerate(points):
            t, q, v = pt
            if not math.isfinite(t) or t < 0:
                raise SimError(f"point {i}: time_from_start {t} must be finite and >= 0")
            if times and t <= times[-1]:
                raise SimError(f"point {i}: times must increase strictly ({t} after {times[-1]})")
            try:
                q = self._validate_positions(names, q)
            except SimError as e:
                raise SimError(f"point {i}: {e}") from None
            if v is not None and len(v) > 0:
                v = np.asarray(v, dtype=float)
                if v.shape != (len(names),) or not np.all(np.isfinite(v)):
                    raise SimError(
                        f"point {i}: velocities must be {len(names)} finite values or empty"
                    )
            else:
                v = None
            times.append(float(t))
            qs.append(q)
            vs.append(v)
        tol = float(self.params["control"]["start_tolerance"])
        if times[0] < 1e-9:
            dev = np.abs(qs[0] - cur).max()
            if dev > tol:
                raise SimError(
                    f"the first point differs from the current state by {dev:.3f} rad (> {tol} rad)"
                )
            qs[0] = cur
            vs[0] = np.zeros(len(names))
        else:
            times.insert(0, 0.0)
            qs.insert(0, cur)
            vs.insert(0, np.zeros(len(names)))
        if len(times) < 2:
            # A single point at t=0: hold it for one step.
            times.append(self.dt)
            qs.append(qs[0])
            vs.append(np.zeros(len(names)))
        vs[-1] = np.zeros(len(names)) if vs[-1] is None else vs[-1]
        for i in range(1, len(times) - 1):
            if vs[i] is None:  # central difference of the neighbouring points
                vs[i] = (qs[i + 1] - qs[i - 1]) / (times[i + 1] - times[i - 1])
        return names, np.array(times), qs, vs

    # ----------------------------------------------------------------------------------------------
    # Gripper and insertion
    # ----------------------------------------------------------------------------------------------
    def gripper(
        self, command: str, on_tick: Optional[Callable[[float], None]] = None
    ) -> GripperResult:
        """Open or close the picker's gripper (takes ``gripper.time`` simulated seconds).

        Close: grasps the piece whose centre is within ``grasp_radius`` of picker_tool (a fixed
        constraint keeping the relative pose). Open: releases the held piece. At the sphere: if its
        base centre is within ``position_tolerance`` of a cavity's centre and its axis within
        ``axis_tolerance_deg`` of that cavity's normal, it goes in when the cavity is its own shape and
        its yaw matches the cavity's x modulo the shape's symmetry (inserted: it leaves the world);
        the cavity of another shape is a mistake (counted; the piece goes back where it was picked
        up); its own cavity misaligned, or anywhere else near the sphere, does not fit (back where
        picked up, success False). Elsewhere over the table it is put down on the table under the TCP,
        upright with its yaw kept.
        """
        t0 = self.sim_time
        gt = float(self.params["gripper"]["time"])
        if command == "close":
            self._run(gt, on_tick)
            if not self.held:
                pid = self._piece_at_tool()
                if pid:
                    self._attach(pid)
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
        pid = self.held
        piece = self.pieces[pid]
        self._release_constraint()
        self.held = ""
        ok, error, inserted, mistake = self._release(piece)
        self._run(gt, on_tick)
        return GripperResult(ok, error, "", inserted, mistake, self.sim_time - t0)

    def _piece_at_tool(self) -> str:
        tcp = self.tool_pose("picker")[:3, 3]
        best, best_d = "", float(self.params["gripper"]["grasp_radius"])
        for pid, piece in self.pieces.items():
            if piece.inserted:
                continue
            com, _ = self._p.getBasePositionAndOrientation(piece.body)
            d = float(np.linalg.norm(np.asarray(com) - tcp))
            if d <= best_d:
                best, best_d = pid, d
        return best

    def _attach(self, pid: str) -> None:
        piece = self.pieces[pid]
        self._thaw(piece)
        piece.pick_pose = self.piece_pose(pid)
        part = self.link["picker_tool"]
        com, quat = self._p.getBasePositionAndOrientation(piece.body)
        rel = np.linalg.inv(self._part_com(part)) @ transform(com, quat)
        cid = self._p.createConstraint(
            self.robot,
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
            self._p.setCollisionFilterPair(self.robot, piece.body, part, -1, 0)
        self._grasp = (cid, pid)
        self.held = pid

    def _release_constraint(self) -> None:
        if self._grasp is None:
            return
        cid, pid = self._grasp
        self._p.removeConstraint(cid)
        if pid in self.pieces and not self.pieces[pid].inserted:
            for part in self._hand_parts():
                self._p.setCollisionFilterPair(self.robot, self.pieces[pid].body, part, -1, 1)
        self._grasp = None

    def _hand_parts(self) -> List[int]:
        return sorted(
            {self.link[n] for n in ("picker_gripper_link", "picker_link_7", "picker_tool")}
        )

    def _sync_held(self) -> None:
        """After a teleport of the picker, carry the held piece along (the constraint alone would
        drag it over several steps)."""
        if not self._grasp:
            return
        cid, pid = self._grasp
        info = self._p.getConstraintInfo(cid)
        rel = transform(info[6], info[8])
        t = self._part_com(self.link["picker_tool"]) @ rel
        self._p.resetBasePositionAndOrientation(
            self.pieces[pid].body, list(t[:3, 3]), list(matrix_to_quat(t[:3, :3]))
        )
        self._p.resetBaseVelocity(self.pieces[pid].body, [0, 0, 0], [0, 0, 0])

    def cavity_poses(self) -> Dict[str, np.ndarray]:
        """World 4x4 poses of the cavity frames (z = outward normal, x = footprint x) now."""
        t_s = self.tool_pose("catcher")
        out = {}
        for name, cav in self.puzzle.cavities.items():
            t = np.eye(4)
            t[:3, :3] = cav.rotation
            t[:3, 3] = cav.position
            out[name] = t_s @ t
        return out

    def _release(self, piece: _Piece) -> Tuple[bool, str, str, bool]:
        """Apply the insertion rule to a piece just let go: (success, error, inserted id, mistake)."""
        ins = self.params["insertion"]
        base, quat = self.piece_pose(piece.id)
        r = quat_to_matrix(quat)
        sphere = self.tool_pose("catcher")[:3, 3]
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
                return True, "", "", True
            # Yaw of the piece x about the normal, relative to the cavity x.
            n, cx = cav_t[:3, 2], cav_t[:3, 0]
            px = r[:, 0] - np.dot(r[:, 0], n) * n
            yaw = math.atan2(np.dot(np.cross(cx, px), n), np.dot(cx, px))
            yaw_err = wrap_symmetric(yaw, self.puzzle.shapes[piece.shape].symmetry)
            if yaw_err <= math.radians(float(ins["yaw_tolerance_deg"])):
                piece.last_pose = (cav_t[:3, 3].copy(), matrix_to_quat(cav_t[:3, :3]))
                piece.inserted = True
                self._p.removeBody(piece.body)
                return True, "", piece.id, False
            self._put_back(piece)
            return (
                False,
                (
                    f"piece {piece.id} did not fit its {cav_name} cavity: yaw off by "
                    f"{math.degrees(yaw_err):.1f} deg (> {ins['yaw_tolerance_deg']}); put back where it was picked up"
                ),
                "",
                False,
            )
        if near_sphere:
            self._put_back(piece)
            return (
                False,
                (
                    f"piece {piece.id} released at the sphere but not at a cavity (nearest {cav_name}: "
                    f"{cav_d * 1000:.0f} mm, axis {math.degrees(axis_err):.0f} deg); put back where it was picked up"
                ),
                "",
                False,
            )
        tcp = self.tool_pose("picker")[:3, 3]
        t = self.world_cfg["table"]
        (cx0, cy0), (sx, sy) = t["center"], t["size"]
        if abs(tcp[0] - cx0) <= sx / 2 - 0.02 and abs(tcp[1] - cy0) <= sy / 2 - 0.02:
            yaw = math.atan2(r[1, 0], r[0, 0]) if abs(r[2, 0]) < 0.99 else 0.0
            self._place(piece, np.array([tcp[0], tcp[1], float(t["top_z"]) + 1e-4]), yaw_quat(yaw))
            return True, "", "", False
        self._put_back(piece)
        return (
            False,
            f"piece {piece.id} released away from the table and the sphere; put back where it was picked up",
            "",
            False,
        )

    def _put_back(self, piece: _Piece) -> None:
        if piece.pick_pose is not None:
            self._place(piece, piece.pick_pose[0] + np.array([0, 0, 1e-4]), piece.pick_pose[1])

    # ----------------------------------------------------------------------------------------------
    # Inverse kinematics (for tests, the perception benchmark and the demo; the planner has its own)
    # ----------------------------------------------------------------------------------------------
    def ik(
        self,
        arm: str,
        position: Sequence[float],
        quaternion: Sequence[float],
        seed: Optional[Sequence[float]] = None,
        tol: float = 1e-3,
        iterations: int = 60,
        avoid_collisions: bool = False,
    ) -> Optional[np.ndarray]:
        """Joints putting ``arm``'s tool at a pose, by PyBullet's damped least squares iterated on the
        real robot state; the arm is restored afterwards. None when not within ``tol`` metres (and
        about 1 degree), or, with ``avoid_collisions``, when the solution puts the arms in collision
        (with the other arm where it is now).
        """
        self._check_arm(arm)
        saved = {a: self.joint_positions(a) for a in ARMS}
        movable = [
            j
            for j in range(self._p.getNumJoints(self.robot))
            if self._p.getJointInfo(self.robot, j)[2] != pb.JOINT_FIXED
        ]
        names = [self._p.getJointInfo(self.robot, j)[1].decode() for j in movable]
        lo = [self.limits[n][0] for n in names]
        hi = [self.limits[n][1] for n in names]
        rest = list(np.concatenate([saved["picker"], saved["catcher"]]))
        if seed is not None:
            for i, n in enumerate(self.arm_joints[arm]):
                self._p.resetJointState(self.robot, self.joint_index[n], float(seed[i]))
        sol = None
        target_r = quat_to_matrix(quaternion)
        # PyBullet's IK places a part's frame: the tool's part where the tool is at the target.
        part = self.link[f"{arm}_tool"]
        target = transform(position, quaternion) @ np.linalg.inv(self._offset[f"{arm}_tool"])
        part_pos, part_quat = list(target[:3, 3]), list(matrix_to_quat(target[:3, :3]))
        try:
            for _ in range(iterations):
                cur = {n: self._p.getJointState(self.robot, self.joint_index[n])[0] for n in names}
                res = self._p.calculateInverseKinematics(
                    self.robot,
                    part,
                    part_pos,
                    part_quat,
                    lowerLimits=lo,
                    upperLimits=hi,
                    jointRanges=[h - lo_ for lo_, h in zip(lo, hi)],
                    restPoses=[cur[n] for n in names],
                    maxNumIterations=50,
                    residualThreshold=1e-5,
                )
                q = np.array([res[names.index(n)] for n in self.arm_joints[arm]])
                q = np.clip(
                    q,
                    [self.limits[n][0] for n in self.arm_joints[arm]],
                    [self.limits[n][1] for n in self.arm_joints[arm]],
                )
                for n, v in zip(self.arm_joints[arm], q):
                    self._p.resetJointState(self.robot, self.joint_index[n], float(v))
                t = self.tool_pose(arm)
                perr = np.linalg.norm(t[:3, 3] - np.asarray(position))
                rerr = np.linalg.norm(t[:3, :3] - target_r)
                if perr < tol and rerr < 0.02:
                    if not (avoid_collisions and self.in_collision()):
                        sol = q
                    break
        finally:
            for a in ARMS:
                for n, v in zip(self.arm_joints[a], saved[a]):
                    self._p.resetJointState(self.robot, self.joint_index[n], float(v))
        del rest
        return sol

    def hold_at_close_look(self, piece_id: str, use_arm: bool = True) -> bool:
        """Put a piece at the close-look pose as if the picker held it there after a top grasp:
        tool z up at ``close_look.position``, the piece's base face up towards the camera.

        With ``use_arm`` the picker is moved there (pybullet IK, teleport) and grasps the piece; if IK
        fails, or without ``use_arm``, only the piece is teleported and made static (mass 0) until the
        next reset or :meth:`set_piece_pose`.

        :returns: True when the arm holds it.
        """
        piece = self._piece(piece_id)
        if piece.inserted:
            raise SimError(f"piece {piece_id} is inserted")
        pos = np.asarray(self.world_cfg["close_look"]["position"], float)
        if self.held:
            self._release_constraint()
            self.held = ""
        h = self.puzzle.height
        # Tool z up; its yaw is free, so try a few. The piece is the grasp's mirror: z down, x along
        # the tool x, centre at the TCP.
        for yaw in (0.0, math.pi / 2, -math.pi / 2, math.pi) if use_arm else ():
            c, s = math.cos(yaw), math.sin(yaw)
            tool_r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            q = self.ik(
                "picker", pos, matrix_to_quat(tool_r), seed=[0.0, -0.4, 0.0, 1.8, 0.0, -0.6, 0.0]
            )
            if q is None:
                continue
            piece_r = tool_r @ np.diag([1.0, -1.0, -1.0])
            self._teleport("picker", q)
            pick = piece.pick_pose or self.piece_pose(piece_id)
            self._place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
            piece.pick_pose = pick
            self._attach(piece_id)
            piece.pick_pose = pick
            return True
        piece_r = np.diag([1.0, -1.0, -1.0])
        self._place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
        self._p.changeDynamics(piece.body, -1, mass=0.0)
        piece.static = True
        return False

    # ----------------------------------------------------------------------------------------------
    # Camera
    # ----------------------------------------------------------------------------------------------
    def camera_model(self) -> Tuple[np.ndarray, np.ndarray, int, int]:
        """(K 3x3, T_world_optical 4x4, width, height) of the ceiling Kinect."""
        cam = self.world_cfg["camera"]
        w, h = int(cam["width"]), int(cam["height"])
        f = (h / 2) / math.tan(math.radians(float(cam["vertical_fov_deg"])) / 2)
        k = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])
        return k, self.link_pose("kinect_rgb_optical_frame"), w, h

    def render_camera(
        self, noise: bool = True
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Render the ceiling Kinect (TinyRenderer) with the ``camera_noise`` model.

        :returns: (rgb HxWx3 uint8, depth HxW float32 metres along the optical axis, K 3x3,
            T_world_optical 4x4).
        """
        cam = self.world_cfg["camera"]
        k, t, w, h = self.camera_model()
        near, far = float(cam["near"]), float(cam["far"])
        rgb, depth = self.render_view(
            t[:3, 3],
            t[:3, 3] + t[:3, 2],
            -t[:3, 1],
            w,
            h,
            float(cam["vertical_fov_deg"]),
            near,
            far,
        )
        if noise:
            rgb, depth = self._apply_noise(rgb, depth)
        return rgb, depth, k, t

    def _apply_noise(self, rgb: np.ndarray, depth: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        n = self.params["camera_noise"]
        out = rgb.astype(np.float32)
        blur = float(n["blur_sigma"])
        if blur > 0:
            import cv2  # only needed for the blur

            out = cv2.GaussianBlur(out, (0, 0), blur)
        sigma = float(n["pixel_sigma"])
        if sigma > 0:
            out += sigma * self._noise("rgb", out.shape)
        rgb = np.clip(out + 0.5, 0, 255).astype(np.uint8)
        dsig = float(n["depth_sigma"])
        if dsig > 0:
            depth = (depth + dsig * self._noise("depth", depth.shape)).astype(np.float32)
        return rgb, depth

    def _noise(self, key: str, shape) -> np.ndarray:
        """Standard normal noise of ``shape`` for one frame: a window at a random offset into a
        buffer of three frames' worth drawn once per reset (drawing 0.9 M normals for every frame
        took 15 ms of the ~60 ms frame budget). Every frame is i.i.d. Gaussian pixel by pixel;
        successive frames are shifted windows of the same buffer, seeded by the reset's seed."""
        size = int(np.prod(shape))
        buf = self._noise_buf.get(key)
        if buf is None or buf.size < 3 * size:
            buf = self._noise_buf[key] = self.rng.standard_normal(3 * size, dtype=np.float32)
        off = int(self.rng.integers(0, buf.size - size + 1))
        return buf[off : off + size].reshape(shape)

    def render_view(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """A picture of the world now: :func:`~dual_arm_htn.sim.scenery.render_view` (eye, target,
        up, width, height, fov_deg, near, far, shadow) of the render-only copy, synced first."""
        if self._scenery is None:
            with _quiet():
                self._scenery = Scenery(URDF_PATH, self._meshes)
        joints = {
            n: s[0]
            for a in ARMS
            for n, s in zip(self.arm_joints[a], self._pb_states(self.robot, self._motor_args[0][a]))
        }
        pieces = {}
        for pid, piece in self.pieces.items():
            if not piece.inserted:
                pos, quat = self._p.getBasePositionAndOrientation(piece.body)
                pieces[pid] = (piece.shape, pos, quat)
        self._scenery.sync(joints, pieces)
        return self._scenery.render(*view, **options)

    def close(self) -> None:
        """Disconnect from PyBullet."""
        if self._scenery is not None:
            self._scenery.close()
        try:
            self._p.disconnect()
        except pb.error:
            pass


def _overlaps(a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
    """(N, M) booleans: box i of ``a`` (N, 2, 3) grown by ``margin`` overlaps box j of ``b``."""
    if len(b) == 0:
        return np.zeros((len(a), 0), bool)
    lo, hi = a[:, None, 0] - margin, a[:, None, 1] + margin
    return np.all((lo <= b[None, :, 1]) & (b[None, :, 0] <= hi), axis=2)


def _overlap(a, b) -> bool:
    """Two axis-aligned boxes ((lower xyz), (upper xyz)) overlap."""
    (alo, ahi), (blo, bhi) = a, b
    return (
        alo[0] <= bhi[0]
        and blo[0] <= ahi[0]
        and alo[1] <= bhi[1]
        and blo[1] <= ahi[1]
        and alo[2] <= bhi[2]
        and blo[2] <= ahi[2]
    )


@contextlib.contextmanager
def _quiet():
    """Silence the process's stdout file descriptor (C-level prints) for a moment."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, OSError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _hermite_coeffs(t0, t1, q0, q1, v0, v1):
    """Polynomial coefficients in s = (t - t0) / h of the cubic Hermite segment between two points:
    (a, b, c, d, t0, h) with q(s) = a + b s + c s^2 + d s^3."""
    h = t1 - t0
    m0, m1 = v0 * h, v1 * h
    a = q0
    b = m0
    c = -3.0 * q0 - 2.0 * m0 + 3.0 * q1 - m1
    d = 2.0 * q0 + m0 - 2.0 * q1 + m1
    return a, b, c, d, t0, h


def _hermite(t0, t1, q0, q1, v0, v1, t):
    """Cubic Hermite interpolation between two trajectory points: (q, qd) at t."""
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    qd = (d00 * q0 + d10 * h * v0 + d01 * q1 + d11 * h * v1) / h
    return q, qd
