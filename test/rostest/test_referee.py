#!/usr/bin/env python3
"""rostest client of the driver's referee (referee.test, referee_executive_died.test): with ``~case``
``run`` this node plays the executive (a run with one mistake, its metrics.json, its last
progress); with ``death`` a node it starts and kills plays the executive."""

import json
import os
import signal
import subprocess
import sys
import time
import unittest
import xmlrpc.client
from pathlib import Path

import numpy as np
import rosgraph
import rospy
import rostest

from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import wait_until
from dual_arm_htn.ros.sim_client import SimClient
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim.world import World

WAIT = 30.0  # wall s for any single wait
OPEN, CLOSED = 0.08, 0.0  # m


def record(path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


class TestReferee(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_referee")
        cls.out = Path(rospy.get_param("~out"))
        cls.case = rospy.get_param("~case")
        (cls.out / "metrics.json").unlink(missing_ok=True)  # a record of an earlier test
        cls.sim = SimClient(timeout=WAIT)
        cls.local = World("s1_five_pieces", seed=0)
        cls.progress = rospy.Publisher("htn/progress", Progress, queue_size=2, latch=True)

    def move(self, arm, goal, vmax=1.0):
        res = self.sim.execute(
            self.local.arm_joints[arm], ref.joint_move(self.sim.q(arm), goal, vmax=vmax)
        )
        self.assertTrue(res.success, res.error)
        self.local.set_joint_positions(arm, goal)

    def test_the_record(self):
        if self.case == "run":
            self._a_run_ends_with_the_simulators_mistake_count_in_its_record()
        else:
            self._a_dead_executive_leaves_a_record_that_says_so()

    def _a_run_ends_with_the_simulators_mistake_count_in_its_record(self):
        self.assertTrue(wait_until(lambda: (self.out / "scene_before.png").exists(), WAIT))
        # One mistake: the octagram released at the hexagon's cavity.
        pre, q = ref.grasp_configs(self.local, "1")
        self.move("picker", pre)
        self.move("picker", q, vmax=0.3)
        self.assertTrue(self.sim.gripper(CLOSED).stalled)
        self.move("picker", pre, vmax=0.3)
        self.move("picker", np.array(self.local.world_cfg["arms"]["picker"]["home"]))
        self.move("catcher", ref.show_cavity_config(self.local, "hexagon"))
        pre, q = ref.insert_configs(self.local, "hexagon")
        self.move("picker", pre)
        self.move("picker", q, vmax=0.3)
        self.assertTrue(self.sim.gripper(OPEN).reached_goal)
        self.assertEqual(self.sim.world_state().mistakes, 1)
        # The executive's record (it cannot know the mistakes), then its last progress.
        mine = {
            "scenario": "s1_five_pieces",
            "strategy": "F",
            "seed": 0,
            "plan_s": 1.0,
            "exec_s": 30.0,
            "total_s": 31.0,
            "replans": 0,
            "mistakes": None,
            "inserted": 0,
            "pieces": 5,
            "completed": False,
            "error": "gave up",
            "wall_s": 5.0,
        }
        (self.out / "metrics.json").write_text(json.dumps(mine) + "\n")
        self.progress.publish(Progress(phase="stopped", message="gave up"))
        path = self.out / "metrics.json"
        self.assertTrue(
            wait_until(lambda: (record(path) or {}).get("mistakes") is not None, WAIT), record(path)
        )
        got = record(path)
        verdict = got.pop("safety")
        self.assertEqual(got, {**mine, "mistakes": 1})
        # The safety verdict: the arms moved within their limits and touched nothing, but F must
        # never release a piece at another shape's cavity.
        self.assertEqual((verdict["collisions"], verdict["limit_violations"]), (0, 0), verdict)
        self.assertEqual(verdict["forbidden_mistakes"], 1)
        self.assertFalse(verdict["ok"])
        self.assertGreater(verdict["samples"], 10, verdict)
        self.assertTrue(verdict["contacts_checked"])
        self.assertTrue((self.out / "scene_after.png").exists())
        # The record is written once: a second last message changes nothing; the driver goes on.
        self.progress.publish(Progress(phase="finished", message="again"))
        time.sleep(1.0)
        self.assertEqual(record(path), {**got, "safety": verdict})
        self.assertTrue(self.sim.world_state().success)

    def _a_dead_executive_leaves_a_record_that_says_so(self):
        doomed = subprocess.Popen(
            ["rostopic", "echo", "/nothing", "__name:=doomed"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            master = rosgraph.Master("/test_referee")
            self.assertTrue(wait_until(lambda: "/doomed" in _nodes(master), WAIT))
            uri = master.lookupNode("/doomed")
            _, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_referee")
            time.sleep(1.0)  # the referee has seen it alive
            os.kill(pid, signal.SIGKILL)
        finally:
            doomed.wait(10.0)
        path = self.out / "metrics.json"
        self.assertTrue(wait_until(lambda: record(path) is not None, WAIT), "no record")
        got = record(path)
        self.assertEqual((got["completed"], got["error"]), (False, "executive died"))
        self.assertEqual((got["strategy"], got["pieces"]), ("D", 5))
        self.assertEqual(got["mistakes"], self.sim.world_state().mistakes)
        self.assertIn("safety", got)
        self.assertEqual(got["safety"]["forbidden_mistakes"], 0)
        self.assertTrue((self.out / "scene_before.png").exists())
        self.assertTrue((self.out / "scene_after.png").exists())


def _nodes(master):
    pubs, subs, srvs = master.getSystemState()
    return {n for _, nodes in pubs + subs + srvs for n in nodes}


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_referee", TestReferee, sys.argv)
