"""The HTN's geometry interface over the ``motion_planner`` node's services.

Persistent service connections, a wall-clock timeout on every call. When the motion planner dies and
roslaunch respawns it, a call that found it gone waits for the new one (``reconnect`` wall seconds),
and the first connection to the new server re-sends the planning scene the old one had (the pieces,
the held piece) before any query: a query asked again gets the same answer (the planner's seed
depends on the query, not on its history). A call that cannot reach a server answers
``success=False`` with an error starting with ``"transport"`` (never memoised by
:class:`~dual_arm_htn.htn.memo.CachedGeometry`).
"""

from __future__ import annotations

import threading
from typing import Optional

import rospy
from geometry_msgs.msg import Point, Quaternion
from geometry_msgs.msg import Pose as PoseMsg
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from dual_arm_htn.htn.geometry import CheckResult, Geometry, IkResult, MotionResult, Pose
from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.msg import SceneObject
from dual_arm_htn.ros.calls import CallError, Service
from dual_arm_htn.ros.plan_responses import PlanCartesianPlain, PlanMotionPlain, trajectory_from_msg
from dual_arm_htn.srv import CheckState, ComputeIK, UpdateScene


def pose_msg(p: Pose):
    """geometry_msgs/Pose of a :class:`Pose`."""
    return PoseMsg(Point(*p.position), Quaternion(*p.orientation))


def trajectory_to_msg(traj: Trajectory):
    """trajectory_msgs/JointTrajectory of a plain :class:`Trajectory`."""
    msg = JointTrajectory()
    msg.joint_names = list(traj.joint_names)
    for p in traj.points:
        msg.points.append(
            JointTrajectoryPoint(
                positions=list(p.positions),
                velocities=list(p.velocities),
                time_from_start=rospy.Duration.from_sec(p.time_from_start),
            )
        )
    return msg


