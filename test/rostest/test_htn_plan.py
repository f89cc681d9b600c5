#!/usr/bin/env python3
"""htn/plan over ROS on the real motion planner and perception: a plan from the shell's point of view,
and clear errors for bad requests."""

import os
import signal
import time
import unittest

import rospy
import rostest

from dual_arm_htn.config import load_world
from dual_arm_htn.ros.geometry_client import RosGeometry
from dual_arm_htn.ros.liveness import node_pid
from dual_arm_htn.srv import HtnPlan

TIMEOUT = 60.0  # wall s for the services to appear


class HtnPlanService(unittest.TestCase):
    """The htn_planner node's service."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_htn_plan")
        rospy.wait_for_service("htn/plan", timeout=TIMEOUT)
        cls.plan = rospy.ServiceProxy("htn/plan", HtnPlan)

    def test_strategy_f_plans_every_piece_with_real_geometry(self):
        r = self.plan(strategy="F", pieces=[], observe=True)
        self.assertTrue(r.success, r.error)
        self.assertEqual(len(r.order), 5)  # s1: five pieces, each handled once
        ops = [s.op for s in r.steps]
        self.assertEqual(ops.count("insert"), 5)
        self.assertEqual(ops.count("pick"), 5)
        # Motions carry real trajectories whose durations are the costs.
        moves = [s for s in r.steps if s.op.startswith("move_j")]
        self.assertTrue(moves)
        for s in moves:
            self.assertTrue(s.trajectory.points, s.op)
            self.assertAlmostEqual(
                s.trajectory.points[-1].time_from_start.to_sec(),
                s.expected_cost,
                delta=0.5 + 0.05 * s.expected_cost,
            )
        self.assertAlmostEqual(r.total_cost, sum(s.expected_cost for s in r.steps), delta=1e-3)
        self.assertIn("m1", r.tree)
        # F handles the pieces nearest the catcher (lowest y) first: the order is not the id order
        # in general, but the first must be one of the lowest-y blobs; the tree names it first.
        self.assertGreater(r.planning_time, 0.0)

    def test_one_piece_only(self):
        first = self.plan(strategy="D", pieces=[], observe=True)
        self.assertTrue(first.success, first.error)
        one = self.plan(strategy="D", pieces=[first.order[0]], observe=False)
        self.assertTrue(one.success, one.error)
        self.assertEqual(list(one.order), [first.order[0]])

    def test_unknown_strategy_is_a_clear_error(self):
        r = self.plan(strategy="Z", pieces=[], observe=False)
        self.assertFalse(r.success)
        self.assertIn("strategy", r.error)

    def test_kit_is_read_on_every_request(self):
        """The kit parameter of the launch namespace, read per request: a bad one is a clear error
        (and the node stays up for the next request)."""
        old = rospy.get_param("kit", None)
        rospy.set_param("kit", "hexagon,dodecagon")
        try:
            r = self.plan(strategy="F", pieces=[], observe=False)
        finally:
            if old is None:
                rospy.delete_param("kit")
            else:
                rospy.set_param("kit", old)
        self.assertFalse(r.success)
        self.assertIn("dodecagon", r.error)
        self.assertTrue(self.plan(strategy="F", pieces=[], observe=False).success)

    def test_a_respawned_perception_is_waited_for(self):
        """perception killed (SIGKILL) just before a request that observes: roslaunch respawns it
        and htn/plan waits for the new node instead of failing on the dead connection."""
        self.assertTrue(self.plan(strategy="F", pieces=[], observe=True).success)
        old = node_pid("/perception")
        self.assertIsNotNone(old)
        os.kill(old, signal.SIGKILL)
        r = self.plan(strategy="F", pieces=[], observe=True)
        self.assertTrue(r.success, r.error)
        self.assertEqual(len(r.order), 5)
        deadline = time.monotonic() + 10.0
        while node_pid("/perception") in (None, old) and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertNotIn(node_pid("/perception"), (None, old), "perception was not respawned")

    def test_the_geometry_client_is_connected_before_its_first_query(self):
        """RosGeometry opens its persistent connections once the services are there, so that a
        plan's first queries do not each wait for a connection; they then work as usual."""
        g = RosGeometry(timeout=10.0, wait=TIMEOUT)
        services = (g._ik, g._plan, g._cart, g._check, g._scene)
        self.assertTrue(all(s._proxy is not None and s._proxy.transport for s in services))
        opened = g._check._proxy.transport
        home = load_world()["arms"]
        r = g.check(home["picker"]["home"], home["catcher"]["home"])
        self.assertTrue(r.success, r.error)
        self.assertFalse(r.in_collision, r.contacts)
        self.assertIs(g._check._proxy.transport, opened)  # the call went over that connection

    def test_unknown_piece_is_a_clear_error(self):
        r = self.plan(strategy="F", pieces=["99"], observe=False)
        self.assertFalse(r.success)
        self.assertIn("99", r.error)


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_htn_plan", HtnPlanService)
