"""The executive's clients of the robot and of perception over ROS (what
:class:`~dual_arm_htn.executive.runner.Executive` drives through its small interfaces).

Every wait runs against a wall-clock deadline (simulated time stands still while the robot is idle).
The perception client survives a respawned perception node (it gives the new one the run's blob
tracks).

Each topic and action is a connection of its own, read by a thread of its own: a controller's
result can be read before the ``/clock`` and ``joint_states`` messages that the driver sent ahead
of it (a loaded machine showed both 0.6 simulated s behind after a result, and a ``/clock`` that
said nothing during a run's first seconds). So the robot's time is the latest of ``/clock`` and the
joint states' stamps, and after a result the client waits for the joint states of the result's
moment before anything reads them (the next trajectory, a dwell, the step's end time).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import cv2
import numpy as np
import rospy
import tf2_ros
from actionlib import ActionClient, ClientGoalHandle, CommState
from actionlib_msgs.msg import GoalStatus
from sensor_msgs.msg import CameraInfo, Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandGoal,
)
from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.executive.robot import GripperOutcome
from dual_arm_htn.executive.view import SPOT_RADIUS, spot_in_view
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.perception.book import Observation
from dual_arm_htn.perception.camera import Camera, camera_from_world_yaml
from dual_arm_htn.perception.occlusion import Occlusion
from dual_arm_htn.ros.calls import CallError, Service, wait_until
from dual_arm_htn.ros.perception_node import WORLD_FRAME, image_to_depth
from dual_arm_htn.srv import Examine, Observe, RestoreTracks
from dual_arm_htn.transforms import quat_to_matrix
from dual_arm_htn.wam import joint_names

#: Wall seconds to wait for the depth image of an observation (rendered with its colour image).
DEPTH_WAIT_S = 2.0
#: Wall seconds to wait after a result for the joint states stamped at or after it.
JOINT_STATE_WAIT_S = 2.0
#: A view stamped this much (s of the robot's clock) before its request is older than the request:
#: half a physics step (the simulator's frames and joint states are stamped with its steps' times).
VIEW_STAMP_TOLERANCE_S = 0.002
#: Wall seconds between two requests of a view that came older than its request.
VIEW_RETRY_S = 0.02
#: An arm whose joints move less than this (rad) in a two-arm trajectory needs no goal.
STILL_RAD = 1e-6


def trajectory_msg(traj: Trajectory) -> JointTrajectory:
    """A plan's :class:`Trajectory` as trajectory_msgs/JointTrajectory."""
    msg = JointTrajectory()
    msg.joint_names = list(traj.joint_names)
    for p in traj.points:
        pt = JointTrajectoryPoint()
        pt.positions = list(p.positions)
        pt.velocities = list(p.velocities)
        pt.time_from_start = rospy.Duration.from_sec(p.time_from_start)
        msg.points.append(pt)
    return msg


def split_by_arm(trajectory: Trajectory) -> Dict[str, Trajectory]:
    """arm -> the trajectory of that arm's 7 columns. In a two-arm trajectory an arm whose joints
    stay where they are gets none (it needs no goal)."""
    names = list(trajectory.joint_names)
    parts = {}
    for arm in ARMS:
        cols = [names.index(n) for n in joint_names(arm) if n in names]
        if not cols:
            continue
        if len(cols) != N_JOINTS:
            raise ValueError(f"{arm}: the trajectory names {len(cols)} of its 7 joints")
        pts = tuple(
            TrajectoryPoint(
                tuple(p.positions[c] for c in cols),
                tuple(p.velocities[c] for c in cols) if p.velocities else (),
                p.time_from_start,
            )
            for p in trajectory.points
        )
        parts[arm] = Trajectory(joint_names(arm), pts)
    if len(parts) > 1:
        still = [a for a, t in parts.items() if _stands_still(t)]
        for arm in still[: len(parts) - 1]:
            del parts[arm]
    return parts


