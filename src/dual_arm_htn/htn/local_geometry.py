"""An in-process :class:`~dual_arm_htn.htn.geometry.Geometry` for the unit tests (numpy only).

The WAM's FK and IK of :mod:`dual_arm_htn.kinematics` (the same chain as the URDF), sphere-swept
collision between the two arms and with the table top, and *straight-line* joint motions timed as
the real planner times its paths (:func:`dual_arm_htn.profiles.time_path`, 1.0 rad/s and 1.0 rad/s^2
per joint). It has no sampling-based planner on purpose: a straight line that collides fails, which
is what the domain tests need (m17 vs m18 vs one arm at a time).
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS, load_world
from dual_arm_htn.htn.geometry import CheckResult, Geometry, IkResult, MotionResult
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.kinematics import LOWER, UPPER, WamKinematics
from dual_arm_htn.profiles import time_path
from dual_arm_htn.wam import joint_names


def timed(arm: str, path: Sequence[Sequence[float]], vmax: float, amax: float) -> Trajectory:
    """A joint path of ``arm`` (one arm or ``both``) timed by :func:`~dual_arm_htn.profiles.time_path`."""
    return Trajectory(
        joint_names(arm),
        tuple(
            TrajectoryPoint(tuple(float(x) for x in q), tuple(float(x) for x in v), t)
            for t, q, v in time_path(path, vmax, amax)
        ),
    )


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
        traj = timed(arm, path, self.vmax, self.amax)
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
        traj = timed(arm, path, self.vmax, self.amax)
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
