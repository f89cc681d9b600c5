"""Forward and inverse kinematics of the two WAMs in the world frame (pure numpy).

The chain is the URDF's (``urdf/dual_arm_setup.urdf``, generated from the same values): the arm's
base at its ``mount`` and ``yaw`` of config/world.yaml, ``shoulder_height`` up to joint 1, then the
WAM's DH table of :mod:`dual_arm_htn.wam` split as the URDF splits it (each joint's origin
``Tx(a_prev) Rx(alpha_prev) Tz(d)``, the rotation about the joint's z), and the tool frame
``tool_offset`` along the flange z. The IK is damped least squares from a seed, home and a few fixed
random restarts: deterministic, good for the planner's unit tests and the simulation's reference
motions; the motion planner proper uses KDL on the URDF.

Typical use::

    kin = WamKinematics()                                 # config/world.yaml
    T = kin.fk("picker", q)                               # 4x4 tool pose in the world
    q = kin.ik("picker", T, seed=q0)                      # None when out of reach
    for q in kin.ik_solutions("picker", T, seed=q0):      # every solution in the order tried,
        if collision_free(q):                             # for a caller that must reject some
            break
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Optional

import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS, load_world
from dual_arm_htn.wam import WAM_DH, WAM_LIMITS

#: Joint limits as arrays (rad), joint 1 first.
LOWER = np.array([lo for lo, _ in WAM_LIMITS])
UPPER = np.array([hi for _, hi in WAM_LIMITS])
#: An IK solution is within this distance (m) and rotation (rad) of the target.
POSITION_TOLERANCE = 2e-4
ROTATION_TOLERANCE = 2e-3


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _origin(a: float, alpha: float, d: float) -> np.ndarray:
    """Tx(a) Rx(alpha) Tz(d), the URDF joint origin of the modified-DH split."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([[1, 0, 0, a], [0, ca, -sa, -d * sa], [0, sa, ca, d * ca], [0, 0, 0, 1.0]])