def _stands_still(trajectory: Trajectory) -> bool:
    q0 = np.asarray(trajectory.start, dtype=float)
    return all(np.allclose(p.positions, q0, atol=STILL_RAD, rtol=0.0) for p in trajectory.points)


class Action:
    """One action client and its last goal, every wait against a wall-clock deadline.

    actionlib's plain ActionClient: SimpleActionClient stores a goal's handle only after sending it,
    so a status that arrives first is dropped with an error in the log.

    :param name: the action's name (``picker/arm_controller/follow_joint_trajectory``).
    :param action_type: its action message class.
    """

    def __init__(self, name: str, action_type):
        self.name = rospy.resolve_name(name)
        self.client = ActionClient(name, action_type)
        self.goal: Optional[ClientGoalHandle] = None

    def wait(self, timeout: float) -> None:
        """Wait for the action server (wall seconds); :raises CallError: not there in time."""
        # wait_for_server counts simulated time, which stands still while idle: poll it instead.
        if not wait_until(lambda: self.client.wait_for_server(rospy.Duration(0.01)), timeout):
            raise CallError(f"{self.name}: no action server within {timeout:.0f} s")

    def send(self, goal) -> None:
        """Send a goal (it replaces the last one here; the server decides what happens to that)."""
        self.goal = self.client.send_goal(goal)

    def ended(self) -> bool:
        """The last goal has its result (or there is none)."""
        return self.goal is None or self.goal.get_comm_state() in (CommState.DONE, CommState.LOST)

    def gone(self) -> bool:
        """The action server no longer listens to the goals (its node died)."""
        return self.client.pub_goal.get_num_connections() == 0

    def wait_result(self, timeout: float):
        """Wait up to ``timeout`` wall seconds for the last goal's result: (state, result), or None
        when it did not come (the goal is cancelled then).

        :raises CallError: the server went away (without the robot the run cannot go on).
        """
        if not wait_until(lambda: self.ended() or self.gone(), timeout):
            self.cancel()
            return None
        if not self.ended():
            raise CallError(f"{self.name}: the action server is gone (its node died?)")
        return self.goal.get_goal_status(), self.goal.get_result()

    def result_stamp(self) -> float:
        """The stamp (s) of the last goal's result message: the server's time when the goal
        ended, or was refused (0: no result)."""
        msg = self.goal.comm_state_machine.latest_result if self.goal is not None else None
        return msg.header.stamp.to_sec() if msg is not None else 0.0

    def status_text(self, state: int) -> str:
        """The goal's terminal state and the server's text, for an error message."""
        text = self.goal.get_goal_status_text() if self.goal is not None else ""
        return f"{self.name}: {GoalStatus.to_string(state)} {text}".strip()

    def cancel(self) -> None:
        """Cancel the last goal if it is still under way (the arm stops where it is)."""
        if not self.ended():
            self.goal.cancel()


#: FollowJointTrajectory error codes by value, for the error strings.
FJT_ERRORS = {
    getattr(FollowJointTrajectoryResult, n): n
    for n in (
        "SUCCESSFUL",
        "INVALID_GOAL",
        "INVALID_JOINTS",
        "OLD_HEADER_TIMESTAMP",
        "PATH_TOLERANCE_VIOLATED",
        "GOAL_TOLERANCE_VIOLATED",
    )
}


class ArmController(Action):
    """One arm's ``control_msgs/FollowJointTrajectory`` action client.

    :param namespace: the controller's namespace (``picker/arm_controller``).
    """

    def __init__(self, namespace: str):
        super().__init__(f"{namespace}/follow_joint_trajectory", FollowJointTrajectoryAction)

    @staticmethod
    def goal_of(trajectory: Trajectory) -> FollowJointTrajectoryGoal:
        """The goal of a trajectory, its stamp 0 (start on arrival) until the sender sets it."""
        return FollowJointTrajectoryGoal(trajectory=trajectory_msg(trajectory))

    def result(self, deadline: float) -> str:
        """Wait for the goal's end until the wall-clock ``deadline`` (time.monotonic()): "" when it
        succeeded, else what failed (the controller named)."""
        got = self.wait_result(max(0.0, deadline - time.monotonic()))
        if got is None:
            return f"{self.name}: no result in time"
        state, res = got
        if res is not None and res.error_code != FollowJointTrajectoryResult.SUCCESSFUL:
            code = FJT_ERRORS.get(res.error_code, str(res.error_code))
            return f"{self.name}: {code}: {res.error_string}"
        return "" if state == GoalStatus.SUCCEEDED else self.status_text(state)


