"""The ``referee`` node: the simulator's side of a run's record (:mod:`dual_arm_htn.sim.referee`).
Like the driver, it belongs to the simulation (started by ``launch/inc/referee.launch.xml`` only with
``sim:=true``), which is why it alone beside the driver may read the ground truth; nothing that
plans or decides talks to it.

At start-up it draws ``scene_before.png`` from the ground truth (``sim/world_state`` and
``joint_states``); after the executive's last ``htn/progress`` (phase ``finished`` or ``stopped``),
or when the executive died, it draws ``scene_after.png``, sets ``mistakes`` in ``metrics.json`` to the
simulator's count (``completed: false, error: "executive died"`` when it died), prints the metrics
line and exits (0 when every piece went in). In simulation the launch ends with it.

The driver may die (the robot is gone; the executive then ends the run, naming it): the referee reads
the ground truth after every progress message of the run, so that the record still gets the
simulator's last known count of mistakes (and says so in its ``error``) and the launch still ends.

It also checks the run's safety invariants (:mod:`dual_arm_htn.sim.safety`) on every joint state
the driver published and every result of the arms' controllers, and writes its verdict into the
record (``safety``: ``ok``, ``collisions``, ``limit_violations``, ...).

Params: ``~out``, ``~scenario``, ``~strategy``, ``~seed`` (the run's launch args) and
config/referee.yaml (``~startup_timeout``, ``~run_timeout``, ``~liveness_period``,
``~metrics_wait``, ``~executive``, ``~controllers``, ``~safety``).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from pathlib import Path
from typing import Dict, Optional

import numpy as np
import rospy
from sensor_msgs.msg import JointState

from control_msgs.msg import FollowJointTrajectoryActionResult, FollowJointTrajectoryResult
from dual_arm_htn.config import ARMS
from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import CallError, Service, wait_until
from dual_arm_htn.ros.liveness import node_alive
from dual_arm_htn.ros.sim_conversions import piece_states
from dual_arm_htn.sim import referee, safety
from dual_arm_htn.sim.world import World
from dual_arm_htn.srv import WorldState
from dual_arm_htn.wam import joint_names


class RefereeParams:
    """The node's parameters, read once and checked."""

    def __init__(self):
        for name in ("out", "scenario", "strategy"):
            if not rospy.has_param(f"~{name}"):
                raise SystemExit(f"referee: missing parameter ~{name}")
        self.out = Path(str(rospy.get_param("~out")))
        self.scenario = str(rospy.get_param("~scenario"))
        self.strategy = str(rospy.get_param("~strategy"))
        self.seed = int(rospy.get_param("~seed", 0))
        self.executive = rospy.resolve_name(str(rospy.get_param("~executive", "executive")))
        for name, default in (
            ("startup_timeout", 60.0),
            ("run_timeout", 3600.0),
            ("liveness_period", 0.5),
            ("metrics_wait", 5.0),
        ):
            v = float(rospy.get_param(f"~{name}", default))
            if not (math.isfinite(v) and v > 0):
                raise SystemExit(f"referee: ~{name} must be > 0, got {v}")
            setattr(self, name, v)
        self.controllers = [
            str(c) for c in rospy.get_param("~controllers", [f"{a}/arm_controller" for a in ARMS])
        ]
        try:
            self.margins = safety.Margins.from_params(dict(rospy.get_param("~safety", {})))
        except (TypeError, ValueError) as e:
            raise SystemExit(f"referee: ~safety: {e}") from None


