#!/usr/bin/env python3
"""rostest client of world_change_*.test: the world changes behind the robot's back in the middle
of a run, and the run still completes without a mistake.

Once the first piece went in (its progress message) and while an arm moves (joint_states'
velocities), the client calls ``sim/perturb`` (private param ``~action``: ``move`` or ``remove``)
on a piece lying on the table, found in ground truth, never the held one. Then it waits for the
referee's record: completed, no mistake, safety ok, the executive re-planned after the change;
a moved piece went in all the same (every piece in); a removed one is named in the record's
``vanished`` and every other piece went in.
"""

import json
import threading
import time
import unittest
from pathlib import Path

import rospy
import rostest
from sensor_msgs.msg import JointState

from dual_arm_htn.msg import Progress
from dual_arm_htn.srv import PerturbSim, WorldState

#: An arm moves when a joint turns faster than this (rad/s).
MOVING = 0.05
#: Shifts tried for a move (m), the first the simulator accepts is kept.
SHIFTS = [(0.0, 0.06), (0.0, -0.06), (0.06, 0.0), (-0.06, 0.0), (0.05, 0.05), (-0.05, -0.05)]
RECORD_WAIT_S = 30.0


class WorldChange(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_world_change")
        cls.events, cls.moving = [], threading.Event()
        cls.end = None

        def on_progress(msg):
            cls.events.append((time.monotonic(), msg))
            if msg.phase in ("finished", "stopped"):
                cls.end = msg

        def on_joints(msg):
            if any(abs(v) > MOVING for v in msg.velocity):
                cls.moving.set()
            else:
                cls.moving.clear()

        rospy.Subscriber("htn/progress", Progress, on_progress, queue_size=100)
        rospy.Subscriber("joint_states", JointState, on_joints, queue_size=1)

    def _wait(self, cond, timeout, what):
        deadline = time.monotonic() + timeout
        while not cond():
            self.assertLess(time.monotonic(), deadline, f"no {what} within {timeout:.0f} s")
            self.assertIsNone(
                self.end, f"the run ended before {what}: {self.end and self.end.message}"
            )
            time.sleep(0.005)

    def _change(self, action):
        """sim/perturb on a piece on the table (not held, not inserted): (piece, answer)."""
        truth = rospy.ServiceProxy("sim/world_state", WorldState)()
        candidates = [p.id for p in truth.pieces if not p.inserted and not p.held]
        self.assertTrue(candidates, "no piece left on the table to change")
        perturb = rospy.ServiceProxy("sim/perturb", PerturbSim)
        # The robot goes on meanwhile: a piece on the table at the look may be in the gripper by
        # the change (refused, the world unchanged), so the next one is tried.
        for piece in candidates:
            if action == "remove":
                res = perturb(piece=piece, action="remove", dx=0.0, dy=0.0, dyaw=0.0)
                if res.success:
                    return piece, res
                continue
            for dx, dy in SHIFTS:
                res = perturb(piece=piece, action="move", dx=dx, dy=dy, dyaw=0.0)
                if res.success:
                    return piece, res
        self.fail(f"no piece could be changed: {res.error}")

    def test_the_run_completes_after_the_change(self):
        action = rospy.get_param("~action")
        timeout = float(rospy.get_param("~timeout", 240.0))
        rospy.wait_for_service("sim/perturb", timeout=60.0)
        self._wait(
            lambda: any("went in" in m.message for _, m in self.events), timeout, "first insertion"
        )
        self._wait(self.moving.is_set, 60.0, "motion after the first insertion")
        bad = rospy.ServiceProxy("sim/perturb", PerturbSim)(piece="nine", action="move")
        self.assertFalse(bad.success)
        self.assertIn("unknown piece", bad.error)
        piece, res = self._change(action)
        self.assertTrue(res.success, res.error)
        changed_at = time.monotonic()
        rospy.loginfo("test_world_change: %s", res.done)
        self._wait(lambda: self.end is not None, timeout, "end of the run")
        record = self._final_record(Path(rospy.get_param("~out")) / "metrics.json")
        self.assertIsNotNone(record, "no final record of the referee")
        self.assertEqual(self.end.phase, "finished", self.end.message)
        self.assertTrue(record["completed"], record)
        self.assertEqual(record["mistakes"], 0, record)
        self.assertTrue(record["safety"]["ok"], record["safety"])
        after = [m for t, m in self.events if t > changed_at]
        self.assertTrue(any(m.phase == "plan" for m in after), "no plan after the change")
        truth = rospy.ServiceProxy("sim/world_state", WorldState)()
        self.assertEqual(truth.inserted, record["inserted"], record)
        if action == "remove":
            self.assertEqual(list(truth.removed), [piece])
            self.assertEqual(len(record["vanished"]), 1, record)
            self.assertEqual(record["inserted"], record["pieces"] - 1, record)
        else:
            self.assertEqual(record["vanished"], [], record)
            self.assertEqual(record["inserted"], record["pieces"], record)

    @staticmethod
    def _final_record(path: Path):
        deadline = time.monotonic() + RECORD_WAIT_S
        while time.monotonic() < deadline:
            try:
                m = json.loads(path.read_text())
                if m.get("mistakes") is not None:
                    return m
            except (OSError, ValueError):
                pass
            time.sleep(0.1)
        return None


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_world_change", WorldChange)
