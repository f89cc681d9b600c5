"""The ``wam_driver`` node: the PyBullet world (:mod:`dual_arm_htn.sim.world`) behind the
interfaces of a real dual-arm cell.

It pretends to be the two WAMs' joint trajectory controllers, the picker's gripper controller and
the ceiling Kinect (:mod:`dual_arm_htn.ros.sim_controllers`), and it owns simulated time:
``/clock`` advances while the robot does something, and at the wall rate while a trajectory waits
for its start and an arm has no goal (its partner goal may still come; once both arms have theirs,
as fast as the physics goes). All simulation work runs in the node's main thread (PyBullet is not thread-safe):
action and service callbacks hand it work through a queue.

Interface (relative names): ``/clock`` (latched); ``joint_states`` (all 14 joints, picker first,
latched, published only when simulated time has advanced); actions
``picker/arm_controller/follow_joint_trajectory``, ``catcher/arm_controller/follow_joint_trajectory``
(control_msgs/FollowJointTrajectory), ``picker/gripper_controller/gripper_cmd``
(control_msgs/GripperCommand); latched ``kinect/rgb/image_raw`` (rgb8), ``kinect/depth/image_raw``
(32FC1, m), ``kinect/rgb/camera_info``, rendered after every reset and whenever the robot comes to
rest; simulation-only services ``sim/reset`` (which then calls ``driver/on_reset``'s services, e.g.
``perception/reset``, as the user who puts another puzzle on the table tells the robot) and
``sim/world_state`` (ground truth, for tests and metrics) and ``sim/perturb`` (someone moves, turns
or takes away a piece: :mod:`dual_arm_htn.sim.perturb`, for tests). The robot is the ``robot_description`` parameter. It publishes no TF:
robot_state_publisher does, from ``robot_description`` and ``joint_states``.

``/clock`` is 1 s plus the simulated seconds since start-up, so it never runs backwards across resets
(``sim/world_state`` reports the seconds since the last reset).

With a run to referee (``~referee/out``), the node also holds the run's referee
(:mod:`dual_arm_htn.ros.sim_referee`): the scene's pictures, the safety invariants checked on the
joint states it publishes, and the simulator's side of the run's record.
"""

from __future__ import annotations

import queue
import threading
import time
import traceback
from typing import Callable, Optional

import rosgraph
import rospy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_srvs.srv import Trigger

from dual_arm_htn.config import ARMS
from dual_arm_htn.ros import sim_conversions as conv
from dual_arm_htn.ros.calls import CallError, Service
from dual_arm_htn.ros.sim_controllers import controllers
from dual_arm_htn.ros.sim_driver_params import DriverParams
from dual_arm_htn.ros.sim_publishing import DirectPublisher, stop_hearing_own_clock
from dual_arm_htn.ros.sim_referee import RefereeParams, RefereeRos
from dual_arm_htn.sim import scenarios as scen
from dual_arm_htn.sim.gripper import GripperResult
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.perturb import perturb
from dual_arm_htn.sim.scenarios import ScenarioError
from dual_arm_htn.sim.trajectory import StampedStarts
from dual_arm_htn.sim.world import World
from dual_arm_htn.srv import (
    PerturbSim,
    PerturbSimResponse,
    ResetSim,
    ResetSimResponse,
    WorldState,
    WorldStateResponse,
)

CAMERA_FRAME = "kinect_rgb_optical_frame"
#: /clock at start-up (s): some ROS code treats time 0 as "not initialised".
CLOCK_START = 1.0
#: Wall seconds between the action servers' status messages.
STATUS_PERIOD = 0.2


class _Job:
    """A service's piece of simulation work handed to the main thread; the caller waits for it."""

    def __init__(self, fn: Callable[[], object], render: bool):
        self.fn = fn
        self.render = render
        self.done = threading.Event()
        self.result = None
        self.error: Optional[str] = None


