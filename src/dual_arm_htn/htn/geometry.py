"""The geometry interface the HTN domain calls, a memoising wrapper, and an in-process implementation.

The domain never talks to ROS: it calls a :class:`Geometry` (IK, joint-space plans for one arm or
both, Cartesian plans, state checks, scene updates). Two implementations exist:

- :class:`dual_arm_htn.ros.geometry_client.RosGeometry` calls the ``motion_planner`` node's services
  (OMPL + KDL + FCL): used by the ``htn_planner`` node and the executive;
- :class:`LocalGeometry` (here) is a small numpy model for the unit tests: the WAM's FK and IK of
  :mod:`dual_arm_htn.kinematics` (the same chain as the URDF), sphere-swept collision between the
  two arms and with the table top, and *straight-line* joint motions with the same trapezoidal
  timing as the real planner (1.0 rad/s, 1.0 rad/s^2 per joint). It has no sampling-based planner on purpose: a straight line that collides fails, which is what the
  domain tests need (m17 vs m18 vs one arm at a time).

:class:`CachedGeometry` memoises every query on (call, arm, start, goal, other arm, scene), within
and across plans; strategies D and E re-ask the same sub-goals many times.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS, load_world
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.kinematics import LOWER, UPPER, WamKinematics
from dual_arm_htn.transforms import quat_to_matrix, quat_tuple

Joints = Tuple[float, ...]


# ------------------------------------------------------------------------------------------------
# Plain data of the interface
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Pose:
    """A pose in the world frame: position (m) and quaternion (x, y, z, w)."""

    position: Tuple[float, float, float]
    orientation: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> "Pose":
        """From a 4x4 homogeneous transform."""
        return cls(tuple(float(v) for v in T[:3, 3]), quat_tuple(T[:3, :3]))

    def matrix(self) -> np.ndarray:
        """As a 4x4 homogeneous transform."""
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(self.orientation)
        T[:3, 3] = self.position
        return T

    def key(self) -> Tuple[float, ...]:
        """Rounded values, for memo keys (0.1 mm, 1e-5)."""
        return tuple(round(v, 4) for v in self.position) + tuple(
            round(v, 5) for v in self.orientation
        )


@dataclass(frozen=True)
class MotionResult:
    """Answer of :meth:`Geometry.plan` / :meth:`Geometry.plan_cartesian`.

    :param success: a collision-free, time-parameterised motion exists.
    :param error: why not (e.g. ``"motion/plan both: picker_link_6 collides with catcher_sphere"``).
    :param duration: simulated seconds of the motion (the operator's cost).
    :param trajectory: the motion; for "both", 14 joints (picker first).
    """

    success: bool
    error: str = ""
    duration: float = 0.0
    trajectory: Optional[Trajectory] = None
    cached: bool = False

    @property
    def end(self) -> Joints:
        """The last point's positions."""
        return self.trajectory.end


@dataclass(frozen=True)
class IkResult:
    """Answer of :meth:`Geometry.ik`."""

    success: bool
    error: str = ""
    joints: Joints = ()


@dataclass(frozen=True)
class CheckResult:
    """Answer of :meth:`Geometry.check`: ``success`` means the request was valid."""

    success: bool
    error: str = ""
    in_collision: bool = False
    contacts: Tuple[str, ...] = ()


@dataclass(frozen=True)
class ScenePiece:
    """A piece of the planning scene (as dual_arm_htn/SceneObject): id, shape ("" unknown), colour,
    base-centre pose."""

    id: str
    shape: str
    colour: str
    pose: Pose


class Geometry:
    """The interface (see the module docstring). Every method answers, never raises, on bad input."""

    def ik(
        self,
        arm: str,
        pose: Pose,
        seed: Optional[Sequence[float]] = None,
        other_joints: Optional[Sequence[float]] = None,
    ) -> IkResult:
        """Joints of ``arm`` placing its tool frame at ``pose`` (collision-free w.r.t. the other arm)."""
        raise NotImplementedError

    def plan(
        self,
        arm: str,
        start: Sequence[float],
        goal: Optional[Sequence[float]] = None,
        goal_poses: Optional[Sequence[Pose]] = None,
        other_joints: Optional[Sequence[float]] = None,
    ) -> MotionResult:
        """Joint-space motion of one arm (7-D, the other held at ``other_joints``) or ``"both"``
        (14-D, picker first) to joints ``goal`` or tool poses ``goal_poses`` (1 or 2)."""
        raise NotImplementedError

    def plan_cartesian(
        self,
        arm: str,
        start: Sequence[float],
        waypoints: Sequence[Pose],
        other_joints: Optional[Sequence[float]] = None,
        check_collisions: bool = True,
    ) -> MotionResult:
        """Straight tool-line motion of one arm through ``waypoints``."""
        raise NotImplementedError

    def check(self, picker_joints: Sequence[float], catcher_joints: Sequence[float]) -> CheckResult:
        """Is this configuration of both arms in collision?"""
        raise NotImplementedError

    def update_scene(
        self,
        pieces: Sequence[ScenePiece],
        held: str = "",
        held_shape: str = "",
        held_colour: str = "",
        held_pose_in_tool: Optional[Pose] = None,
    ) -> int:
        """Replace the scene's pieces; returns the scene version (or -1 on failure)."""
        raise NotImplementedError


def _jkey(q: Optional[Sequence[float]]) -> Optional[Tuple[float, ...]]:
    return None if q is None else tuple(round(float(v), 4) for v in q)


class CachedGeometry(Geometry):
    """Memoise another :class:`Geometry`; thread-safe. Scene updates are sent only when the scene
    differs from the last one sent, and the memo key holds the scene's content (so returning to an
    earlier scene reuses its answers).

    :ivar hits: memo hits; :ivar misses: calls passed to the wrapped geometry.
    """

    def __init__(self, inner: Geometry, max_entries: int = 200000):
        self.inner = inner
        self.max_entries = max_entries
        self._memo: Dict[Any, Any] = {}
        self._lock = threading.RLock()
        self._scene: Any = None
        self.hits = 0
        self.misses = 0

    def _call(self, key: Any, fn):
        with self._lock:
            key = (key, self._scene)
            if key in self._memo:
                self.hits += 1
                return self._memo[key]
            self.misses += 1
            out = fn()
            if len(self._memo) >= self.max_entries:
                self._memo.clear()
            # Transport failures (server down) must not be remembered.
            if not getattr(out, "error", "").startswith("transport"):
                self._memo[key] = out
            return out

    def clear(self) -> None:
        """Forget every memoised answer (e.g. when the motion planner restarted)."""
        with self._lock:
            self._memo.clear()
            self._scene = None

    def ik(self, arm, pose, seed=None, other_joints=None):
        """See :meth:`Geometry.ik` (memoised)."""
        return self._call(
            ("ik", arm, pose.key(), _jkey(seed), _jkey(other_joints)),
            lambda: self.inner.ik(arm, pose, seed, other_joints),
        )

    def plan(self, arm, start, goal=None, goal_poses=None, other_joints=None):
        """See :meth:`Geometry.plan` (memoised)."""
        gp = None if goal_poses is None else tuple(p.key() for p in goal_poses)
        return self._call(
            ("plan", arm, _jkey(start), _jkey(goal), gp, _jkey(other_joints)),
            lambda: self.inner.plan(arm, start, goal, goal_poses, other_joints),
        )

    def plan_cartesian(self, arm, start, waypoints, other_joints=None, check_collisions=True):
        """See :meth:`Geometry.plan_cartesian` (memoised)."""
        wk = tuple(p.key() for p in waypoints)
        return self._call(
            ("cart", arm, _jkey(start), wk, _jkey(other_joints), check_collisions),
            lambda: self.inner.plan_cartesian(
                arm, start, waypoints, other_joints, check_collisions
            ),
        )

    def check(self, picker_joints, catcher_joints):
        """See :meth:`Geometry.check` (memoised)."""
        return self._call(
            ("check", _jkey(picker_joints), _jkey(catcher_joints)),
            lambda: self.inner.check(picker_joints, catcher_joints),
        )

    def update_scene(self, pieces, held="", held_shape="", held_colour="", held_pose_in_tool=None):
        """Send the scene only when it changed; returns the wrapped geometry's version (0 when
        unchanged)."""
        sig = (
            tuple(sorted((p.id, p.shape, p.colour, p.pose.key()) for p in pieces)),
            held,
            held_shape,
            held_colour,
            None if held_pose_in_tool is None else held_pose_in_tool.key(),
        )
        with self._lock:
            if sig == self._scene:
                return 0
            version = self.inner.update_scene(
                pieces, held, held_shape, held_colour, held_pose_in_tool
            )
            # An unknown scene on failure: nothing may be cached against it.
            self._scene = sig if version >= 0 else ("failed", id(sig))
            return version


# ------------------------------------------------------------------------------------------------
# Timing shared with the real planner: per-joint trapezoid, all joints synchronised
# ------------------------------------------------------------------------------------------------
def trapezoid_time(distance: float, vmax: float = 1.0, amax: float = 1.0) -> float:
    """Minimum time (s) to move ``distance`` (rad) from rest to rest under the limits."""
    d = abs(distance)
    if d < 1e-12:
        return 0.0
    if d >= vmax * vmax / amax:
        return d / vmax + vmax / amax
    return 2.0 * math.sqrt(d / amax)


def _profile(D: float, vmax: float, amax: float):
    """s(t), s'(t) (fractions of D) and the total time of a rest-to-rest trapezoid over D."""
    T = trapezoid_time(D, vmax, amax)
    if T == 0.0:
        return (lambda t: 1.0), (lambda t: 0.0), 0.0
    if D >= vmax * vmax / amax:
        ta, vp = vmax / amax, vmax
    else:
        ta = math.sqrt(D / amax)
        vp = amax * ta

    def pos(t: float) -> float:
        if t <= ta:
            x = 0.5 * amax * t * t
        elif t <= T - ta:
            x = 0.5 * amax * ta * ta + vp * (t - ta)
        else:
            r = T - t
            x = D - 0.5 * amax * r * r
        return min(1.0, max(0.0, x / D))

    def vel(t: float) -> float:
        if t <= ta:
            v = amax * t
        elif t <= T - ta:
            v = vp
        else:
            v = amax * max(0.0, T - t)
        return v / D

    return pos, vel, T


def time_path(
    names: Sequence[str],
    path: Sequence[Sequence[float]],
    vmax: float = 1.0,
    amax: float = 1.0,
    dt: float = 0.1,
) -> Trajectory:
    """Time a joint path (piecewise linear) with one trapezoid over its L-infinity arc length, so
    that no joint exceeds ``vmax`` / ``amax``; sampled every ``dt`` s and at the end.

    :param names: joint names (7 or 14).
    :param path: at least one configuration.
    """
    P = np.asarray(path, dtype=float)
    if len(P) == 1:
        p = tuple(float(v) for v in P[0])
        return Trajectory(tuple(names), (TrajectoryPoint(p, (0.0,) * len(p), 0.0),))
    seg = np.max(np.abs(np.diff(P, axis=0)), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    L = float(arc[-1])
    pos, vel, T = _profile(L, vmax, amax)
    n = max(1, int(math.ceil(T / dt)))
    pts = []
    for k in range(n + 1):
        t = T * k / n
        s = pos(t) * L
        i = int(np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(seg) - 1))
        f = 0.0 if seg[i] == 0 else (s - arc[i]) / seg[i]
        q = P[i] + f * (P[i + 1] - P[i])
        direction = (P[i + 1] - P[i]) / seg[i] if seg[i] > 0 else np.zeros(P.shape[1])
        v = direction * vel(t) * L
        pts.append(
            TrajectoryPoint(tuple(float(x) for x in q), tuple(float(x) for x in v), float(t))
        )
    return Trajectory(tuple(names), tuple(pts))


def joint_names(arm: str) -> Tuple[str, ...]:
    """Joint names of one arm, or of both (picker first)."""
    if arm == "both":
        return joint_names("picker") + joint_names("catcher")
    return tuple(f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1))


