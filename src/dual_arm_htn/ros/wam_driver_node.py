"""The ``wam_driver`` node: the PyBullet world (:mod:`dual_arm_htn.sim.world`) behind ROS.

It pretends to be the two WAMs' joint-level drivers, the picker's gripper and the ceiling Kinect, and
it owns simulated time: ``/clock`` advances only while the robot does something (a trajectory, the
gripper, a dwell). All simulation work runs in the node's main thread (PyBullet is not thread-safe):
action and service callbacks hand a job to it and wait, with a wall-clock timeout.

Interface (relative names): ``/clock``; ``picker/joint_states``, ``catcher/joint_states``; TF (the
arms' links from PyBullet, the fixed frames on ``/tf_static``, ``piece_<id>``); action
``execute_trajectory``; services ``picker/gripper``, ``sim/reset``, ``sim/world_state``, ``sim/dwell``;
latched ``kinect/rgb/image_raw`` (rgb8), ``kinect/depth/image_raw`` (32FC1, m),
``kinect/rgb/camera_info``, rendered after every reset, trajectory, gripper command and dwell.

``/clock`` is 1 s plus the simulated seconds since start-up, so it never runs backwards across resets
(``sim/world_state`` reports the seconds since the last reset).
"""

from __future__ import annotations

import math
import queue
import threading
import time
import traceback
import warnings
import weakref
from typing import Callable, Dict, Optional

import actionlib
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock
from rospy.impl import simtime
from sensor_msgs.msg import CameraInfo, Image, JointState
from tf2_msgs.msg import TFMessage

from dual_arm_htn.config import ARMS
from dual_arm_htn.msg import (
    ExecuteTrajectoryAction,
    ExecuteTrajectoryFeedback,
    ExecuteTrajectoryResult,
    PieceState,
)
from dual_arm_htn.ros import sim_conversions as conv
from dual_arm_htn.sim.params import SimError, load_sim_params
from dual_arm_htn.sim.scenarios import ScenarioError
from dual_arm_htn.sim.world import World
from dual_arm_htn.srv import (
    Dwell,
    DwellResponse,
    Gripper,
    GripperResponse,
    ResetSim,
    ResetSimResponse,
    WorldState,
    WorldStateResponse,
)
from dual_arm_htn.transforms import matrix_to_quat, transform

CAMERA_FRAME = "kinect_rgb_optical_frame"
#: /clock at start-up (s): some ROS code treats time 0 as "not initialised".
CLOCK_START = 1.0


class _DirectPublisher:
    """A rospy publisher that writes in the caller's thread (``queue_size=None``; rospy's warning
    that this is deliberate is silenced): a queued publisher wakes a writer thread per message and
    subscriber, and every wake-up takes the interpreter lock from the simulation.

    A subscriber that stopped reading (a process paused, ``rostopic echo`` into a full pipe) would
    block this thread once its socket buffer is full: each connection's socket gets a send
    timeout, after which rospy drops that connection and the subscriber may connect again.
    """

    def __init__(self, topic: str, msg_type, send_timeout: float):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntaxWarning)
            self._pub = rospy.Publisher(topic, msg_type, queue_size=None)
        self._timeout = send_timeout
        self._guarded: "weakref.WeakSet" = weakref.WeakSet()

    def publish(self, msg) -> None:
        for conn in self._pub.impl.connections:
            if conn not in self._guarded:
                sock = getattr(conn, "socket", None)
                if sock is not None:
                    sock.settimeout(self._timeout)
                    self._guarded.add(conn)
        self._pub.publish(msg)


def _stop_hearing_own_clock() -> bool:
    """The driver is the /clock source: with ``/use_sim_time`` rospy also subscribes it to its own
    /clock, so that every message it publishes comes back over TCP and wakes a receiving thread
    (which takes the interpreter lock from the simulation). Drop that subscription; the driver
    sets rospy's time itself when it publishes (True). False: no sim time, nothing to do."""
    sub = getattr(simtime, "_clock_sub", None)
    if sub is None:
        return False
    sub.unregister()
    simtime._clock_sub = None
    return True


