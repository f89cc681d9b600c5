"""A memoising :class:`~dual_arm_htn.htn.geometry.Geometry`: strategies D and E re-ask the same
sub-goals many times, within a plan and across plans.

Every query is remembered on (call, arm, start, goal, other arm, scene content); scene updates are
forwarded only when the scene changed, so returning to an earlier scene reuses its answers.
"""

from __future__ import annotations

import threading
from typing import Any, Dict, Optional, Sequence, Tuple

from dual_arm_htn.htn.geometry import Geometry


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