class RosRobot:
    """The cell's standard interfaces: ``joint_states``, one FollowJointTrajectory controller per
    arm, the picker's GripperCommand action and the clock.

    A trajectory of both arms is sent as two goals with the same stamp ``start_delay`` in the
    future (the controllers start them together); an arm that does not move in it gets no goal.

    :param params: the node's parameters (:func:`~dual_arm_htn.ros.executive_node.read_params`).
    :param controllers: arm -> its trajectory client (default: an :class:`ArmController` in each
        arm's ``params["controllers"]`` namespace); ``gripper``: the gripper's (default: the
        ``params["gripper"]["action"]`` client). Given, for tests without a master.
    """

    def __init__(self, params: dict, controllers: Optional[Dict] = None, gripper=None):
        self.timeouts = params["timeouts"]
        self.start_delay = params["start_delay"]
        self.gripper_params = params["gripper"]
        self._joints: Dict[str, Tuple[float, ...]] = {}
        self._stamp = 0.0
        self._lock = threading.Lock()
        self._sub = rospy.Subscriber("joint_states", JointState, self._on_joints, queue_size=5)
        self.controllers = controllers or {
            arm: ArmController(params["controllers"][arm]) for arm in ARMS
        }
        self.gripper_action = gripper or Action(self.gripper_params["action"], GripperCommandAction)

    def _on_joints(self, msg: JointState) -> None:
        pos = dict(zip(msg.name, msg.position))
        with self._lock:
            for arm in ARMS:
                names = joint_names(arm)
                if all(n in pos for n in names):
                    self._joints[arm] = tuple(float(pos[n]) for n in names)
            self._stamp = msg.header.stamp.to_sec()

    def wait_ready(self, timeout: float) -> None:
        """Wait for both arms' joint states and every action server (wall seconds).

        :raises CallError: one is not there in time (named).
        """
        if not wait_until(lambda: len(self._joints) == len(ARMS), timeout):
            missing = [a for a in ARMS if a not in self._joints]
            raise CallError(
                f"joint_states: no {' or '.join(missing)} joints within {timeout:.0f} s"
            )
        for action in (*self.controllers.values(), self.gripper_action):
            action.wait(timeout)

    def now(self) -> float:
        """The robot's clock (/clock in simulation), s: the latest of ``/clock`` and the stamp of
        the newest joint states (the clock's subscription may lag behind them)."""
        with self._lock:
            stamp = self._stamp
        return max(rospy.get_time(), stamp)

    def joints(self) -> Dict[str, Tuple[float, ...]]:
        """The latest joint states of both arms."""
        with self._lock:
            return dict(self._joints)

    def execute(self, trajectory: Trajectory) -> Tuple[bool, str]:
        """Run a trajectory of one arm or both; (success, error naming the controller)."""
        try:
            parts = split_by_arm(trajectory)
        except ValueError as e:
            return False, str(e)
        if not parts:
            return False, f"trajectory names no arm's joints: {list(trajectory.joint_names)}"
        # Every goal is built before the stamp is taken and the first is sent: from the first goal
        # on, simulated time runs, and a goal that arrives after its stamp starts late (a
        # simulated controller keeps it in step with its partner; a real one would make the arm
        # catch up), so the goals leave back to back.
        goals = {arm: ArmController.goal_of(part) for arm, part in parts.items()}
        if len(goals) > 1:
            stamp = rospy.Time.from_sec(self.now() + self.start_delay)
            for goal in goals.values():
                goal.trajectory.header.stamp = stamp
        for arm, goal in goals.items():
            self.controllers[arm].send(goal)
        limit = (
            self.timeouts["trajectory_base"]
            + self.timeouts["trajectory_factor"] * trajectory.duration
            + self.start_delay
        )
        deadline = time.monotonic() + limit
        errors = []
        waiting = list(parts)
        while waiting:
            # The results in the order they come: a goal refused or stopped while its partner
            # still moves stops the partner at once, not when the partner's motion is over.
            if not wait_until(
                lambda: any(self.controllers[a].ended() for a in waiting),
                max(0.0, deadline - time.monotonic()),
            ):
                done = waiting[0]  # none in time: result() cancels it and says so
            else:
                done = next(a for a in waiting if self.controllers[a].ended())
            waiting.remove(done)
            err = self.controllers[done].result(deadline)
            if err:
                errors.append(err)
                # One arm stopped: stop the other where it is too, then plan again from there.
                for other in waiting:
                    self.controllers[other].cancel()
        self._wait_joints_after(max(self.controllers[a].result_stamp() for a in parts))
        return (not errors), "; ".join(errors)

    def _wait_joints_after(self, stamp: float) -> None:
        """Wait (wall-clock bound) until this node has the joint states stamped at or after
        ``stamp``, a result's: the driver publishes them before the result, but on another
        connection, which may be read later; the next motion must start from where the arms
        are at the end, not from a state of the motion."""
        if not wait_until(lambda: self._stamp >= stamp - 1e-6, JOINT_STATE_WAIT_S):
            rospy.logwarn(
                "executive: no joint states of t=%.3f s within %.1f s of the result (newest: "
                "%.3f s)",
                stamp,
                JOINT_STATE_WAIT_S,
                self._stamp,
            )

    def gripper(self, command: str) -> GripperOutcome:
        """Open (to ``gripper/open_position``) or close (to 0, pressing with at most
        ``gripper/max_effort``): holding when a close stalled on something (gap > 0)."""
        if command not in ("open", "close"):
            return GripperOutcome(False, f"unknown gripper command {command!r}; use open or close")
        g = self.gripper_params
        goal = GripperCommandGoal()
        goal.command.position = float(g["open_position"]) if command == "open" else 0.0
        goal.command.max_effort = float(g["max_effort"])
        action = self.gripper_action
        action.send(goal)
        limit = self.timeouts["gripper"]
        got = action.wait_result(limit)
        if got is None:
            return GripperOutcome(False, f"{action.name}: no result within {limit:.0f} s")
        state, res = got
        if state != GoalStatus.SUCCEEDED or res is None:
            return GripperOutcome(False, action.status_text(state))
        return GripperOutcome(True, holding=command == "close" and res.stalled and res.position > 0)