# ------------------------------------------------------------------------------------------------
# The in-process model
# ------------------------------------------------------------------------------------------------
class LocalGeometry(Geometry):
    """In-process geometry for unit tests (see the module docstring).

    :param world: config/world.yaml as a dict (default: loaded).
    :param vmax: joint velocity limit (rad/s); :param amax: acceleration limit (rad/s^2).
    :param check_step: largest joint change between collision-checked states (rad).
    :param margin: clearance demanded from the table top (m).
    """

    def __init__(
        self,
        world: Optional[dict] = None,
        vmax: float = 1.0,
        amax: float = 1.0,
        check_step: float = 0.05,
        margin: float = 0.005,
    ):
        self.world = world or load_world()
        self.vmax, self.amax, self.check_step, self.margin = vmax, amax, check_step, margin
        self.kinematics = WamKinematics(self.world)
        self.home = self.kinematics.home
        t = self.world["table"]
        self._table = (t["center"], t["size"], float(t["top_z"]))
        self.scene_version = 0
        self.calls = 0

    # ---- kinematics (dual_arm_htn.kinematics) -------------------------------------------------------
    def frames(self, arm: str, q: Sequence[float]) -> List[np.ndarray]:
        """World transforms of link_1 .. link_7 and the tool frame (8 matrices)."""
        return self.kinematics.frames(arm, q)

    def fk(self, arm: str, q: Sequence[float]) -> np.ndarray:
        """4x4 world transform of the arm's tool frame."""
        return self.kinematics.fk(arm, q)

    def spheres(self, arm: str, q: Sequence[float]) -> Tuple[np.ndarray, np.ndarray, List[str]]:
        """Collision spheres of one arm: centres (N, 3), radii (N,), link names."""
        F = self.frames(arm, q)
        p = [f[:3, 3] for f in F]
        segs = [
            (p[1], p[2], 0.065, f"{arm}_link_3"),  # shoulder -> elbow (upper arm)
            (p[3], p[4], 0.055, f"{arm}_link_4"),  # elbow -> wrist (forearm)
            (p[4], p[6], 0.05, f"{arm}_link_6"),  # wrist -> flange
        ]
        z = F[6][:3, 2]
        if arm == "picker":
            segs.append((p[6], p[6] + 0.07 * z, 0.05, "picker_gripper_link"))
        else:
            segs.append((p[6], p[6] + 0.10 * z, 0.03, "catcher_holder"))
        centres, radii, names = [], [], []
        for a, b, r, name in segs:
            n = max(2, int(math.ceil(np.linalg.norm(b - a) / r)) + 1)
            for f in np.linspace(0.0, 1.0, n):
                centres.append(a + f * (b - a))
                radii.append(r)
                names.append(name)
        if arm == "catcher":
            centres.append(p[7])
            radii.append(self.kinematics.tool_offset(arm) - 0.10)
            names.append("catcher_sphere")
        return np.array(centres), np.array(radii), names

    def _collisions(self, qp: Sequence[float], qc: Sequence[float]) -> List[str]:
        """Colliding pairs ("link_a collides with link_b") of a two-arm configuration."""
        cp, rp, np_ = self.spheres("picker", qp)
        cc, rc, nc = self.spheres("catcher", qc)
        out = []
        d = np.linalg.norm(cp[:, None, :] - cc[None, :, :], axis=2) - rp[:, None] - rc[None, :]
        if (d < 0).any():
            i, j = np.unravel_index(int(np.argmin(d)), d.shape)
            out.append(f"{np_[i]} collides with {nc[j]}")
        (cx, cy), (sx, sy), top = self._table
        for c, r, names in ((cp, rp, np_), (cc, rc, nc)):
            over = (np.abs(c[:, 0] - cx) < sx / 2 + r) & (np.abs(c[:, 1] - cy) < sy / 2 + r)
            low = c[:, 2] - r < top + self.margin
            hit = np.flatnonzero(over & low)
            if len(hit):
                out.append(f"{names[hit[0]]} collides with table")
        return out

    def _limits_error(self, q: Sequence[float]) -> str:
        q = np.asarray(q, dtype=float)
        if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
            return f"need {N_JOINTS} finite joint values, got {list(q)}"
        bad = np.flatnonzero((q < LOWER - 1e-6) | (q > UPPER + 1e-6))
        if len(bad):
            i = bad[0]
            return f"joint_{i + 1} = {q[i]:.3f} outside [{LOWER[i]}, {UPPER[i]}]"
        return ""

    def _other(self, arm: str, other: Optional[Sequence[float]]) -> np.ndarray:
        o = "catcher" if arm == "picker" else "picker"
        return self.home[o] if other is None or len(other) == 0 else np.asarray(other, dtype=float)

    def _pair(self, arm: str, q, other) -> Tuple[np.ndarray, np.ndarray]:
        return (q, other) if arm == "picker" else (other, q)

    def ik(self, arm, pose, seed=None, other_joints=None, avoid_collisions=True):
        """Damped least squares from ``seed``, home and a few fixed restarts; first solution within
        limits (and collision-free when ``avoid_collisions``)."""
        self.calls += 1
        if arm not in ARMS:
            return IkResult(False, f"unknown arm {arm!r}")
        other = self._other(arm, other_joints)
        target = pose.matrix()
        if not self.kinematics.within_reach(arm, target):
            return IkResult(False, f"compute_ik {arm}: {pose.position} out of reach")
        last = "no IK solution"
        for q in self.kinematics.ik_solutions(arm, target, seed):
            if avoid_collisions:
                col = self._collisions(*self._pair(arm, q, other))
                if col:
                    last = f"IK solutions in collision: {col[0]}"
                    continue
            return IkResult(True, "", tuple(float(v) for v in q))
        return IkResult(False, f"compute_ik {arm}: {last} for {pose.position}")

    # ---- motions -------------------------------------------------------------------------------
    def _check_line(self, qa_p, qa_c, qb_p, qb_c) -> Tuple[str, float]:
        """First collision along the straight joint line (both arms interpolated together)."""
        D = max(np.max(np.abs(qb_p - qa_p)), np.max(np.abs(qb_c - qa_c)))
        n = max(1, int(math.ceil(D / self.check_step)))
        for k in range(n + 1):
            f = k / n
            col = self._collisions(qa_p + f * (qb_p - qa_p), qa_c + f * (qb_c - qa_c))
            if col:
                return col[0], f
        return "", 1.0

    def plan(self, arm, start, goal=None, goal_poses=None, other_joints=None):
        """Straight joint line to the goal, collision-checked, trapezoid-timed."""
        self.calls += 1
        tag = f"motion/plan {arm}"
        if arm not in ARMS + ("both",):
            return MotionResult(False, f"{tag}: unknown arm")
        n = 2 * N_JOINTS if arm == "both" else N_JOINTS
        start = np.asarray(start, dtype=float)
        if start.shape != (n,):
            return MotionResult(False, f"{tag}: start needs {n} values")
        arms = ARMS if arm == "both" else (arm,)
        starts = np.split(start, len(arms))
        if goal is not None and len(goal):
            goal = np.asarray(goal, dtype=float)
            if goal.shape != (n,):
                return MotionResult(False, f"{tag}: goal needs {n} values")
            goals = np.split(goal, len(arms))
        elif goal_poses is not None and len(goal_poses) == len(arms):
            goals = []
            for i, a in enumerate(arms):
                if arm == "both":
                    # Each arm's IK against the other's start; the final pair is checked below.
                    oth = starts[1 - i]
                else:
                    oth = self._other(a, other_joints)
                r = self.ik(a, goal_poses[i], starts[i], oth, avoid_collisions=(arm != "both"))
                if not r.success:
                    return MotionResult(False, f"{tag}: {r.error}")
                goals.append(np.array(r.joints))
        else:
            return MotionResult(False, f"{tag}: give goal joints or {len(arms)} goal pose(s)")
        for q in list(starts) + list(goals):
            err = self._limits_error(q)
            if err:
                return MotionResult(False, f"{tag}: {err}")
        if arm == "both":
            a0, b0 = starts
            a1, b1 = goals
        else:
            other = self._other(arm, other_joints)
            a0, b0 = self._pair(arm, starts[0], other)
            a1, b1 = self._pair(arm, goals[0], other)
        col, f = self._check_line(a0, b0, a1, b1)
        if col:
            where = "start" if f == 0 else ("goal" if f == 1 else f"{100 * f:.0f}% of the way")
            return MotionResult(False, f"{tag}: {col} ({where})")
        path = [start, np.concatenate(goals)]
        traj = time_path(joint_names(arm), path, self.vmax, self.amax)
        return MotionResult(True, "", traj.duration, traj)

    def plan_cartesian(
        self, arm, start, waypoints, other_joints=None, check_collisions=True, max_step=0.02
    ):
        """Interpolate the tool line every ``max_step`` m, IK each pose from the previous joints."""
        self.calls += 1
        tag = f"motion/plan_cartesian {arm}"
        if arm not in ARMS:
            return MotionResult(False, f"{tag}: unknown arm")
        q = np.asarray(start, dtype=float)
        err = self._limits_error(q)
        if err:
            return MotionResult(False, f"{tag}: {err}")
        other = self._other(arm, other_joints)
        path = [q]
        T = self.fk(arm, q)
        for wp in waypoints:
            Tg = wp.matrix()
            dist = np.linalg.norm(Tg[:3, 3] - T[:3, 3])
            n = max(1, int(math.ceil(dist / max_step)))
            for k in range(1, n + 1):
                f = k / n
                Ti = Tg.copy()
                Ti[:3, 3] = T[:3, 3] + f * (Tg[:3, 3] - T[:3, 3])
                qn = self.kinematics.solve(arm, Ti, q, iterations=60)
                if qn is None or np.max(np.abs(qn - q)) > 0.5:
                    return MotionResult(False, f"{tag}: no IK along the line to {wp.position}")
                if check_collisions:
                    col = self._collisions(*self._pair(arm, qn, other))
                    if col:
                        return MotionResult(False, f"{tag}: {col[0]}")
                path.append(qn)
                q = qn
            T = Tg
        traj = time_path(joint_names(arm), path, self.vmax, self.amax)
        return MotionResult(True, "", traj.duration, traj)

    def check(self, picker_joints, catcher_joints):
        """Collision of a two-arm configuration (empty = home)."""
        self.calls += 1
        qp = self.home["picker"] if not len(picker_joints) else np.asarray(picker_joints, float)
        qc = self.home["catcher"] if not len(catcher_joints) else np.asarray(catcher_joints, float)
        for q in (qp, qc):
            err = self._limits_error(q)
            if err:
                return CheckResult(False, err)
        col = self._collisions(qp, qc)
        return CheckResult(True, "", bool(col), tuple(col))

    def update_scene(self, pieces, held="", held_shape="", held_colour="", held_pose_in_tool=None):
        """Pieces are not modelled in-process; only the version advances."""
        self.scene_version += 1
        return self.scene_version
