"""The ``executive`` node: runs :class:`dual_arm_htn.executive.runner.Executive` over ROS.

Params (private, read and checked once by :func:`read_params`): ``strategy``, ``scenario``,
``seed``, ``out`` (folder for metrics.json, plan.txt, perception.png, scene_before.png,
scene_after.png) from the launch args, and ``timeouts`` (wall seconds) from config/executive.yaml,
the one place of their values.
Publishes ``htn/progress`` (dual_arm_htn/Progress); prints one ``[progress]`` line per event and the
metrics JSON as its last line; exits when the run is over (the launch file marks it required, so the
whole system stops with it).
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Dict, List, Tuple

import cv2
import numpy as np
import rospy
from actionlib import SimpleActionClient
from actionlib_msgs.msg import GoalStatus
from sensor_msgs.msg import Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.executive.robot import GripperOutcome
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.htn import HtnConfig, Planner, realise
from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.htn.registry import STRATEGIES
from dual_arm_htn.msg import ExecuteTrajectoryAction, ExecuteTrajectoryGoal, Progress
from dual_arm_htn.perception.book import Observation
from dual_arm_htn.ros.calls import CallError, Service, wait_until
from dual_arm_htn.ros.geometry_client import RosGeometry
from dual_arm_htn.sim import scenarios
from dual_arm_htn.srv import Dwell, Examine, Gripper, Observe, WorldState

#: The node's timeouts (config/executive.yaml ``timeouts``, wall seconds), every one required.
TIMEOUT_KEYS = ("startup", "gripper", "perception", "trajectory_base", "trajectory_factor")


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


class RosRobot:
    """The wam_driver: joint states, the execute_trajectory action, the gripper and dwell services."""

    def __init__(self, timeouts: Dict[str, float]):
        self.timeouts = timeouts
        self._joints: Dict[str, Tuple[float, ...]] = {}
        self._lock = threading.Lock()
        self._subs = [
            rospy.Subscriber(f"{arm}/joint_states", JointState, self._on_joints, arm, queue_size=2)
            for arm in ARMS
        ]
        self.action = SimpleActionClient("execute_trajectory", ExecuteTrajectoryAction)
        self.gripper_srv = Service("picker/gripper", Gripper, timeouts["gripper"])
        self.dwell_srv = Service("sim/dwell", Dwell, timeouts["gripper"])

    def _on_joints(self, msg: JointState, arm: str) -> None:
        order = [f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1)]
        try:
            idx = [msg.name.index(n) for n in order]
        except ValueError:
            return
        with self._lock:
            self._joints[arm] = tuple(msg.position[i] for i in idx)

    def wait_ready(self, timeout: float) -> None:
        """Wait for the driver's joint states, action server and services (wall seconds)."""
        if not wait_until(lambda: len(self._joints) == len(ARMS), timeout):
            raise CallError("wam_driver: no picker/catcher joint_states")
        # wait_for_server counts sim time; poll with a wall deadline instead.
        if not wait_until(lambda: self.action.wait_for_server(rospy.Duration(0.01)), timeout):
            raise CallError("wam_driver: action execute_trajectory not available")
        self.gripper_srv.wait(timeout)
        self.dwell_srv.wait(timeout)

    def joints(self) -> Dict[str, Tuple[float, ...]]:
        """The latest joint states of both arms."""
        with self._lock:
            return dict(self._joints)

    def execute(self, trajectory: Trajectory):
        """Run a trajectory; (success, error, simulated seconds)."""
        goal = ExecuteTrajectoryGoal(trajectory=trajectory_msg(trajectory))
        self.action.send_goal(goal)
        limit = (
            self.timeouts["trajectory_base"]
            + self.timeouts["trajectory_factor"] * trajectory.duration
        )
        done = wait_until(
            lambda: self.action.get_state() not in (GoalStatus.PENDING, GoalStatus.ACTIVE), limit
        )
        if not done:
            self.action.cancel_goal()
            return False, f"execute_trajectory: no result within {limit:.0f} s", 0.0
        # The terminal status can arrive before the result message: wait for the result too.
        wait_until(lambda: self.action.get_result() is not None, 2.0)
        res = self.action.get_result()
        if res is None:
            return (
                False,
                (
                    f"execute_trajectory: goal ended ({GoalStatus.to_string(self.action.get_state())}) "
                    "without a result"
                ),
                0.0,
            )
        self._wait_joints_after()
        return bool(res.success), res.error, float(res.duration)

    def _wait_joints_after(self) -> None:
        # The driver publishes joint states when an action ends; give the subscriber a moment to
        # receive the final state so that the next plan starts from where the arm really is.
        before = self.joints()
        wait_until(lambda: self.joints() != before, 0.05)

    def gripper(self, command: str) -> GripperOutcome:
        """picker/gripper."""
        try:
            r = self.gripper_srv(command)
        except CallError as e:
            return GripperOutcome(False, str(e))
        return GripperOutcome(r.success, r.error, r.held, r.inserted, r.mistake, r.duration)

    def dwell(self, seconds: float):
        """sim/dwell."""
        try:
            r = self.dwell_srv(seconds)
        except CallError as e:
            return False, str(e)
        return r.success, r.error


