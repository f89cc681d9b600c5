#!/usr/bin/env python3
"""Fault rostest client: kills one node of a running s1 system with SIGKILL at a chosen moment and
checks how the run ends.

A respawned node (``motion_planner``, ``perception``, ``htn_planner``) must be back, its clients
reconnected, and the run must still insert every piece with no mistake and a safe record; a
trajectory under way when the node died must have run to its end. The driver (``wam_driver``) is
the robot: its death must end the run within :data:`END_WITHIN_S`, not completed, the record naming
it, the executive gone with an error status.

Private params: ``victim`` (node name), ``when`` (``planning``: right after the first observation,
while the executive computes its first plan; ``execution``: while an arm runs a trajectory),
``delay`` (wall s a ``planning`` victim is held stopped, from the first observation, before it is
killed), ``expect`` (``finish`` or ``end``), ``out`` (the run's folder), ``timeout`` (wall s). The measured
times are written to ``<out>/fault.json`` and printed.
"""

import json
import os
import re
import signal
import threading
import time
import unittest
from pathlib import Path

import rospkg
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus, GoalStatusArray
from rosgraph_msgs.msg import Log

from control_msgs.msg import FollowJointTrajectoryActionResult
from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.liveness import node_alive, node_pid
from dual_arm_htn.srv import WorldState

#: The driver's death must end the run (record written, executive gone) within this (s).
END_WITHIN_S = 10.0
#: Wall seconds the record may take after the run's end (the driver draws scene_after.png first).
RECORD_WAIT_S = 30.0
#: The service that says a respawned node is ready, and what the executive logs when it resumed.
READY = {
    "motion_planner": ("motion/plan", "motion planner restarted"),
    "perception": ("perception/observe", "perception restarted"),
    "htn_planner": ("htn/plan", None),
}
ARMS = ("picker", "catcher")