class DriverParams:
    """The node's parameters, read once and checked (``config/sim.yaml`` loaded into ``~``)."""

    def __init__(self):
        defaults = load_sim_params()
        self.sim: Dict[str, dict] = {}
        for section, values in defaults.items():
            given = rospy.get_param(f"~{section}", {})
            if not isinstance(given, dict):
                raise SimError(f"parameter ~{section} must be a mapping")
            unknown = sorted(set(given) - set(values))
            if unknown:
                raise SimError(f"unknown parameters ~{section}/{unknown}; known: {sorted(values)}")
            self.sim[section] = dict(values, **given)
        d = self.sim["driver"]
        self.scenario = str(rospy.get_param("~scenario", d["scenario"]))
        self.seed = int(rospy.get_param("~seed", d["seed"]))
        self.clock_period = float(d["clock_period"])
        self.state_period = float(d["state_period"])
        self.idle_rate = float(d["idle_rate"])
        self.service_timeout = float(d["service_timeout"])
        self.send_timeout = float(d["send_timeout"])
        for name in (
            "clock_period",
            "state_period",
            "idle_rate",
            "service_timeout",
            "send_timeout",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise SimError(f"~driver/{name} must be > 0, got {v}")


class _Job:
    """A piece of simulation work handed to the main thread."""

    def __init__(self, fn: Callable[[], object]):
        self.fn = fn
        self.done = threading.Event()
        self.result = None
        self.error: Optional[str] = None


class WamDriver:
    """The driver: owns the :class:`World` and the ROS interface."""

    def __init__(self, params: DriverParams):
        self.params = params
        sim_overrides = {k: v for k, v in params.sim.items() if k != "driver"}
        self.world = World(params.scenario, params.seed, **sim_overrides)
        self.clock_offset = CLOCK_START
        self._own_clock = _stop_hearing_own_clock()
        self.jobs: "queue.Queue[_Job]" = queue.Queue()
        # The small messages published while the robot moves go out synchronously, from this
        # thread: a queued publisher wakes a writer thread per message and subscriber, and every
        # wake-up takes the interpreter lock from the simulation (a sixth of its speed).
        t = params.send_timeout
        self.clock_pub = _DirectPublisher("/clock", Clock, t)
        self.js_pub = {a: _DirectPublisher(f"{a}/joint_states", JointState, t) for a in ARMS}
        self.tf_pub = _DirectPublisher("/tf", TFMessage, t)
        self.rgb_pub = rospy.Publisher("kinect/rgb/image_raw", Image, queue_size=1, latch=True)
        self.depth_pub = rospy.Publisher("kinect/depth/image_raw", Image, queue_size=1, latch=True)
        self.info_pub = rospy.Publisher(
            "kinect/rgb/camera_info", CameraInfo, queue_size=1, latch=True
        )
        self.tf_static = tf2_ros.StaticTransformBroadcaster()
        self._joints = self.world.joint_links()
        self._origins = self._joint_origins()
        self._last_clock = 0.0
        self._last_state = 0.0
        self._publish_static()
        self.action = actionlib.SimpleActionServer(
            "execute_trajectory",
            ExecuteTrajectoryAction,
            execute_cb=self._on_execute,
            auto_start=False,
        )
        self.services = [
            rospy.Service("picker/gripper", Gripper, self._on_gripper),
            rospy.Service("sim/reset", ResetSim, self._on_reset),
            rospy.Service("sim/world_state", WorldState, self._on_world_state),
            rospy.Service("sim/dwell", Dwell, self._on_dwell),
        ]
        self.action.start()

    # --- time and state ---------------------------------------------------------------------------
    def now(self) -> rospy.Time:
        """The current simulated time as a ROS time."""
        return rospy.Time.from_sec(self.clock_offset + self.world.sim_time)

    def _publish_clock(self) -> None:
        now = self.now()
        self.clock_pub.publish(Clock(clock=now))
        if self._own_clock:
            rospy.rostime._set_rostime(now)  # what rospy's /clock callback would do

    def _publish_state(self) -> None:
        stamp = self.now()
        moving = []
        for a in ARMS:
            q, qd = self.world.joint_positions(a), self.world.joint_velocities(a)
            self.js_pub[a].publish(conv.joint_state(self.world.arm_joints[a], q, qd, stamp))
            moving += list(zip(self.world.arm_joints[a], q))
        # A revolute joint's child frame is its fixed origin turned by q about z: compose the cached
        # origin with q instead of asking PyBullet for every link (this runs at a wall rate while
        # the robot moves and would otherwise cost a noticeable share of the simulation's speed).
        msgs = []
        for name, q in moving:
            parent, child, xyz, quat = self._origins[name]
            t = TransformStamped()
            t.header.stamp = stamp
            t.header.frame_id = parent
            t.child_frame_id = child
            t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
            r = t.transform.rotation
            r.x, r.y, r.z, r.w = _quat_mul_z(quat, q)
            msgs.append(t)
        for pid, piece in self.world.pieces.items():
            if not piece.inserted:
                pos, quat = self.world.piece_pose(pid)
                msgs.append(
                    conv.transform_msg(transform(pos, quat), "world", f"piece_{pid}", stamp)
                )
        self.tf_pub.publish(TFMessage(transforms=msgs))

    def _joint_origins(self):
        """joint name -> (parent, child, origin xyz, origin quaternion) of the revolute joints, from
        PyBullet's link poses at the current configuration with its joint angle taken out."""
        poses = self.world.link_poses()
        q = {
            n: v
            for a in ARMS
            for n, v in zip(self.world.arm_joints[a], self.world.joint_positions(a))
        }
        out = {}
        for name, parent, child, moves in self._joints:
            if not moves:
                continue
            rel = np.linalg.inv(poses[parent]) @ poses[child]
            c, s = math.cos(-q[name]), math.sin(-q[name])
            rel[:3, :3] = rel[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            quat = matrix_to_quat(rel[:3, :3])
            out[name] = (
                parent,
                child,
                tuple(float(v) for v in rel[:3, 3]),
                tuple(float(v) for v in quat),
            )
        return out

    def _publish_static(self) -> None:
        poses = self.world.link_poses()
        stamp = self.now()
        msgs = [
            conv.transform_msg(np.linalg.inv(poses[parent]) @ poses[child], parent, child, stamp)
            for _, parent, child, moves in self._joints
            if not moves
        ]
        self.tf_static.sendTransform(msgs)

    def _publish_images(self) -> None:
        rgb, depth, k, _ = self.world.render_camera()
        stamp = self.now()
        h, w = depth.shape
        self.info_pub.publish(conv.camera_info(k, w, h, stamp, CAMERA_FRAME))
        self.depth_pub.publish(conv.depth_image(depth, stamp, CAMERA_FRAME))
        self.rgb_pub.publish(conv.rgb_image(rgb, stamp, CAMERA_FRAME))

    def _on_tick(self, _sim_time: float) -> None:
        """Called by the world after every physics step: publish at bounded wall rates."""
        wall = time.monotonic()
        if wall - self._last_clock >= self.params.clock_period:
            self._last_clock = wall
            self._publish_clock()
        if wall - self._last_state >= self.params.state_period:
            self._last_state = wall
            self._publish_state()
            if self.action.is_active():
                self.action.publish_feedback(
                    ExecuteTrajectoryFeedback(time_from_start=self._exec_t())
                )

    def _exec_t(self) -> float:
        return self.world.sim_time - getattr(self, "_exec_start", self.world.sim_time)

    # --- the main loop ----------------------------------------------------------------------------
    def spin(self) -> None:
        """Run simulation jobs as they come; publish clock and state at ``idle_rate`` in between."""
        self._publish_images()
        period = 1.0 / self.params.idle_rate
        while not rospy.is_shutdown():
            try:
                job = self.jobs.get(timeout=period)
            except queue.Empty:
                self._publish_clock()
                self._publish_state()
                # actionlib publishes the goal status on a sim-time rate, which stands still while
                # the robot is idle: without this, clients would never see the server.
                self.action.action_server.publish_status()
                continue
            try:
                job.result = job.fn()
            except (SimError, ScenarioError) as e:
                job.error = str(e)
            except Exception as e:  # the node must stay up: report the failure to the caller
                rospy.logerr("simulation job failed: %s", traceback.format_exc())
                job.error = f"internal simulation error: {type(e).__name__}: {e}"
            finally:
                try:
                    self._publish_clock()
                    self._publish_state()
                    if job.render:
                        self._publish_images()
                finally:
                    job.done.set()

    def _run(self, fn: Callable[[], object], render: bool = True) -> _Job:
        """Hand ``fn`` to the main thread and wait (wall-clock timeout).

        :param render: publish a new Kinect frame afterwards (the robot or the scene changed).
        """
        job = _Job(fn)
        job.render = render
        self.jobs.put(job)
        if not job.done.wait(self.params.service_timeout):
            job.error = (
                f"the simulation did not answer within {self.params.service_timeout:.0f} s (busy)"
            )
        return job

    # --- callbacks (ROS threads) ------------------------------------------------------------------
    def _on_execute(self, goal) -> None:
        traj = goal.trajectory
        points = [
            (
                p.time_from_start.to_sec(),
                list(p.positions),
                list(p.velocities) if p.velocities else None,
            )
            for p in traj.points
        ]

        def work():
            self._exec_start = self.world.sim_time
            wall, cpu, cpu_all = time.perf_counter(), time.thread_time(), time.process_time()
            out = self.world.execute(
                list(traj.joint_names),
                points,
                on_tick=self._on_tick,
                should_stop=self.action.is_preempt_requested,
            )
            wall = time.perf_counter() - wall
            cpu, cpu_all = time.thread_time() - cpu, time.process_time() - cpu_all
            rospy.loginfo(
                "execute_trajectory: %s, %.2f sim s in %.2f wall s (x%.1f; CPU %.2f s in this thread,"
                " %.2f s in the node)%s",
                "done" if out[0] else "failed",
                out[2],
                wall,
                out[2] / max(wall, 1e-9),
                cpu,
                cpu_all,
                "" if out[0] else ": " + out[1],
            )
            return out

        job = self._run(work)
        if job.error is not None:
            res = ExecuteTrajectoryResult(success=False, error=job.error, duration=0.0)
            self.action.set_aborted(res, job.error)
            return
        ok, error, duration = job.result
        res = ExecuteTrajectoryResult(success=ok, error=error, duration=duration)
        if ok:
            self.action.set_succeeded(res)
        elif error == "cancelled":
            self.action.set_preempted(res, error)
        else:
            self.action.set_aborted(res, error)

    def _on_gripper(self, req) -> GripperResponse:
        job = self._run(lambda: self.world.gripper(req.command, on_tick=self._on_tick))
        if job.error is not None:
            return GripperResponse(success=False, error=job.error, held=self.world.held)
        r = job.result
        return GripperResponse(
            success=r.success,
            error=r.error,
            held=r.held,
            inserted=r.inserted,
            mistake=r.mistake,
            duration=r.duration,
        )

    def _on_reset(self, req) -> ResetSimResponse:
        def work():
            before = self.world.sim_time
            ids = self.world.reset(req.scenario or self.params.scenario, int(req.seed))
            self.clock_offset += before
            return ids

        job = self._run(work)
        if job.error is not None:
            return ResetSimResponse(success=False, error=job.error, pieces=[])
        return ResetSimResponse(success=True, error="", pieces=list(job.result))

    def _on_dwell(self, req) -> DwellResponse:
        job = self._run(lambda: self.world.dwell(float(req.seconds), on_tick=self._on_tick))
        if job.error is not None:
            return DwellResponse(success=False, error=job.error)
        return DwellResponse(success=True, error="")

    def _on_world_state(self, _req) -> WorldStateResponse:
        job = self._run(self.world.world_state, render=False)
        if job.error is not None:
            return WorldStateResponse(success=False, error=job.error)
        st = job.result
        pieces = [
            PieceState(
                id=p["id"],
                shape=p["shape"],
                colour=p["colour"],
                pose=conv.pose_msg(p["position"], p["quaternion"]),
                inserted=p["inserted"],
                held=p["held"],
            )
            for p in st["pieces"]
        ]
        return WorldStateResponse(
            success=True,
            error="",
            pieces=pieces,
            held=st["held"],
            inserted=st["inserted"],
            mistakes=st["mistakes"],
            sim_time=st["sim_time"],
            scenario=st["scenario"],
        )


def _quat_mul_z(q, angle: float):
    """Quaternion (x, y, z, w) ``q`` times a rotation by ``angle`` about z."""
    x, y, z, w = q
    s, c = math.sin(angle / 2), math.cos(angle / 2)
    return (x * c + y * s, y * c - x * s, z * c + w * s, w * c - z * s)


def main() -> None:
    """Entry point of ``scripts/wam_driver``."""
    rospy.init_node("wam_driver")
    try:
        params = DriverParams()
        driver = WamDriver(params)
    except (SimError, ScenarioError) as e:
        rospy.logfatal("wam_driver: %s", e)
        raise SystemExit(1) from None
    rospy.loginfo(
        "wam_driver: scenario %s (seed %d), %d pieces",
        driver.world.scenario_name,
        params.seed,
        len(driver.world.pieces),
    )
    driver.spin()