def rotation_error(r_goal: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame, rad) of the rotation taking ``r`` onto ``r_goal``."""
    e = r_goal @ r.T
    c = max(-1.0, min(1.0, (np.trace(e) - 1) / 2))
    angle = math.acos(c)
    v = np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
    s = np.linalg.norm(v)
    if s < 1e-9:
        if angle < 1e-6:
            return np.zeros(3)
        # 180 deg: the axis from the symmetric part.
        m = (e + np.eye(3)) / 2
        axis = m[:, int(np.argmax(np.diag(m)))]
        return math.pi * axis / np.linalg.norm(axis)
    return angle * v / s


class WamKinematics:
    """FK and IK of both arms of one set-up.

    :param world: config/world.yaml as a dict (default: loaded).
    :ivar home: arm -> home joints (rad).
    :ivar reach: shoulder-to-wrist-centre reach of the WAM (m).
    """

    def __init__(self, world: Optional[dict] = None):
        world = world or load_world()
        sh = float(world["shoulder_height"])
        self.home = {a: np.array(world["arms"][a]["home"], dtype=float) for a in ARMS}
        self._base = {}
        self._tool = {}
        for arm in ARMS:
            cfg = world["arms"][arm]
            base = np.eye(4)
            base[:3, 3] = cfg["mount"]
            self._base[arm] = base @ _rz(float(cfg["yaw"]))
            self._tool[arm] = float(cfg["tool_offset"])
        self._origins = [_origin(0.0, 0.0, sh)] + [
            _origin(WAM_DH[i - 1][0], WAM_DH[i - 1][1], WAM_DH[i][2]) for i in range(1, N_JOINTS)
        ]
        self._shoulder = {a: (self._base[a] @ self._origins[0])[:3, 3] for a in ARMS}
        self.reach = math.hypot(WAM_DH[2][2], WAM_DH[2][0]) + math.hypot(WAM_DH[4][2], WAM_DH[3][0])

    def tool_offset(self, arm: str) -> float:
        """Flange -> tool frame distance along the flange z (m)."""
        return self._tool[arm]

    # ---- forward ---------------------------------------------------------------------------------
    def frames(self, arm: str, q: Sequence[float]) -> list[np.ndarray]:
        """World transforms of link_1 .. link_7 and of the tool frame (8 matrices)."""
        t = self._base[arm]
        out = []
        for i in range(N_JOINTS):
            t = t @ self._origins[i] @ _rz(float(q[i]))
            out.append(t)
        tool = t.copy()
        tool[:3, 3] = t[:3, 3] + t[:3, 2] * self._tool[arm]
        out.append(tool)
        return out

    def fk(self, arm: str, q: Sequence[float]) -> np.ndarray:
        """4x4 world transform of the arm's tool frame."""
        return self.frames(arm, q)[-1]

    def tool_positions(self, arm: str, qs: np.ndarray) -> np.ndarray:
        """(N, 3) world positions of the tool frame at N configurations (N x 7): :meth:`fk`'s chain
        for many configurations at once (a drawn path through a trajectory's points)."""
        qs = np.asarray(qs, dtype=float).reshape(-1, N_JOINTS)
        rz = np.zeros((len(qs), N_JOINTS, 4, 4))
        c, s = np.cos(qs), np.sin(qs)
        rz[..., 0, 0], rz[..., 0, 1], rz[..., 1, 0], rz[..., 1, 1] = c, -s, s, c
        rz[..., 2, 2] = rz[..., 3, 3] = 1.0
        t = np.broadcast_to(self._base[arm], (len(qs), 4, 4))
        for i in range(N_JOINTS):
            t = t @ self._origins[i] @ rz[:, i]
        return t[:, :3, 3] + t[:, :3, 2] * self._tool[arm]

    @staticmethod
    def jacobian(frames: Sequence[np.ndarray]) -> np.ndarray:
        """Geometric Jacobian (6 x 7: linear over angular velocity, world frame) at the tool frame,
        from :meth:`frames` of one configuration."""
        tip = frames[-1][:3, 3]
        j = np.zeros((6, N_JOINTS))
        for i in range(N_JOINTS):
            z, o = frames[i][:3, 2], frames[i][:3, 3]
            j[:3, i] = np.cross(z, tip - o)
            j[3:, i] = z
        return j

    # ---- inverse ---------------------------------------------------------------------------------
    def within_reach(self, arm: str, target: np.ndarray) -> bool:
        """A cheap necessary test: the target's wrist centre lies within the shoulder-wrist reach."""
        wrist = target[:3, 3] - target[:3, 2] * (self._tool[arm] + WAM_DH[6][2])
        return bool(np.linalg.norm(wrist - self._shoulder[arm]) <= self.reach)

    def solve(self, arm: str, target: np.ndarray, q0: Sequence[float], iterations: int = 150):
        """Damped least squares from ``q0`` (clipped to the limits); the joints within
        :data:`POSITION_TOLERANCE` / :data:`ROTATION_TOLERANCE` of ``target``, or None.

        Every iterate stays within the joint limits and no joint moves more than 0.3 rad a step, so a
        path of nearby targets solved from each previous solution stays on one IK branch.
        """
        lam = 0.05
        q = np.clip(np.asarray(q0, dtype=float), LOWER, UPPER)
        for _ in range(iterations):
            frames = self.frames(arm, q)
            tool = frames[-1]
            ep = target[:3, 3] - tool[:3, 3]
            er = rotation_error(target[:3, :3], tool[:3, :3])
            if np.linalg.norm(ep) < POSITION_TOLERANCE and np.linalg.norm(er) < ROTATION_TOLERANCE:
                return q
            j = self.jacobian(frames)
            e = np.concatenate([ep, 0.5 * er])
            dq = j.T @ np.linalg.solve(j @ j.T + lam * lam * np.eye(6), e)
            n = np.max(np.abs(dq))
            if n > 0.3:
                dq *= 0.3 / n
            q = np.clip(q + dq, LOWER, UPPER)
        return None

    def seeds(self, arm: str, seed: Optional[Sequence[float]] = None) -> list[np.ndarray]:
        """The starts :meth:`ik_solutions` tries, in order: ``seed``, home, six fixed random
        configurations (within 80 % of the limits; the same every call)."""
        out = [np.asarray(seed, dtype=float)] if seed is not None and len(seed) else []
        out.append(self.home[arm])
        rng = np.random.default_rng(7)
        out += [rng.uniform(LOWER * 0.8, UPPER * 0.8) for _ in range(6)]
        return out

    def ik_solutions(
        self, arm: str, target: np.ndarray, seed: Optional[Sequence[float]] = None
    ) -> Iterator[np.ndarray]:
        """The solutions found from each of :meth:`seeds` in turn (nothing when out of reach).

        :param target: 4x4 world transform of the tool frame.
        """
        if arm not in ARMS:
            raise ValueError(f"unknown arm {arm!r}; use {', '.join(ARMS)}")
        if not self.within_reach(arm, target):
            return
        for q0 in self.seeds(arm, seed):
            q = self.solve(arm, target, q0)
            if q is not None:
                yield q

    def ik(
        self, arm: str, target: np.ndarray, seed: Optional[Sequence[float]] = None
    ) -> Optional[np.ndarray]:
        """The first of :meth:`ik_solutions`, or None."""
        return next(self.ik_solutions(arm, target, seed), None)


__all__ = ["WamKinematics", "rotation_error", "LOWER", "UPPER"]