def _poll(predicate, timeout: float, period: float = 0.02):
    """``predicate()``'s first truthy value within ``timeout`` wall seconds, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        got = predicate()
        if got:
            return got
        time.sleep(period)
    return None


def _record(path: Path, simulator: bool = True):
    """metrics.json once the driver has set its mistakes (``simulator``; else the executive's
    record as it is: a dead driver adds nothing), else None."""
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return m if m.get("mistakes") is not None or not simulator else None


class Fault(unittest.TestCase):
    """One run, one kill."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_fault")
        cls.victim = rospy.get_param("~victim")
        cls.when = rospy.get_param("~when")
        cls.out = Path(rospy.get_param("~out"))
        cls.lock = threading.Lock()
        cls.events, cls.logs, cls.active, cls.results, cls.status = [], [], {}, {}, {}
        cls.end = None
        rospy.Subscriber("htn/progress", Progress, cls._on_progress, queue_size=100)
        rospy.Subscriber("/rosout", Log, cls._on_log, queue_size=200)
        for arm in ARMS:
            ns = f"{arm}/arm_controller/follow_joint_trajectory"
            rospy.Subscriber(f"{ns}/status", GoalStatusArray, cls._on_status, queue_size=20)
            rospy.Subscriber(
                f"{ns}/result", FollowJointTrajectoryActionResult, cls._on_result, queue_size=20
            )
        timeout = float(rospy.get_param("~timeout", 180.0))
        cls.t = {}
        cls.killed_goals = cls._kill(timeout)
        if cls.killed_goals is not None and cls.victim in READY:
            cls._wait_back(timeout)
        _poll(lambda: cls.end is not None, timeout)
        if cls.end is not None:
            cls.t["end_s"] = cls.end[0] - cls.t["kill"]
        cls._report()

    # ---- what the test hears -----------------------------------------------------------------
    @classmethod
    def _on_progress(cls, msg):
        with cls.lock:
            cls.events.append((time.monotonic(), msg))
            if msg.phase in ("finished", "stopped"):
                cls.end = (time.monotonic(), msg)

    @classmethod
    def _on_log(cls, msg):
        if msg.name == "/executive":
            with cls.lock:
                cls.logs.append((time.monotonic(), msg.msg))

    @classmethod
    def _on_status(cls, msg):
        with cls.lock:
            for s in msg.status_list:
                cls.active[s.goal_id.id] = s.status == GoalStatus.ACTIVE
                cls.status[s.goal_id.id] = s.status

    @classmethod
    def _on_result(cls, msg):
        with cls.lock:
            cls.results[msg.status.goal_id.id] = (msg.status.status, msg.result.error_code)

    @classmethod
    def _phase_seen(cls, phase: str) -> bool:
        with cls.lock:
            return any(m.phase == phase for _, m in cls.events)

    # ---- the kill ------------------------------------------------------------------------------
    @classmethod
    def _kill(cls, timeout: float):
        """Kill the victim at the moment ``when`` says; the goals under way then (None: no kill)."""
        victim = None
        if cls.when == "planning":
            # A first plan takes a few tens of ms: a kill some time after the observation could
            # come after it. So the victim is stopped (SIGSTOP) the moment the observation is
            # seen, which holds the plan's queries wherever they are, and killed ``delay`` later.
            victim = _poll(lambda: node_pid(f"/{cls.victim}"), 10.0)
            if victim is None or not _poll(lambda: cls._phase_seen("observe"), timeout, 0.001):
                return None
            os.kill(victim, signal.SIGSTOP)
            time.sleep(float(rospy.get_param("~delay", 0.1)))
        elif not _poll(lambda: cls._phase_seen("observe"), timeout):
            return None
        if cls.when == "execution":
            if not _poll(lambda: cls._phase_seen("plan"), timeout):
                return None

            def moving():
                with cls.lock:
                    return [g for g, a in cls.active.items() if a and g not in cls.results]

            if not _poll(moving, timeout, 0.005):
                return None
        # (A stopped victim cannot answer for its PID: a planning kill's is the one it stopped.)
        pid = victim if cls.when == "planning" else _poll(lambda: node_pid(f"/{cls.victim}"), 10.0)
        cls.executive_pid = node_pid("/executive")
        if pid is None:
            return None
        with cls.lock:
            goals = [g for g, a in cls.active.items() if a and g not in cls.results]
            cls.planned_before = sum(1 for _, m in cls.events if m.phase == "plan")
        os.kill(pid, signal.SIGKILL)
        cls.t["kill"] = time.monotonic()
        cls.old_pid = pid
        rospy.loginfo(f"test_fault: killed {cls.victim} (pid {pid}) during {cls.when}")
        return goals

    @classmethod
    def _wait_back(cls, timeout: float):
        """Times of the respawned node's new process, its service, and the executive's resumption."""
        new = _poll(
            lambda: (lambda p: p if p not in (None, cls.old_pid) else None)(
                node_pid(f"/{cls.victim}")
            ),
            timeout,
        )
        if new is None:
            return
        cls.t["respawn_s"] = time.monotonic() - cls.t["kill"]
        service, resumed = READY[cls.victim]
        try:
            rospy.wait_for_service(service, timeout=timeout)
            cls.t["ready_s"] = time.monotonic() - cls.t["kill"]
        except rospy.ROSException:
            return
        if resumed:

            def heard():
                with cls.lock:
                    return next((t for t, text in cls.logs if resumed in text), None)

            # Until the run's end: a client that never called the node again never resumed.
            _poll(lambda: heard() or cls.end is not None, timeout)
            t = heard()
            if t is not None:
                cls.t["resumed_s"] = t - cls.t["kill"]

    @classmethod
    def _report(cls):
        simulator = cls.victim != "wam_driver"
        record = _poll(lambda: _record(cls.out / "metrics.json", simulator), RECORD_WAIT_S) or {}
        cls.record = record
        t0 = cls.t.get("kill", 0.0)
        fault = {k: round(v, 3) for k, v in cls.t.items() if k != "kill"}
        fault.update(victim=cls.victim, when=cls.when, killed=bool(t0))
        fault.update({k: record.get(k) for k in ("completed", "exec_s", "inserted", "mistakes")})
        cls.fault = fault
        cls.out.mkdir(parents=True, exist_ok=True)
        (cls.out / "fault.json").write_text(json.dumps(fault) + "\n")
        print("[fault]", json.dumps(fault), flush=True)

    # ---- the checks ----------------------------------------------------------------------------
    def test_fault(self):
        self.assertTrue(self.fault["killed"], f"{self.victim} was never killed: {self.fault}")
        self.assertIsNotNone(self.end, f"no end of the run: {self.fault}")
        if rospy.get_param("~expect", "finish") == "end":
            self._check_ended()
        else:
            self._check_finished()

    def _check_finished(self):
        _, end = self.end
        self.assertEqual(end.phase, "finished", end.message)
        self.assertEqual(end.inserted, end.pieces)
        self.assertIn("respawn_s", self.fault, f"{self.victim} was not respawned")
        self.assertIn("ready_s", self.fault, f"{self.victim} did not offer its service again")
        if READY[self.victim][1]:
            self.assertIn("resumed_s", self.fault, "the executive's client did not reconnect")
        if self.when == "planning":
            with self.lock:
                plans_after = [t for t, m in self.events if m.phase == "plan"]
            self.assertEqual(self.planned_before, 0, "the first plan was done before the kill")
            self.assertTrue(plans_after and plans_after[0] > self.t["kill"])
        else:
            # The trajectories under way when the node died ran to their end.
            self.assertTrue(self.killed_goals, "no trajectory was under way at the kill")
            # Its result, or the status the server keeps for a while after it (a result sent
            # before this client's connection to the result topic was up is not heard).
            with self.lock:
                got = [(self.results.get(g), self.status.get(g)) for g in self.killed_goals]
            ok = [
                (r is not None and r[0] == GoalStatus.SUCCEEDED and r[1] == 0)
                or (r is None and st == GoalStatus.SUCCEEDED)
                for r, st in got
            ]
            self.assertTrue(all(ok), f"(result, last status) of the goals under way: {got}")
        ws = rospy.ServiceProxy("sim/world_state", WorldState)()
        self.assertTrue(ws.success, ws.error)
        self.assertEqual(ws.mistakes, 0)
        self.assertTrue(all(p.inserted for p in ws.pieces), [p.id for p in ws.pieces])
        r = self.record
        self.assertTrue(r, "no record with the simulator's mistakes")
        self.assertEqual((r["completed"], r["error"], r["mistakes"]), (True, "", 0))
        self.assertTrue(r["safety"]["ok"], r["safety"]["violations"])
        self.assertGreater(r["safety"]["samples"], 10)

    def _check_ended(self):
        t_end, end = self.end
        self.assertEqual(end.phase, "stopped")
        self.assertIn(self.victim, end.message)
        self.assertLess(t_end - self.t["kill"], END_WITHIN_S, "the run did not end at once")
        r = self.record
        self.assertTrue(r, "no record")
        self.assertFalse(r["completed"])
        self.assertIn(f"/{self.victim} died", r["error"])
        # The simulator died with its count: the record cannot say (and does not guess).
        self.assertIsNone(r["mistakes"])
        # The executive is gone: with the required executive the launch ends with it.
        for node in ("/executive",):
            left = END_WITHIN_S - (time.monotonic() - self.t["kill"])
            gone = _poll(lambda n=node: node_alive(n) is not True, max(left, 0.1))
            self.assertTrue(gone, f"{node} still runs {END_WITHIN_S} s after the kill")
        code = _exit_code("executive", self.executive_pid, END_WITHIN_S)
        self.assertIsNotNone(code, "no exit status of the executive in the launch's log")
        self.assertNotEqual(code, 0)  # roslaunch logs a clean exit as "finished cleanly"


def _exit_code(node: str, pid, timeout: float):
    """The exit code roslaunch logged for ``node``'s process ``pid`` within ``timeout`` wall s (None
    when no log says): rostest's log (the newest ``rostest-*.log`` of the log folder, or the
    launch's ``ROS_LOG_FILENAME``), or roslaunch's in the run's folder."""
    root = Path(rospkg.get_log_dir())
    logs = [Path(os.environ["ROS_LOG_FILENAME"])] if "ROS_LOG_FILENAME" in os.environ else []
    logs += sorted(root.glob("rostest-*.log"), key=lambda p: p.stat().st_mtime)[-1:]
    logs += sorted((root / str(rospy.get_param("/run_id", ""))).glob("roslaunch-*.log"))
    died = re.compile(rf"\[{node}-\d+\] process has died \[pid {pid}, exit code (-?\d+)")

    def found():
        for log in logs:
            try:
                codes = died.findall(log.read_text(errors="replace"))
            except OSError:
                continue
            if codes:
                return ("code", int(codes[-1]))
        return None

    got = _poll(found, timeout, 0.1)
    return got[1] if got else None


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_fault", Fault)