class WamDriver:
    """The driver: owns the :class:`World`, simulated time and the ROS interface."""

    def __init__(self, params: DriverParams, referee: Optional[RefereeParams] = None):
        self.params = params
        sim_overrides = {k: v for k, v in params.sim.items() if k != "driver"}
        self.world = World(params.scenario, params.seed, urdf=params.urdf, **sim_overrides)
        self.clock_offset = CLOCK_START
        self._own_clock = stop_hearing_own_clock()
        self.inbox: "queue.Queue[Callable[[], None]]" = queue.Queue()
        # The small messages published while the robot moves go out synchronously, from this
        # thread: a queued publisher wakes a writer thread per message and subscriber, and every
        # wake-up takes the interpreter lock from the simulation (a sixth of its speed).
        t = params.send_timeout
        self.clock_pub = DirectPublisher("/clock", Clock, t, latch=True)
        self.js_pub = DirectPublisher("joint_states", JointState, t, latch=True)
        self.rgb_pub = rospy.Publisher("kinect/rgb/image_raw", Image, queue_size=1, latch=True)
        self.depth_pub = rospy.Publisher("kinect/depth/image_raw", Image, queue_size=1, latch=True)
        self.info_pub = rospy.Publisher(
            "kinect/rgb/camera_info", CameraInfo, queue_size=1, latch=True
        )
        self._last = {"clock": 0.0, "state": 0.0, "status": 0.0}
        self._clock_sent: Optional[rospy.Time] = None
        self._state_sent: Optional[rospy.Time] = None
        self._pace: Optional[tuple] = None  # (wall, sim) anchor while only waiting motions exist
        # The wall time at which the frame of the robot at rest is rendered, unless it moves first.
        self._frame_due: Optional[float] = None
        self._watched: Optional[list] = None  # [wall, sim, last wall] anchor of a paced motion
        self.starts = StampedStarts(self.params.sync_window)
        self.controllers = controllers(
            self.world, self.inbox.put, lambda: self.clock_offset, self.starts
        )
        self.services = [
            rospy.Service("sim/reset", ResetSim, self._on_reset),
            rospy.Service("sim/world_state", WorldState, self._on_world_state),
            rospy.Service("sim/perturb", PerturbSim, self._on_perturb),
        ]
        self._servers = [c.server for c in self.controllers.values()]
        self._steps = 0
        self._poll = int(self.world.params["control"]["cancel_check_every"])
        self.referee: Optional[RefereeRos] = None
        if referee is not None and referee.out is not None:
            self.referee = RefereeRos(
                referee, self.world, params.scenario, params.seed, self.inbox.put
            )

    # --- time and state ---------------------------------------------------------------------------
    def now(self) -> rospy.Time:
        """The current simulated time as a ROS time."""
        return rospy.Time.from_sec(self.clock_offset + self.world.sim_time)

    def _publish_clock(self) -> None:
        now = self.now()
        if now == self._clock_sent:
            return
        self._clock_sent = now
        self.clock_pub.publish(Clock(clock=now))
        if self._own_clock:
            rospy.rostime._set_rostime(now)  # what rospy's /clock callback would do

    def _publish_state(self) -> None:
        """Joint states, when simulated time has advanced since the last: the same stamp again
        would make robot_state_publisher repeat its TF and every TF listener warn."""
        stamp = self.now()
        if stamp == self._state_sent:
            return
        self._state_sent = stamp
        names, q, qd, effort = self.world.joint_state()
        self.js_pub.publish(conv.joint_state(names, q, qd, stamp, effort))
        if self.referee is not None:
            self.referee.sample(stamp.to_sec(), names, q, qd)

    def _publish_images(self) -> None:
        rgb, depth, k, _ = self.world.render_camera()
        stamp = self.now()
        h, w = depth.shape
        self.info_pub.publish(conv.camera_info(k, w, h, stamp, CAMERA_FRAME))
        self.depth_pub.publish(conv.depth_image(depth, stamp, CAMERA_FRAME))
        self.rgb_pub.publish(conv.rgb_image(rgb, stamp, CAMERA_FRAME))

    def _publish_status(self) -> None:
        for server in self._servers:
            server.publish_status()

    def _on_tick(self) -> None:
        """After a physics step: clock, joint states, feedback and status at bounded wall rates."""
        wall = time.monotonic()
        if self.params.realtime_factor > 0 and self.world.moving():
            wall = self._keep_pace(wall)
        last = self._last
        if wall - last["clock"] >= self.params.clock_period:
            last["clock"] = wall
            self._publish_clock()
        if wall - last["state"] >= self.params.state_period:
            last["state"] = wall
            self._publish_state()
            stamp = self.now()
            for arm in ARMS:
                self.controllers[arm].feedback(stamp)
        if wall - last["status"] >= STATUS_PERIOD:
            last["status"] = wall
            self._publish_status()

    def _keep_pace(self, wall: float) -> float:
        """Hold a motion's simulated time to ``driver/realtime_factor`` times the wall clock (a
        robot to be watched, e.g. in RViz); a tick after a pause starts a new anchor. Returns the
        wall time after the wait."""
        sim = self.world.sim_time
        if self._watched is None or wall - self._watched[2] > 0.1:
            self._watched = [wall, sim, wall]
        ahead = (sim - self._watched[1]) / self.params.realtime_factor - (wall - self._watched[0])
        if ahead > 0:
            time.sleep(ahead)
            wall = time.monotonic()
        self._watched[2] = wall
        return wall

    def _at_rest(self, render: bool = True, defer: bool = False) -> None:
        """The robot has come to rest (or a service changed the world): the final clock and
        state, a new Kinect frame.

        :param defer: render the frame only once the robot has stayed at rest for
            ``driver/frame_delay`` wall seconds: a client that sends its next goal at once (most
            rests between the segments of a plan) never looks at that frame, and the render is
            the dearest part of a rest. Simulated time stands still meanwhile, so the frame is
            the same; a reader waits for a frame stamped at or after its request (perception).
        """
        self._publish_clock()
        self._publish_state()
        if not render:
            return
        if defer:
            self._frame_due = time.monotonic() + self.params.frame_delay
        else:
            self._render_frame()

    def _render_frame(self) -> None:
        self._frame_due = None
        self._publish_images()

    # --- the main loop ----------------------------------------------------------------------------
    def spin(self) -> None:
        """Run the world while something goes on, the queued work as it comes; between, wait."""
        self._at_rest()  # the first clock, joint states and frame (latched)
        if self.referee is not None:
            self.referee.start()
        period = 1.0 / self.params.idle_rate
        while not rospy.is_shutdown():
            if self.world.busy():
                self._frame_due = None  # it moves again: that rest's frame is never rendered
                self._step()
                continue
            due = self._frame_due
            wait = period if due is None else max(0.0, due - time.monotonic())
            try:
                work = self.inbox.get(timeout=wait)
            except queue.Empty:
                if due is not None:
                    self._render_frame()
                else:
                    self._publish_status()
                continue
            self._do(work)

    def _do(self, work: Callable[[], None]) -> None:
        try:
            work()
        except Exception:  # the node must stay up: a goal or job that breaks is logged
            rospy.logerr("wam_driver: %s", traceback.format_exc())

    def _step(self) -> None:
        """One physics step of the goals under way, the queued work polled between steps."""
        world = self.world
        self._steps += 1
        # While an arm has no goal, one with the stamp of a waiting (or just started) goal may
        # still be on its way; once every arm has its goal, none is: time runs at full speed.
        partner_may_come = len(world.motions) < len(ARMS)
        if partner_may_come and (not world.moving() or world.sim_time < self.starts.sync_until):
            # Only motions that wait for their start, or the first moments of a stamped start (a
            # second goal with the same stamp may still be on its way): simulated time flows at
            # the wall rate.
            wall = time.monotonic()
            if self._pace is None:
                self._pace = (wall, world.sim_time)
            due = self._pace[0] + (world.sim_time + world.dt - self._pace[1])
            if due > wall:
                try:
                    self._do(self.inbox.get(timeout=due - wall))
                    return  # look again: the work may have started, moved or cancelled a goal
                except queue.Empty:
                    pass
        else:
            self._pace = None
            if self._steps % self._poll == 0:
                self._drain()
                if not world.busy():
                    return self._at_rest(defer=True)
        ended = world.tick()
        self._on_tick()
        if ended:
            # The clock and the state at the end go out before the results: a client that reads
            # them after a result has the end, not a state of the motion.
            self._publish_clock()
            self._publish_state()
            for end in ended:
                if isinstance(end, GripperResult):
                    self.controllers["gripper"].ended(end)
                else:
                    if self.referee is not None:
                        self.referee.motion_ended(end)
                    self.controllers[end.arm].ended(end)
        if not world.busy():
            self._pace = None
            self._at_rest(defer=True)

    def _drain(self) -> None:
        while True:
            try:
                work = self.inbox.get_nowait()
            except queue.Empty:
                return
            self._do(work)

    def _run(self, fn: Callable[[], object], render: bool = True) -> _Job:
        """Hand ``fn`` to the main thread and wait (wall-clock timeout).

        :param render: publish a new Kinect frame afterwards (the robot or the scene changed).
        """
        job = _Job(fn, render)

        def work():
            try:
                job.result = job.fn()
            except (SimError, ScenarioError) as e:
                job.error = str(e)
            except Exception as e:  # the node must stay up: report the failure to the caller
                rospy.logerr("simulation job failed: %s", traceback.format_exc())
                job.error = f"internal simulation error: {type(e).__name__}: {e}"
            finally:
                try:
                    if not self.world.busy():
                        self._at_rest(job.render)
                finally:
                    job.done.set()

        self.inbox.put(work)
        if not job.done.wait(self.params.service_timeout):
            job.error = (
                f"the simulation did not answer within {self.params.service_timeout:.0f} s (busy)"
            )
        return job

    # --- service callbacks (ROS threads) ---------------------------------------------------------
    def _on_reset(self, req) -> ResetSimResponse:
        def work():
            before = self.world.sim_time
            for arm in ARMS:
                out = self.world.cancel(arm, "the simulation was reset")
                if out is not None:
                    self.controllers[arm].ended(out)
            self.controllers["gripper"].abandon("the simulation was reset")
            ids = self.world.reset(req.scenario or self.params.scenario, int(req.seed))
            self.starts.clear()  # the world's time starts again
            # The reset moved the robot: its new state needs a new stamp (a listener ignores a
            # transform whose stamp it has seen), so the reset takes one physics step of time.
            self.clock_offset += before + self.world.dt
            # The simulator plays the user who says which puzzle the robot faces now.
            rospy.set_param("kit", scen.kit_text(self.world.layout))
            return ids

        job = self._run(work)
        if job.error is not None:
            return ResetSimResponse(success=False, error=job.error, pieces=[])
        told = self._tell_reset()
        if told:
            return ResetSimResponse(success=False, error=told, pieces=list(job.result))
        return ResetSimResponse(success=True, error="", pieces=list(job.result))

    def _tell_reset(self) -> str:
        """Call the ``driver/on_reset`` services that are advertised (the new puzzle is on the
        table): "" when every one answered, else what failed (the world is reset either way)."""
        master = rosgraph.Master(rospy.get_name())
        failed = []
        for name in self.params.on_reset:
            resolved = rospy.resolve_name(name)
            try:
                master.lookupService(resolved)
            except (rosgraph.MasterError, OSError):
                continue  # nobody offers it: nobody to tell
            try:
                answer = Service(resolved, Trigger, self.params.service_call_timeout)()
                if not answer.success:
                    failed.append(f"{resolved}: {answer.message}")
            except CallError as e:
                failed.append(str(e))
        if failed:
            return "the world was reset, but " + "; ".join(failed)
        return ""

    def _on_perturb(self, req) -> PerturbSimResponse:
        """Someone changes the world behind the robot's back (between two physics steps, also
        while an arm moves: the next frame at rest shows it)."""
        job = self._run(
            lambda: perturb(self.world, req.piece, req.action, req.dx, req.dy, req.dyaw)
        )
        if job.error is not None:
            return PerturbSimResponse(success=False, error=job.error, done="")
        rospy.loginfo("wam_driver: sim/perturb: %s", job.result)
        return PerturbSimResponse(success=True, error="", done=job.result)

    def _on_world_state(self, _req) -> WorldStateResponse:
        job = self._run(self.world.world_state, render=False)
        if job.error is not None:
            return WorldStateResponse(success=False, error=job.error)
        return conv.world_state_response(job.result)

    def close(self) -> None:
        """The node ends: the referee's record if it is not written yet, then the world."""
        try:
            if self.referee is not None:
                self.referee.close()
        finally:
            self.world.close()


def main() -> None:
    """Entry point of ``scripts/wam_driver``."""
    rospy.init_node("wam_driver")
    try:
        params = DriverParams()
        driver = WamDriver(params, RefereeParams())
    except (SimError, ScenarioError) as e:
        rospy.logfatal("wam_driver: %s", e)
        raise SystemExit(1) from None
    rospy.loginfo(
        "wam_driver: scenario %s (seed %d), %d pieces",
        driver.world.scenario_name,
        params.seed,
        len(driver.world.pieces),
    )
    try:
        driver.spin()
    finally:
        driver.close()