class RosPerception:
    """perception/observe and perception/examine, and the Kinect's depth image with its
    camera_info (whether a view shows the table at a spot)."""

    def __init__(self, timeouts: Dict[str, float], now: Optional[Callable[[], float]] = None):
        """:param now: the robot's clock (s; :meth:`RosRobot.now`): a view the perception node
        returns stamped before the moment it was asked for is asked for again (the node waits for
        an image stamped at or after its own ``/clock``, and that subscription may lag behind the
        robot's: an older image may show a piece where it lay before it was picked). None: any
        view is taken."""
        self._now = now
        self._view_timeout = float(timeouts["perception"])

        # A respawned perception node is waited for as long as at start-up, then given the run's
        # blob tracks (_connected) before the call that found the old one gone is made again.
        def service(name, srv_type):
            return Service(
                name,
                srv_type,
                timeouts["perception"],
                persistent=True,
                reconnect=timeouts["startup"],
                on_connect=self._connected,
            )

        self.observe_srv = service("perception/observe", Observe)
        self.examine_srv = service("perception/examine", Examine)
        self.restore_srv = Service(
            "perception/restore_tracks", RestoreTracks, timeouts["perception"]
        )
        #: The perception node's address, and the last sighting of every blob it reported (by id).
        self._server = ""
        self._tracks: Dict[int, object] = {}
        self._restore_lock = threading.RLock()
        #: How many times a new perception node was given the run's tracks.
        self.restores = 0
        self.last_image = None
        self._cond = threading.Condition()
        self._depth: Optional[Image] = None
        self._info: Optional[CameraInfo] = None
        self._stamp = 0.0
        self._camera_pose: Optional[np.ndarray] = None
        self._occlusion: Optional[Occlusion] = None
        self._tf = tf2_ros.Buffer()
        self._tf_listener = tf2_ros.TransformListener(self._tf)
        self._subs = [
            rospy.Subscriber("perception/debug_image", Image, self._on_debug, queue_size=1),
            rospy.Subscriber("kinect/depth/image_raw", Image, self._on_depth, queue_size=1),
            rospy.Subscriber("kinect/rgb/camera_info", CameraInfo, self._on_info, queue_size=1),
        ]

    def _on_debug(self, msg: Image) -> None:
        self.last_image = msg

    def _on_depth(self, msg: Image) -> None:
        with self._cond:
            self._depth = msg
            self._cond.notify_all()

    def _on_info(self, msg: CameraInfo) -> None:
        with self._cond:
            self._info = msg
            self._cond.notify_all()

    def wait_ready(self, timeout: float) -> None:
        """Wait for both services."""
        self.observe_srv.wait(timeout)
        self.examine_srv.wait(timeout)

    def _connected(self, server: str) -> None:
        """A connection to ``server``: when another perception node than the one that reported the
        blobs (it was respawned), give it the run's tracks and one table view (an examination needs
        a view first), so that ids stay those of the run."""
        with self._restore_lock:
            old, self._server = self._server, server
            if not old or old == server or not self._tracks:
                return
            rospy.logwarn(f"perception restarted ({server}): restoring {len(self._tracks)} tracks")
            try:
                r = self.restore_srv(blobs=list(self._tracks.values()))
                if not r.success:
                    raise CallError(r.error)
                view = self.observe_srv()
            except CallError as e:
                rospy.logerr(f"perception: the blob tracks could not be restored: {e}")
                self._server = ""  # the next connection tries again
                return
            if view.success:
                self._remember(view.blobs)
            self.restores += 1

    def _remember(self, blobs) -> None:
        with self._restore_lock:
            self._tracks.update((int(b.id), b) for b in blobs)

    def observe(self) -> Observation:
        """perception/observe, of the world at or after this moment of the robot's clock (see
        ``now``); :raises CallError: when it fails, or no view that recent comes within the
        perception timeout (wall s)."""
        since = self._now() if self._now is not None else None
        deadline = time.monotonic() + self._view_timeout
        while True:
            r = self.observe_srv()
            if not r.success:
                raise CallError(f"perception/observe: {r.error}")
            if since is None or r.stamp >= since - VIEW_STAMP_TOLERANCE_S:
                break
            if time.monotonic() > deadline:
                raise CallError(
                    f"perception/observe: no view of the table at or after {since:.3f} s within "
                    f"{self._view_timeout:.0f} s (the newest is of {r.stamp:.3f} s)"
                )
            time.sleep(VIEW_RETRY_S)
        self._remember(r.blobs)
        n, m = len(r.S.rows), len(r.S.cols)
        S = np.array(r.S.data, dtype=float).reshape(n, m) if n and m else np.zeros((n, m))
        self._stamp = float(r.stamp)
        return Observation(list(r.blobs), list(r.S.rows), list(r.S.cols), S, r.stamp)

    def in_view(self, spot) -> bool:
        """Whether the depth image of the last observation shows the table at ``spot`` (world
        xyz, m; :func:`~dual_arm_htn.executive.view.spot_in_view`). False when that image or the
        camera's calibration is not there: an unseen spot proves nothing."""
        # The depth image and camera_info come on topics of their own, and either can arrive
        # after the observation's answer: wait for both (without them nothing is in view).
        with self._cond:
            fresh = self._cond.wait_for(
                lambda: self._depth is not None
                and self._info is not None
                and self._depth.header.stamp.to_sec() >= self._stamp - 1e-6,
                DEPTH_WAIT_S,
            )
            msg = self._depth
        camera = self._camera(msg) if fresh else None
        if camera is None:
            rospy.logwarn_throttle(
                10.0,
                f"executive: no depth image and camera_info of the view of {self._stamp:.3f} s "
                f"within {DEPTH_WAIT_S:.0f} s: its spots count as unseen",
            )
            return False
        return spot_in_view(image_to_depth(msg), camera, spot)

    def hidden_by(
        self, joints: Mapping[str, Sequence[float]], spots: Sequence[Sequence[float]]
    ) -> Optional[Dict[str, List[int]]]:
        """Which of the ``spots`` (world xyz, m) each arm would hide from the camera in the
        configuration ``joints`` (arm -> 7 joints), predicted from the robot description
        (:class:`~dual_arm_htn.perception.occlusion.Occlusion`); None when the camera's model or
        the robot description is not there (nothing is predicted then)."""
        if self._occlusion is None:
            with self._cond:
                self._cond.wait_for(
                    lambda: self._depth is not None and self._info is not None, DEPTH_WAIT_S
                )
                msg = self._depth
            camera = self._camera(msg) if msg is not None else None
            urdf = rospy.get_param("robot_description", "")
            if camera is None or not urdf:
                rospy.logwarn_throttle(
                    10.0,
                    "executive: no arm cover predicted (no "
                    f"{'camera image and info' if camera is None else 'robot_description'} yet)",
                )
                return None
            try:
                self._occlusion = Occlusion(urdf, camera)
            except ValueError as e:
                rospy.logwarn_once(f"executive: no occlusion prediction: {e}")
                return None
        return self._occlusion.hidden(joints, spots, SPOT_RADIUS)

    def _camera(self, depth: Image) -> Optional[Camera]:
        """The depth image's camera: intrinsics from camera_info, pose from TF (the optical frame
        of the image in the world; config/world.yaml's when TF has none)."""
        if self._info is None or self._info.K[0] <= 0:
            return None
        if self._camera_pose is None:
            self._camera_pose = self._lookup_pose(depth.header.frame_id)
        K = np.array(self._info.K, dtype=float).reshape(3, 3)
        return Camera(K, self._camera_pose, depth.width, depth.height)

    def _lookup_pose(self, frame: str) -> np.ndarray:
        deadline = time.monotonic() + DEPTH_WAIT_S
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if self._tf.can_transform(WORLD_FRAME, frame, rospy.Time(0)):
                tr = self._tf.lookup_transform(WORLD_FRAME, frame, rospy.Time(0)).transform
                q, t = tr.rotation, tr.translation
                pose = np.eye(4)
                pose[:3, :3] = quat_to_matrix((q.x, q.y, q.z, q.w))
                pose[:3, 3] = (t.x, t.y, t.z)
                return pose
            time.sleep(0.02)
        rospy.logwarn(f"executive: no TF {WORLD_FRAME} -> {frame}; camera pose of world.yaml")
        return camera_from_world_yaml().T_world_optical

    def examine(self, blob: str) -> Tuple[Dict[str, float], float]:
        """perception/examine; the close view's shape -> similarity, and the held piece's yaw in the
        close view (srv/Examine.srv ``yaw``: mirrored footprint, rad about world z; NaN unknown)."""
        r = self.examine_srv(int(blob))
        if not r.success:
            raise CallError(f"perception/examine: {r.error}")
        return dict(zip(r.shapes, r.similarity)), float(r.yaw)


def save_image(msg: Image, path: Path) -> bool:
    """Write an rgb8 sensor_msgs/Image as PNG (numpy, no cv_bridge)."""
    if msg is None or msg.encoding not in ("rgb8", "bgr8"):
        return False
    img = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, 3)
    if msg.encoding == "rgb8":
        img = img[:, :, ::-1]
    return bool(cv2.imwrite(str(path), img))