class RosGeometry(Geometry):
    """:class:`Geometry` through ``motion/compute_ik``, ``motion/plan``, ``motion/plan_cartesian``,
    ``motion/check_state`` and ``motion/update_scene``.

    :param ns: namespace of the motion planner's services.
    :param timeout: wall seconds per call.
    :param time_limit: planning time limit passed to motion/plan (0 = the node's default).
    :param wait: wall seconds to wait for the services at construction, then connected to them
        (0: neither: each connects at its first call).
    :param reconnect: wall seconds a call waits for a motion planner that went away to be back
        (respawned) before it is made again; 0: the call fails.
    :raises CallError: the services did not appear within ``wait``.
    """

    def __init__(
        self,
        ns: str = "motion",
        timeout: float = 10.0,
        time_limit: float = 0.0,
        wait: float = 30.0,
        reconnect: float = 30.0,
    ):
        self.time_limit = time_limit
        #: The motion planner's address the scene was last sent to, and that scene's request.
        self._server = ""
        self._last_scene: Optional[dict] = None
        self._scene_lock = threading.RLock()
        #: How many times a new motion planner was given the last scene.
        self.scenes_resent = 0

        def service(name, srv_type):
            return Service(
                f"{ns}/{name}",
                srv_type,
                timeout,
                persistent=True,
                reconnect=reconnect,
                on_connect=self._connected,
            )

        self._ik = service("compute_ik", ComputeIK)
        # The trajectories come as plain data straight from the wire (plan_responses).
        self._plan = service("plan", PlanMotionPlain)
        self._cart = service("plan_cartesian", PlanCartesianPlain)
        self._check = service("check_state", CheckState)
        self._scene = service("update_scene", UpdateScene)
        if wait > 0:
            for s in (self._ik, self._plan, self._cart, self._check, self._scene):
                s.wait(wait)
            # Connected now, so that the first plan does not spend its first queries on it.
            for s in (self._ik, self._plan, self._cart, self._check, self._scene):
                s.connect()

    def _connected(self, server: str) -> None:
        """A connection to ``server`` was made: when it is another motion planner than the one the
        scene went to (it was respawned), give it the last scene (all its services are one node's,
        behind one address)."""
        with self._scene_lock:
            old, self._server = self._server, server
            if not old or old == server:
                return
            if self._last_scene is None:
                rospy.logwarn(f"motion planner restarted ({server}): no scene to send it yet")
                return
            rospy.logwarn(f"motion planner restarted ({server}): sending it the planning scene")
            try:
                r = self._scene(**self._last_scene)
            except CallError as e:
                rospy.logerr(f"motion planner: the scene could not be re-sent: {e}")
                self._server = ""  # the next connection tries again
                return
            if r.success:
                self.scenes_resent += 1
            else:
                rospy.logerr(f"motion planner: the re-sent scene was refused: {r.error}")

    def ik(self, arm, pose, seed=None, other_joints=None):
        """See :meth:`Geometry.ik`."""
        try:
            r = self._ik(
                arm=arm,
                pose=pose_msg(pose),
                seed=list(seed or []),
                timeout=0.0,
                avoid_collisions=True,
                other_joints=list(other_joints or []),
            )
        except CallError as e:
            return IkResult(False, f"transport: {e}")
        return IkResult(r.success, r.error, tuple(r.joints))

    def plan(self, arm, start, goal=None, goal_poses=None, other_joints=None):
        """See :meth:`Geometry.plan`."""
        try:
            r = self._plan(
                arm=arm,
                start=list(start),
                goal=list(goal) if goal is not None else [],
                goal_poses=[pose_msg(p) for p in (goal_poses or [])],
                other_joints=list(other_joints) if other_joints is not None else [],
                time_limit=self.time_limit,
            )
        except CallError as e:
            return MotionResult(False, f"transport: {e}")
        if not r.success:
            return MotionResult(False, r.error or f"motion/plan {arm}: failed")
        return MotionResult(True, "", r.duration, r.trajectory, r.cached)

    def plan_cartesian(self, arm, start, waypoints, other_joints=None, check_collisions=True):
        """See :meth:`Geometry.plan_cartesian`; a partial path (fraction < 1) is a failure."""
        try:
            r = self._cart(
                arm=arm,
                start=list(start),
                waypoints=[pose_msg(p) for p in waypoints],
                other_joints=list(other_joints) if other_joints is not None else [],
                max_step=0.0,
                check_collisions=check_collisions,
            )
        except CallError as e:
            return MotionResult(False, f"transport: {e}")
        if not r.success or r.fraction < 1.0 - 1e-6:
            return MotionResult(
                False,
                r.error
                or f"motion/plan_cartesian {arm}: only " f"{100 * r.fraction:.0f}% of the line",
            )
        return MotionResult(True, "", r.duration, r.trajectory, r.cached)

    def check(self, picker_joints, catcher_joints):
        """See :meth:`Geometry.check`."""
        try:
            r = self._check(picker_joints=list(picker_joints), catcher_joints=list(catcher_joints))
        except CallError as e:
            return CheckResult(False, f"transport: {e}")
        return CheckResult(r.success, r.error, r.in_collision, tuple(r.contacts))

    def update_scene(
        self,
        pieces,
        held="",
        held_shape="",
        held_colour="",
        held_pose_in_tool: Optional[Pose] = None,
    ):
        """See :meth:`Geometry.update_scene`; -1 when the server refused or was unreachable."""
        objs = [
            SceneObject(id=p.id, shape=p.shape, colour=p.colour, pose=pose_msg(p.pose))
            for p in pieces
        ]
        request = dict(
            pieces=objs,
            held=held,
            held_shape=held_shape,
            held_colour=held_colour,
            held_pose_in_tool=pose_msg(held_pose_in_tool or Pose((0.0, 0.0, 0.0))),
        )
        with self._scene_lock:
            # Kept before the call: if it finds a new server, the connection hook sends it this one.
            self._last_scene = request
            try:
                r = self._scene(**request)
            except CallError:
                return -1
        return r.scene_version if r.success else -1


__all__ = ["RosGeometry", "trajectory_from_msg", "trajectory_to_msg", "pose_msg"]