class RosPerception:
    """perception/observe and perception/examine."""

    def __init__(self, timeouts: Dict[str, float]):
        self.observe_srv = Service("perception/observe", Observe, timeouts["perception"])
        self.examine_srv = Service("perception/examine", Examine, timeouts["perception"])
        self.last_image = None
        self._sub = rospy.Subscriber("perception/debug_image", Image, self._on_debug, queue_size=1)

    def _on_debug(self, msg: Image) -> None:
        self.last_image = msg

    def wait_ready(self, timeout: float) -> None:
        """Wait for both services."""
        self.observe_srv.wait(timeout)
        self.examine_srv.wait(timeout)

    def observe(self) -> Observation:
        """perception/observe; :raises CallError: when it fails."""
        r = self.observe_srv()
        if not r.success:
            raise CallError(f"perception/observe: {r.error}")
        n, m = len(r.S.rows), len(r.S.cols)
        S = np.array(r.S.data, dtype=float).reshape(n, m) if n and m else np.zeros((n, m))
        return Observation(list(r.blobs), list(r.S.rows), list(r.S.cols), S, r.stamp)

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


def save_scene(path: Path, joints: Dict[str, Tuple[float, ...]], scenario: str, seed: int) -> bool:
    """An oblique picture of the ground truth (sim/world_state) rendered in a local PyBullet world."""
    # The simulator's renderer is needed only here (a simulation's pictures): imported when used.
    from dual_arm_htn.sim import snapshot
    from dual_arm_htn.sim.world import World

    try:
        ws = Service("sim/world_state", WorldState, 10.0)()
    except CallError as e:
        rospy.logwarn(f"executive: no scene picture: {e}")
        return False
    world = World(scenario, seed)
    try:
        pieces = [
            (
                p.id,
                (p.pose.position.x, p.pose.position.y, p.pose.position.z),
                (
                    p.pose.orientation.x,
                    p.pose.orientation.y,
                    p.pose.orientation.z,
                    p.pose.orientation.w,
                ),
                p.inserted,
            )
            for p in ws.pieces
        ]
        snapshot.mirror(world, joints, pieces)
        snapshot.save_png(path, snapshot.render_scene(world))
    finally:
        world.close()
    return True


class ParamError(ValueError):
    """A parameter of the node is missing or invalid (the message names it)."""


def read_params() -> dict:
    """Every parameter of the node, read once and checked (config/executive.yaml, the launch args).

    :raises ParamError: a missing or invalid parameter, named.
    """

    def get(name: str):
        if not rospy.has_param(f"~{name}"):
            raise ParamError(f"missing parameter ~{name}")
        return rospy.get_param(f"~{name}")

    p = {"strategy": str(get("strategy")).strip().upper(), "scenario": str(get("scenario"))}
    if p["strategy"] not in STRATEGIES:
        raise ParamError(f"~strategy must be one of {', '.join(STRATEGIES)}, not {p['strategy']!r}")
    try:
        p["seed"] = int(get("seed"))
    except (TypeError, ValueError):
        raise ParamError(f"~seed must be an integer, not {get('seed')!r}") from None
    p["out"] = Path(str(get("out")))
    given = get("timeouts")
    if not isinstance(given, dict):
        raise ParamError("~timeouts must be a mapping")
    timeouts = {}
    for k in TIMEOUT_KEYS:
        if k not in given:
            raise ParamError(f"missing parameter ~timeouts/{k}")
        try:
            timeouts[k] = float(given[k])
        except (TypeError, ValueError):
            raise ParamError(f"~timeouts/{k} must be a number, not {given[k]!r}") from None
        if not timeouts[k] > 0:
            raise ParamError(f"~timeouts/{k} must be > 0, not {timeouts[k]}")
    unknown = sorted(set(given) - set(TIMEOUT_KEYS))
    if unknown:
        raise ParamError(f"unknown parameters ~timeouts/{unknown}; known: {list(TIMEOUT_KEYS)}")
    p["timeouts"] = timeouts
    return p