class Referee:
    """Watches the run; draws and writes what only the simulator knows."""

    def __init__(self, params: RefereeParams):
        self.params = params
        self._lock = threading.Lock()
        self._joints: Dict[str, np.ndarray] = {}
        self._final: Optional[Progress] = None
        #: Set with the last progress message: the wait for the end wakes at once, not at the
        #: next liveness check (half a second of every run's end).
        self._ended = threading.Event()
        #: Progress messages heard, and how many of them the last ground truth read is after.
        self._heard = 0
        self._read_at = 0
        #: The last ground truth read (sim/world_state), for a record after the driver died.
        self._last_truth = None
        self._seen_executive = False
        self._t0 = time.monotonic()
        self.world_state = Service("sim/world_state", WorldState, timeout=params.startup_timeout)
        self.local = World(params.scenario, params.seed)
        # Every published state is checked: the callback only queues it, the main thread (which
        # owns the local world) checks the queue.
        self._states: deque = deque()
        self.monitor = safety.SafetyMonitor(
            safety.load_limits(), params.margins, safety.world_contact_check(self.local)
        )
        self._subs = [
            rospy.Subscriber("joint_states", JointState, self._on_joints, queue_size=1000),
            rospy.Subscriber("htn/progress", Progress, self._on_progress, queue_size=20),
        ] + [
            rospy.Subscriber(
                f"{c}/follow_joint_trajectory/result",
                FollowJointTrajectoryActionResult,
                self._on_result,
                queue_size=20,
            )
            for c in params.controllers
        ]
        self._started = time.time()

    def _on_joints(self, msg: JointState) -> None:
        q = dict(zip(msg.name, msg.position))
        with self._lock:
            for arm in ARMS:
                if all(n in q for n in joint_names(arm)):
                    self._joints[arm] = np.array([q[n] for n in joint_names(arm)])
            self._states.append(
                (msg.header.stamp.to_sec(), list(msg.name), msg.position, msg.velocity)
            )

    def _on_result(self, msg: FollowJointTrajectoryActionResult) -> None:
        r = msg.result
        if r.error_code == FollowJointTrajectoryResult.PATH_TOLERANCE_VIOLATED and (
            "collision" in r.error_string
        ):
            with self._lock:
                self.monitor.reported_collision(r.error_string)

    def check_states(self) -> None:
        """Check the joint states heard since the last call (in the thread that owns the local
        world: the contact check moves its arms)."""
        while True:
            with self._lock:
                if not self._states:
                    return
                state = self._states.popleft()
            self.monitor.sample(*state)

    def _on_progress(self, msg: Progress) -> None:
        with self._lock:
            self._heard += 1
            if msg.phase in referee.FINAL_PHASES:
                self._final = msg
                self._ended.set()

    def read_truth(self) -> None:
        """Read the ground truth once after each new progress message (between the run's steps),
        so that a driver that dies leaves its last count behind."""
        with self._lock:
            heard = self._heard
        if heard == self._read_at:
            return
        self._read_at = heard
        try:
            self._state()
        except CallError as e:
            rospy.logwarn("referee: %s", e)

    def _state(self):
        """(joints, pieces, ground truth) now."""
        st = self.world_state()
        if not st.success:
            raise CallError(f"sim/world_state: {st.error}")
        self._last_truth = st
        with self._lock:
            joints = dict(self._joints)
        pieces = piece_states(st.pieces)
        return joints, pieces, st

    def draw(self, name: str) -> None:
        """One scene picture of the ground truth now."""
        joints, pieces, _ = self._state()
        path = referee.draw_scene(self.local, joints, pieces, self.params.out / name)
        rospy.loginfo("referee: %s", path)

    def executive_alive(self) -> bool:
        """The executive's node answers (its XML-RPC server: a node killed stays registered); one
        not registered within ``startup_timeout`` counts as dead."""
        alive = node_alive(self.params.executive)
        if alive is None:
            if self._seen_executive:
                return False
            return time.monotonic() - self._t0 < self.params.startup_timeout
        self._seen_executive = True
        return alive

    def wait_for_the_end(self) -> bool:
        """Until the executive's last progress or its death (True: it died), a wall deadline."""
        deadline = time.monotonic() + self.params.run_timeout
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            self.check_states()
            self.read_truth()
            with self._lock:
                if self._final is not None:
                    return False
            if not self.executive_alive():
                # Its last message may still be on its way: a moment's grace.
                time.sleep(self.params.liveness_period)
                with self._lock:
                    return self._final is None
            self._ended.wait(self.params.liveness_period)
        return True

    def finish(self, died: bool) -> dict:
        """scene_after.png, the record with the simulator's mistakes and the safety verdict,
        written atomically."""
        self.check_states()
        gone = ""
        try:
            self.draw("scene_after.png")
            _, _, st = self._state()
        except CallError as e:
            if self._last_truth is None:
                raise
            # The driver died: what it said last is all the ground truth there is.
            st = self._last_truth
            gone = f"the simulator did not answer at the end ({e}): mistakes as last read"
            rospy.logerr("referee: %s", gone)
        path = self.params.out / "metrics.json"
        if not died:
            wait_until(lambda: referee.read_metrics(path) is not None, self.params.metrics_wait)
        metrics = referee.read_metrics(path)
        if died and metrics is not None and path.stat().st_mtime >= self._started:
            # It wrote its record of this run and then ended before its last message arrived: the
            # run did end, the record stands.
            died = False
        run = {
            "scenario": self.params.scenario,
            "strategy": self.params.strategy,
            "seed": self.params.seed,
            "inserted": st.inserted,
            "pieces": len(st.pieces),
        }
        record = referee.final_record(metrics, st.mistakes, run, died)
        if gone:
            record["completed"] = False
            record["error"] = "; ".join(e for e in (record.get("error", ""), gone) if e)
        with self._lock:
            record["safety"] = self.monitor.verdict(self.params.strategy, st.mistakes)
        if not record["safety"]["ok"]:
            rospy.logerr("referee: safety: %s", "; ".join(record["safety"]["violations"]))
        referee.write_json_atomic(path, record)
        return record


def main() -> int:
    """Entry point of ``scripts/referee``."""
    rospy.init_node("referee")
    params = RefereeParams()
    params.out.mkdir(parents=True, exist_ok=True)
    ref = Referee(params)
    try:
        ref.world_state.wait(params.startup_timeout)
        if not wait_until(lambda: len(ref._joints) == len(ARMS), params.startup_timeout):
            raise CallError("no joint_states")
        ref.draw("scene_before.png")
        died = ref.wait_for_the_end()
        record = ref.finish(died)
    except CallError as e:
        rospy.logfatal("referee: %s", e)
        return 2
    finally:
        ref.local.close()
    print(json.dumps(record), flush=True)
    return 0 if record.get("completed") else 1
