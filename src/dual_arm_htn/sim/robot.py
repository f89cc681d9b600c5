"""The two WAMs and the fixed set-up as PyBullet bodies: loading the URDF, naming its parts, the
joints and their position-control motors, link poses and the robot's collisions.

The physics merges the URDF's fixed links into the moving links that carry them (a third off every
step); a static twin of the fixed set-up carries the pieces and meets the arms.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, FrozenSet, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb

from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.urdf_tree import UrdfTree
from dual_arm_htn.transforms import matrix_to_quat, transform

#: Robot parts overlapping by more than this (m) are in collision (contact slop is not).
PENETRATION = 1e-4


@dataclass(frozen=True)
class Contact:
    """A collision of the robot: what touches what, and the arms whose parts take part in it."""

    text: str
    arms: FrozenSet[str]


class Robot:
    """The robot (both arms on the fixed set-up) in a PyBullet client.

    :param client: the world's ``BulletClient``.
    :param urdf_path: the set-up's URDF file.
    :param params: ``config/sim.yaml`` (sections ``physics``, ``control``, ``pieces``).
    :param home: arm -> its 7 home joints (rad): the configuration whose resting contacts are not
        collisions.
    """

    def __init__(self, client, urdf_path: Path, params: dict, home: Dict[str, Sequence[float]]):
        self._p = p = client
        self.params = params
        # The fixed links merge into their moving parents (see _index); self-collision is between
        # parts that are not ancestor and descendant: the picker's links and the catcher's.
        flags = (
            pb.URDF_MERGE_FIXED_LINKS
            | pb.URDF_USE_IMPLICIT_CYLINDER
            | pb.URDF_USE_SELF_COLLISION
            | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        )
        with quiet():  # PyBullet prints URDF warnings on fd 1
            self.id = p.loadURDF(str(urdf_path), useFixedBase=True, flags=flags)
        self.urdf = UrdfTree.from_file(urdf_path)
        self._bind()
        self._index()
        c = params["control"]
        # The motors' arguments, built once: one motor call per arm (or per tick) reuses them.
        self.motor_args = (
            {a: [self.joint_index[n] for n in self.arm_joints[a]] for a in ARMS},
            [float(c["max_force"])] * N_JOINTS,
            [float(c["position_gain"])] * N_JOINTS,
            [float(c["velocity_gain"])] * N_JOINTS,
        )
        #: arm -> the joint targets its motors hold when no trajectory drives it.
        self.hold: Dict[str, np.ndarray] = {}
        self._make_fixed_twin(float(params["pieces"]["table_friction"]))
        self._self_check_every = int(params["physics"]["self_check_every"])
        self._build_collision_pairs(home)

    # ----------------------------------------------------------------------------------------------
    # Set-up
    # ----------------------------------------------------------------------------------------------
    def _bind(self) -> None:
        """Bind the hot PyBullet calls once (the bullet_client wrapper costs microseconds a call)."""
        cid = self._p._client
        self.pb_step = functools.partial(pb.stepSimulation, physicsClientId=cid)
        self.pb_contacts = functools.partial(pb.getContactPoints, self.id, physicsClientId=cid)
        self.pb_closest = functools.partial(pb.getClosestPoints, physicsClientId=cid)
        self.pb_aabb = functools.partial(pb.getAABB, physicsClientId=cid)
        self.pb_motor = functools.partial(pb.setJointMotorControlArray, physicsClientId=cid)
        self.pb_states = functools.partial(pb.getJointStates, physicsClientId=cid)

    def _index(self) -> None:
        """Name the robot's parts.

        PyBullet merges the URDF's fixed links into their moving parents: the articulated body has
        14 links instead of 26, and every constraint row of the solver costs about half.
        ``self.link`` maps every URDF link to the PyBullet link index of the rigid part that
        carries it (-1: the base, i.e. world, table, pedestals, bases, camera), ``self.offset`` to
        its frame in that part's frame (the identity for the moving links themselves).
        """
        p, tree = self._p, self.urdf
        self.joint_index: Dict[str, int] = {}
        self.limits: Dict[str, Tuple[float, float]] = {}
        parts = {tree.root: -1}
        for j in range(p.getNumJoints(self.id)):
            info = p.getJointInfo(self.id, j)
            parts[info[12].decode()] = j
            if info[2] == pb.JOINT_REVOLUTE:
                self.joint_index[info[1].decode()] = j
                self.limits[info[1].decode()] = (info[8], info[9])
        self.link: Dict[str, int] = {}
        self.offset: Dict[str, np.ndarray] = {}
        self.members: Dict[int, Dict[str, np.ndarray]] = {}  # part -> {URDF link: frame in it}
        for name in tree.links:
            carrier, t = tree.carrier(name, parts)
            self.link[name] = parts[carrier]
            self.offset[name] = t
            self.members.setdefault(parts[carrier], {})[name] = t
        self._part_name = {idx: name for name, idx in parts.items()}
        # The arm a part belongs to (none for the fixed set-up).
        self._part_arm = {
            j: next((a for a in ARMS if any(n.startswith(a + "_") for n in m)), None)
            for j, m in self.members.items()
        }
        self._part_arm[-1] = None
        self.moving_parts = sorted(j for j in self.members if j >= 0)
        self.arm_joints = {
            arm: [f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1)] for arm in ARMS
        }
        for arm in ARMS:
            missing = [n for n in self.arm_joints[arm] if n not in self.joint_index]
            if missing:
                raise SimError(f"URDF lacks joints {missing}")

    def _make_fixed_twin(self, friction: float) -> None:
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
            for name, t in self.members[-1].items()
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
        p.changeDynamics(self.support, -1, lateralFriction=friction)
        p.setCollisionFilterPair(self.id, self.support, -1, -1, 0)

    def _build_collision_pairs(self, home: Dict[str, Sequence[float]]) -> None:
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
            self.teleport(arm, np.asarray(home[arm], float))
        self._p.performCollisionDetection()
        # Drop what touches at home (a link resting on its base, a folded WAM's wrist near its
        # shoulder by design): not collisions the driver should report.
        for c in self._p.getContactPoints(self.id, self.support):
            if c[8] < -PENETRATION:
                self._p.setCollisionFilterPair(self.id, self.support, c[3], -1, 0)
        touching = {(a, b) for a, b, _ in self._check_pairs(pairs)}
        self._self_pairs = [pq for pq in pairs if pq not in touching]

    # ----------------------------------------------------------------------------------------------
    # Joints and motors
    # ----------------------------------------------------------------------------------------------
    def check_arm(self, arm: str) -> None:
        """:raises SimError: ``arm`` is not one of the two."""
        if arm not in ARMS:
            raise SimError(f"unknown arm {arm!r}; known: {list(ARMS)}")

    def joint_positions(self, arm: str) -> np.ndarray:
        """The 7 joint positions of one arm (rad)."""
        self.check_arm(arm)
        return np.array([s[0] for s in self.pb_states(self.id, self.motor_args[0][arm])])

    def joint_velocities(self, arm: str) -> np.ndarray:
        """The 7 joint velocities of one arm (rad/s)."""
        self.check_arm(arm)
        return np.array([s[1] for s in self.pb_states(self.id, self.motor_args[0][arm])])

    def validate_positions(self, names: Sequence[str], q: Sequence[float]) -> np.ndarray:
        """``q`` as an array, checked against the joints ``names``.

        :raises SimError: wrong length, NaN or inf, a value outside its joint's limits.
        """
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

    def teleport(self, arm: str, q: np.ndarray) -> None:
        """Put one arm at ``q`` at rest (no time passes) and hold it there."""
        for n, v in zip(self.arm_joints[arm], q):
            self._p.resetJointState(self.id, self.joint_index[n], float(v), 0.0)
        self.hold[arm] = np.array(q, dtype=float)
        self.command(arm, q, np.zeros(N_JOINTS))

    def command(self, arm: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Set one arm's position-control motors to ``q`` with velocity feed-forward ``qd``."""
        idx, forces, kp, kd = self.motor_args
        self.pb_motor(
            self.id,
            idx[arm],
            pb.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=forces,
            positionGains=kp,
            velocityGains=kd,
        )

    def motor_call(self, arms: Sequence[str]) -> Callable:
        """The position-control motor call of these arms' joints, bound once (a step of a motion
        then only passes ``targetPositions`` and ``targetVelocities``, in the arms' joint order)."""
        idx, forces, kp, kd = self.motor_args
        return functools.partial(
            self.pb_motor,
            self.id,
            [j for a in arms for j in idx[a]],
            pb.POSITION_CONTROL,
            forces=forces * len(arms),
            positionGains=kp * len(arms),
            velocityGains=kd * len(arms),
        )

    def hold_still(self, arms: Sequence[str] = ARMS) -> None:
        """Command the arms to hold their last targets."""
        for arm in arms:
            self.command(arm, self.hold[arm], np.zeros(N_JOINTS))

    def stop_here(self, arms: Sequence[str]) -> None:
        """Hold the arms where they are now (a trajectory stopped part-way)."""
        for arm in arms:
            self.hold[arm] = self.joint_positions(arm)
            self.command(arm, self.hold[arm], np.zeros(N_JOINTS))

    # ----------------------------------------------------------------------------------------------
    # Poses
    # ----------------------------------------------------------------------------------------------
    def part_pose(self, part: int) -> np.ndarray:
        """4x4 world pose of a robot part's frame (the URDF frame of its moving link)."""
        if part < 0:
            return np.eye(4)  # the fixed base is the world frame
        st = self._p.getLinkState(self.id, part, computeForwardKinematics=True)
        return transform(st[4], st[5])

    def part_com(self, part: int) -> np.ndarray:
        """4x4 world pose of a robot part's inertial frame (constraints are anchored there)."""
        st = self._p.getLinkState(self.id, part, computeForwardKinematics=True)
        return transform(st[0], st[1])

    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a URDF link frame (``world`` is the identity)."""
        if link not in self.link:
            raise SimError(f"unknown link {link!r}")
        return self.part_pose(self.link[link]) @ self.offset[link]

    def link_poses(self) -> Dict[str, np.ndarray]:
        """4x4 world poses of every URDF link frame (one PyBullet call)."""
        idx = list(range(self._p.getNumJoints(self.id)))
        states = self._p.getLinkStates(self.id, idx, computeForwardKinematics=True)
        parts = {-1: np.eye(4)}
        for j, st in zip(idx, states):
            parts[j] = transform(st[4], st[5])
        return {name: parts[j] @ self.offset[name] for name, j in self.link.items()}

    def tool_pose(self, arm: str) -> np.ndarray:
        """4x4 world pose of an arm's tool frame (picker_tool / catcher_tool)."""
        self.check_arm(arm)
        return self.link_pose(f"{arm}_tool")

    # ----------------------------------------------------------------------------------------------
    # Collisions
    # ----------------------------------------------------------------------------------------------
    def collision(self, tick: int = 0) -> Optional[Contact]:
        """The first collision of the robot, or None: the physics' contacts between the arms and
        with the fixed set-up every step, the explicit pairs every ``self_check_every``."""
        for c in self.pb_contacts():  # one call: the robot's contacts with anything
            if c[8] < -PENETRATION and (c[2] == self.id or c[2] == self.support):
                return self._contact(c[3], c[4] if c[2] == self.id else -1, c[8], c[5], c[6])
        if tick % self._self_check_every == 0:
            hits = self._check_pairs(self._self_pairs)
            if hits:
                a, b, c = hits[0]
                return self._contact(a, b, c[8], c[5], c[6])
        return None

    def in_collision(self) -> Optional[str]:
        """The collision of the current configuration as text, without stepping (None = free)."""
        self._p.performCollisionDetection()
        hit = self.collision(0)
        return hit.text if hit else None

    def _check_pairs(self, pairs) -> List[Tuple[int, int, tuple]]:
        """(part a, part b, deepest PyBullet closest point) of the pairs of robot parts that
        penetrate by more than :data:`PENETRATION`; an AABB overlap test first keeps this cheap."""
        boxes = {j: self.pb_aabb(self.id, j) for j in {x for pq in pairs for x in pq}}
        hits = []
        for a, b in pairs:
            if not boxes_overlap(boxes[a], boxes[b]):
                continue
            # A positive query distance: with 0, PyBullet misses the overlap of two compound parts.
            near = self.pb_closest(self.id, self.id, 0.01, a, b)
            pts = [c for c in near if c[8] < -PENETRATION]
            if pts:
                hits.append((a, b, min(pts, key=lambda c: c[8])))
        return hits

    def _part_at(self, part: int, point) -> str:
        """The URDF link of a (possibly merged) robot part at a world point on it."""
        members = self.members[part]
        if len(members) == 1:
            return next(iter(members))
        t = self.part_pose(part)
        local = (np.linalg.inv(t) @ np.append(np.asarray(point, float), 1.0))[:3]
        return self.urdf.part_at(self._part_name[part], members, local)

    def _contact(self, a: int, b: int, depth: float, on_a, on_b) -> Contact:
        text = (
            f"collision between {self._part_at(a, on_a)} and {self._part_at(b, on_b)}"
            f" (depth {-depth * 1000:.1f} mm)"
        )
        return Contact(text, frozenset(x for x in (self._part_arm[a], self._part_arm[b]) if x))


def boxes_overlap(a, b) -> bool:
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
def quiet():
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