def observers() -> List[RunObserver]:
    """The run's observers (each hears every event of the run; see executive/observer.py)."""
    return []


def main() -> int:
    """Parse params, run one strategy, write the metrics; exit status 0 when solved."""
    rospy.init_node("executive")
    try:
        params = read_params()
    except ParamError as e:
        rospy.logfatal(f"executive: {e}")
        return 2
    strategy, scenario, seed = params["strategy"], params["scenario"], params["seed"]
    out, timeouts = params["out"], params["timeouts"]
    out.mkdir(parents=True, exist_ok=True)

    pub = rospy.Publisher("htn/progress", Progress, queue_size=20, latch=True)

    shown = []

    def progress(phase: str, piece: str, message: str, m: Metrics) -> None:
        if phase == "plan" and not shown:
            # The annotated ceiling view of the first observation (every piece on the table).
            shown.append(save_image(perception.last_image, out / "perception.png"))
        line = (
            f"[progress] {phase:8s} inserted {m.inserted}/{m.pieces} replans {m.replans} "
            f"mistakes {m.mistakes} plan {m.plan_s:.2f} s exec {m.exec_s:.1f} s | {message}"
        )
        print(line, flush=True)
        pub.publish(
            Progress(
                phase=phase,
                piece=piece,
                message=message,
                inserted=m.inserted,
                pieces=m.pieces,
                replans=m.replans if m.replans is not None else -1,
                mistakes=m.mistakes,
                plan_s=m.plan_s,
                exec_s=m.exec_s,
            )
        )

    robot = RosRobot(timeouts)
    perception = RosPerception(timeouts)
    try:
        robot.wait_ready(timeouts["startup"])
        perception.wait_ready(timeouts["startup"])
        geometry = RosGeometry()
        planner = Planner(HtnConfig.load(), geometry)
    except (CallError, RuntimeError) as e:
        rospy.logfatal(f"executive: start-up failed: {e}")
        return 3
    save_scene(out / "scene_before.png", robot.joints(), scenario, seed)
    # The kit in play (which shapes this puzzle has), as a user would tell the robot: not where the
    # pieces are, nor which is which.
    in_play = sorted({p.shape for p in scenarios.load(scenario, seed).pieces})
    ex = Executive(robot, perception, planner, realise, progress, observers=observers())
    try:
        result = ex.run(scenario, strategy, seed, in_play)
    except CallError as e:
        rospy.logfatal(f"executive: {e}")
        return 4
    if not shown:
        save_image(perception.last_image, out / "perception.png")
    save_scene(out / "scene_after.png", robot.joints(), scenario, seed)
    (out / "plan.txt").write_text(
        "\n\n".join(
            f"=== plan {i + 1} ===\n{p}\n\n{t}"
            for i, (p, t) in enumerate(zip(result.plans, result.trees))
        )
        + "\n"
    )
    metrics = result.metrics.as_dict()
    (out / "metrics.json").write_text(json.dumps(metrics) + "\n")
    with open(out / "replans.json", "w") as f:
        json.dump({"replan_s": result.replan_times}, f)
    m = result.metrics
    pub.publish(
        Progress(
            phase="finished" if result.solved else "stopped",
            message=result.reason,
            inserted=m.inserted,
            pieces=m.pieces,
            replans=m.replans if m.replans is not None else -1,
            mistakes=m.mistakes,
            plan_s=m.plan_s,
            exec_s=m.exec_s,
        )
    )
    print(f"[progress] {'finished' if result.solved else 'stopped'}  {result.reason}", flush=True)
    print(json.dumps(metrics), flush=True)
    return 0 if result.solved else 1
