"""The geometry interface the HTN domain calls: IK, joint-space plans for one arm or both, Cartesian
plans, state checks and scene updates, with the plain data they answer.

The domain never talks to ROS: it calls a :class:`Geometry`. Two implementations exist:

- :class:`dual_arm_htn.ros.geometry_client.RosGeometry` calls the ``motion_planner`` node's services
  (OMPL + KDL + FCL): used by the ``htn_planner`` node and the executive;
- :class:`dual_arm_htn.htn.local_geometry.LocalGeometry`, a small in-process model for the unit
  tests.

:class:`dual_arm_htn.htn.memo.CachedGeometry` wraps either and memoises every query.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.transforms import quat_to_matrix, quat_tuple

Joints = Tuple[float, ...]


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
