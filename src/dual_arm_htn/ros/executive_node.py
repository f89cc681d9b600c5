"""The ``executive`` node: runs :class:`dual_arm_htn.executive.runner.Executive` over ROS.

Params (private, read and checked once by :func:`read_params`): ``strategy``, ``scenario``,
``seed``, ``out`` (folder for metrics.json, plan.txt, perception.png; in simulation the referee adds
the scene's pictures) and ``order`` (:func:`parse_order`) from the launch args; from config/executive.yaml, the one place of their
values, ``controllers`` (each arm's FollowJointTrajectory namespace), ``gripper`` (its
GripperCommand action, open gap, effort), ``start_delay`` and ``timeouts`` (wall seconds).
Publishes ``htn/progress`` (dual_arm_htn/Progress); prints one ``[progress]`` line per event and the
metrics JSON as its last line; exits when the run is over with the status :func:`main` documents.

The motion planner and perception may die and be respawned during a run: their clients reconnect and
the run goes on. The robot's own node (the driver) cannot be replaced: a thread watches it
(:class:`~dual_arm_htn.ros.executive_clients.RobotWatch`) and, when it dies, ends the run at once with
its record (``completed: false``, the error naming the node) and exit status 4.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from pathlib import Path
from typing import Callable, List

import rospy

from dual_arm_htn.config import ARMS, ConfigError, load_puzzle
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.executive.step_log import StepLog
from dual_arm_htn.htn import HtnConfig, Planner, realise
from dual_arm_htn.htn.registry import STRATEGIES
from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import CallError
from dual_arm_htn.ros.executive_clients import RosPerception, RosRobot, save_image
from dual_arm_htn.ros.geometry_client import RosGeometry
from dual_arm_htn.ros.kit import read_kit
from dual_arm_htn.ros.liveness import RobotWatch
from dual_arm_htn.ros.markers import MarkerPublisher

#: Wall seconds the node lives on after its last progress message (for its subscribers to get it).
LAST_WORD_S = 0.5
#: The node's timeouts (config/executive.yaml ``timeouts``, wall seconds), every one required.
TIMEOUT_KEYS = ("startup", "gripper", "perception", "trajectory_base", "trajectory_factor")
#: Wall seconds between two questions to the robot's node whether it lives.
WATCH_PERIOD_S = 0.25
#: Exit status of a run that a part's failure ended (main's docstring).
EXIT_FAILED = 4
#: The gripper's parameters (config/executive.yaml ``gripper``).
GRIPPER_KEYS = ("action", "open_position", "max_effort")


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
    p["order"] = parse_order(get("order"))
    given = get("timeouts")
    if not isinstance(given, dict):
        raise ParamError("~timeouts must be a mapping")
    timeouts = {}
    for k in TIMEOUT_KEYS:
        if k not in given:
            raise ParamError(f"missing parameter ~timeouts/{k}")
        timeouts[k] = _positive(f"timeouts/{k}", given[k])
    unknown = sorted(set(given) - set(TIMEOUT_KEYS))
    if unknown:
        raise ParamError(f"unknown parameters ~timeouts/{unknown}; known: {list(TIMEOUT_KEYS)}")
    p["timeouts"] = timeouts
    controllers = get("controllers")
    if not isinstance(controllers, dict) or sorted(controllers) != sorted(ARMS):
        raise ParamError(f"~controllers must name the namespace of each of {', '.join(ARMS)}")
    p["controllers"] = {a: str(controllers[a]) for a in ARMS}
    gripper = get("gripper")
    if not isinstance(gripper, dict) or sorted(gripper) != sorted(GRIPPER_KEYS):
        raise ParamError(f"~gripper must have exactly {', '.join(GRIPPER_KEYS)}")
    p["gripper"] = {"action": str(gripper["action"])}
    for k in ("open_position", "max_effort"):
        p["gripper"][k] = _positive(f"gripper/{k}", gripper[k])
    # 0 is valid: both goals stamped with the robot's time now (the controllers start them in
    # step from it); only a negative lead is an error.
    p["start_delay"] = _positive("start_delay", get("start_delay"), zero=True)
    return p


def parse_order(value) -> List[str]:
    """``~order``: blob ids, comma-separated (``"3,0,1,2,4"``), in the order the pieces are to be
    handled; empty: the strategy chooses (an evaluation tool, not a strategy).

    :raises ParamError: an empty id or one given twice.
    """
    text = "" if value is None else str(value).strip()
    if not text:
        return []
    ids = [b.strip() for b in text.split(",")]
    if any(not b for b in ids) or len(set(ids)) != len(ids):
        raise ParamError(f"~order must be distinct blob ids separated by commas, not {text!r}")
    return ids


def _positive(name: str, value, zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParamError(f"~{name} must be a number, not {value!r}") from None
    if not (math.isfinite(v) and (v > 0 or (zero and v == 0))):
        raise ParamError(f"~{name} must be {'>=' if zero else '>'} 0, not {v}")
    return v


def observers(out: Path, now: Callable[[], float]) -> List[RunObserver]:
    """The run's observers (each hears every event of the run; see executive/observer.py): the
    step log times every step on the robot's clock ``now`` (``<out>/steps.jsonl``); the RViz
    markers (viz/markers; what they cost in ``<out>/markers.json``)."""
    return [
        StepLog(now, out / "steps.jsonl"),
        MarkerPublisher(costs=out / "markers.json"),
    ]


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as one JSON line, atomically (a reader never sees half a file)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data) + "\n")
    os.replace(tmp, path)


class RunRecord:
    """The run's outputs in ``out`` and its progress on ``htn/progress``: every run the node gets
    to end leaves metrics.json (solved or not, with ``completed`` and ``error``) and a last progress
    message (phase ``finished`` or ``stopped``)."""

    def __init__(self, out: Path):
        self.out = out
        self.pub = rospy.Publisher("htn/progress", Progress, queue_size=20, latch=True)
        self.perception: "RosPerception | None" = None
        self._shown = False
        # The run ends once: the main thread and the robot's watch may both try.
        self._end_lock = threading.Lock()
        self.ended = False

    def progress(self, phase: str, piece: str, message: str, m: Metrics) -> None:
        """One event: a ``[progress]`` line and an htn/progress message."""
        if phase == "plan" and not self._shown:
            # The annotated ceiling view of the first observation (every piece on the table).
            self._shown = self.save_perception()
        print(
            f"[progress] {phase:8s} inserted {m.inserted}/{m.pieces} replans {m.replans} "
            f"plan {m.plan_s:.2f} s exec {m.exec_s:.1f} s | {message}",
            flush=True,
        )
        self.pub.publish(self._msg(phase, piece, message, m))

    @staticmethod
    def _msg(phase: str, piece: str, message: str, m: Metrics) -> Progress:
        return Progress(
            phase=phase,
            piece=piece,
            message=message,
            inserted=m.inserted,
            pieces=m.pieces,
            replans=m.replans if m.replans is not None else -1,
            mistakes=m.mistakes if m.mistakes is not None else -1,
            plan_s=m.plan_s,
            exec_s=m.exec_s,
        )

    def save_perception(self) -> bool:
        """perception.png from the last debug image (False when there is none)."""
        if self.perception is None or self.perception.last_image is None:
            return False
        return save_image(self.perception.last_image, self.out / "perception.png")

    def end(self, m: Metrics, result=None) -> bool:
        """Write metrics.json (and plan.txt, replans.json of a run), publish the last progress; only
        the first call of a run does (a later one waits for it and returns False)."""
        with self._end_lock:
            if self.ended:
                return False
            self._end(m, result)
            self.ended = True
            return True

    def _end(self, m: Metrics, result) -> None:
        if result is not None:
            if not self._shown:
                self.save_perception()
            (self.out / "plan.txt").write_text(
                "\n\n".join(
                    f"=== plan {i + 1} ===\n{p}\n\n{t}"
                    for i, (p, t) in enumerate(zip(result.plans, result.trees))
                )
                + "\n"
            )
            write_json(self.out / "replans.json", {"replan_s": result.replan_times})
        metrics = m.as_dict()
        write_json(self.out / "metrics.json", metrics)
        phase = "finished" if m.completed else "stopped"
        self.pub.publish(self._msg(phase, "", m.error or "every piece inserted", m))
        print(f"[progress] {phase}  {m.error or 'every piece inserted'}", flush=True)
        print(json.dumps(metrics), flush=True)
        # The last message is latched, but only while this node lives: give the subscribers of
        # htn/progress (the driver's referee, a test) a moment to receive it before the node exits.
        time.sleep(LAST_WORD_S)


def main() -> int:
    """Parse params, run one strategy, write the run's record; the exit status says how it ended:
    0 solved, 1 not solved, 2 bad parameters, 3 a part was not available at start-up, 4 a part
    failed during the run."""
    rospy.init_node("executive")
    try:
        params = read_params()
    except ParamError as e:
        rospy.logfatal(f"executive: {e}")
        if rospy.has_param("~out"):
            m = Metrics(
                str(rospy.get_param("~scenario", "")),
                str(rospy.get_param("~strategy", "")),
                0,
                completed=False,
                error=f"executive: {e}",
            )
            out = Path(str(rospy.get_param("~out")))
            out.mkdir(parents=True, exist_ok=True)
            RunRecord(out).end(m)
        return 2
    strategy, scenario, seed = params["strategy"], params["scenario"], params["seed"]
    out, timeouts = params["out"], params["timeouts"]
    out.mkdir(parents=True, exist_ok=True)
    record = RunRecord(out)
    # The observers first: the RViz markers show the sphere while the node waits for the others
    # (the robot's clients only subscribe here; the step log reads the robot's clock).
    robot = RosRobot(params)
    run_observers = observers(out, robot.now)
    perception = RosPerception(timeouts, now=robot.now)
    record.perception = perception
    try:
        robot.wait_ready(timeouts["startup"])
        perception.wait_ready(timeouts["startup"])
        planner = Planner(HtnConfig.load(), RosGeometry())
    except (CallError, RuntimeError) as e:
        rospy.logfatal(f"executive: start-up failed: {e}")
        record.end(Metrics(scenario, strategy, seed, error=f"start-up failed: {e}"))
        return 3
    # The kit in play (which shapes this puzzle has), as a user tells the robot: not where the
    # pieces are, nor which is which.
    try:
        in_play = read_kit(list(load_puzzle().shapes))
    except ConfigError as e:
        rospy.logfatal(f"executive: {e}")
        record.end(Metrics(scenario, strategy, seed, error=str(e)))
        return 2
    ex = Executive(robot, perception, planner, realise, record.progress, observers=run_observers)
    watch = RobotWatch(robot)

    def stopped(error: str) -> bool:
        """The record of a run a failure ended (the robot's death named when it is the cause);
        False when the run had already ended."""
        if record.ended:
            return False
        error = watch.dead() or error
        m = ex.metrics or Metrics(scenario, strategy, seed)
        m.completed, m.error = False, error
        m.wall_s = time.perf_counter() - wall0
        if ex.start_time is not None:
            m.exec_s = robot.now() - ex.start_time
        if not record.end(m):
            return False
        rospy.logfatal(f"executive: {error}")
        return True

    wall0 = time.perf_counter()
    threading.Thread(target=_watch_robot, args=(watch, stopped), daemon=True).start()
    try:
        result = ex.run(scenario, strategy, seed, in_play, params["order"])
    except CallError as e:
        stopped(str(e))
        return EXIT_FAILED
    record.end(result.metrics, result)
    return 0 if result.solved else 1


def _watch_robot(watch: RobotWatch, stopped) -> None:
    """Ask the robot's nodes whether they live until one does not: then end the run at once (the
    main thread may be waiting on the dead robot for a long wall timeout) and the process with it.
    """
    while not rospy.is_shutdown():
        why = watch.dead()
        if why:
            if stopped(why):
                # rospy's shutdown would wait for the main thread: the record is written, end now.
                os._exit(EXIT_FAILED)
            return
        time.sleep(WATCH_PERIOD_S)
