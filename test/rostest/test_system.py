#!/usr/bin/env python3
"""Whole-system rostest client: waits for the executive's end and the driver's record, then checks
the run against the simulator's ground truth.

Private params: ``timeout`` (wall s), ``expect_solved``, ``max_mistakes``, ``min_mistakes``,
``min_replans``, ``replan_because`` (text a re-plan's reason must contain), ``expect_ops`` (operators that must appear in the executed plans, e.g. ["push"]),
``out`` (the executive's output folder), ``hidden_services`` (sim/ services remapped away from the
executive, htn_planner and perception: they must cover every one the driver offers).
"""

import json
import time
import unittest
from pathlib import Path

import rosgraph
import rospy
import rostest

from dual_arm_htn.msg import Progress
from dual_arm_htn.sim.referee import KEYS
from dual_arm_htn.srv import WorldState

#: Wall seconds the driver may take after the executive's end to finish the record (it draws
#: scene_after.png first).
RECORD_WAIT_S = 30.0


def _final_record(path: Path, timeout: float):
    """metrics.json once its mistakes is set (the driver's rewrite), or None after ``timeout``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        try:
            m = json.loads(path.read_text())
        except (OSError, ValueError):
            m = None
        if m is not None and m.get("mistakes") is not None:
            return m
        time.sleep(0.1)
    return None


class SystemRun(unittest.TestCase):
    """One run of the executive on one scenario with one strategy."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_system")
        cls.end = None
        cls.events = []

        def on_progress(msg):
            cls.events.append(msg)
            if msg.phase in ("finished", "stopped"):
                cls.end = msg

        rospy.Subscriber("htn/progress", Progress, on_progress, queue_size=50)
        deadline = time.monotonic() + float(rospy.get_param("~timeout", 300.0))
        while cls.end is None and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)

    def test_run(self):
        if rospy.has_param("~hidden_services"):
            self._check_hidden_services()
        self.assertIsNotNone(
            self.end,
            "executive: no end of run within the time limit; events: "
            + "; ".join(e.message for e in self.events[-5:]),
        )
        end = self.end
        if rospy.get_param("~expect_solved", True):
            self.assertEqual(end.phase, "finished", end.message)
            self.assertEqual(end.inserted, end.pieces)
        if end.replans >= 0:  # -1: an automaton (A, B) has no planner to re-plan
            self.assertGreaterEqual(end.replans, int(rospy.get_param("~min_replans", 0)))
        else:
            self.assertIn(rospy.get_param("~strategy", ""), ("A", "B"))
        # Ground truth agrees with what the executive counted.
        rospy.wait_for_service("sim/world_state", timeout=10.0)
        ws = rospy.ServiceProxy("sim/world_state", WorldState)()
        self.assertTrue(ws.success, ws.error)
        self.assertEqual(ws.inserted, end.inserted)  # what the executive saw went in, did
        self.assertEqual(end.mistakes, -1)  # which the executive cannot tell
        self.assertLessEqual(ws.mistakes, int(rospy.get_param("~max_mistakes", 0)))
        self.assertGreaterEqual(ws.mistakes, int(rospy.get_param("~min_mistakes", 0)))
        if end.phase == "finished":
            self.assertTrue(
                all(p.inserted for p in ws.pieces), [p.id for p in ws.pieces if not p.inserted]
            )
        # The record: the executive's, with the simulator's mistake count that the driver adds
        # once the run is over (mistakes stays null until then).
        out = Path(rospy.get_param("~out"))
        metrics = _final_record(out / "metrics.json", RECORD_WAIT_S)
        self.assertIsNotNone(metrics, f"no metrics.json with the simulator's mistakes in {out}")
        self.assertEqual(metrics["mistakes"], ws.mistakes)
        for key in KEYS:
            self.assertIn(key, metrics)
        self.assertEqual(metrics["inserted"], end.inserted)
        self.assertEqual(metrics["completed"], end.phase == "finished")
        self.assertEqual(metrics["error"] == "", end.phase == "finished", metrics["error"])
        self.assertGreater(metrics["exec_s"], 0.0)
        self.assertGreater(metrics["plan_s"], 0.0)
        plans = (out / "plan.txt").read_text()
        for op in rospy.get_param("~expect_ops", []):
            self.assertIn(f"{op}(", plans, f"no {op} in the executed plans")
        why = rospy.get_param("~replan_because", "")
        if why:
            # The re-plans were caused by what the test expects (e.g. a failed examination).
            reasons = [e.message for e in self.events if e.phase == "replan"]
            self.assertTrue(
                any(why in r for r in reasons), f"no re-plan because of {why!r}: {reasons}"
            )

    def _check_hidden_services(self):
        """The sim/ services remapped away from the run's nodes are every one the driver offers."""
        hidden = {rospy.resolve_name(s) for s in rospy.get_param("~hidden_services")}
        _, _, services = rosgraph.Master("/test_system").getSystemState()
        offered = {name for name, _ in services if name.startswith(rospy.resolve_name("sim") + "/")}
        self.assertTrue(offered, "the driver offers no sim/ service: nothing was hidden")
        self.assertLessEqual(offered, hidden, "sim/ services the run's nodes could reach")

    def test_safety(self):
        """The driver's safety verdict on the run, from the joint states it published: no
        collision, every joint within its position, velocity and acceleration limits, no mistake a
        careful strategy (C-F) must not make."""
        record = _final_record(Path(rospy.get_param("~out")) / "metrics.json", RECORD_WAIT_S)
        self.assertIn("safety", record or {}, f"the driver did not finish the record: {record}")
        s = record["safety"]
        self.assertTrue(s["contacts_checked"])
        self.assertGreater(s["samples"], 10, "too few joint states were checked")
        self.assertEqual((s["collisions"], s["limit_violations"]), (0, 0), s["violations"])
        self.assertEqual(s["forbidden_mistakes"], 0, s["violations"])
        self.assertTrue(s["ok"], s["violations"])


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_system", SystemRun)
