#!/usr/bin/env python3
"""rostest client of the motion_planner node (see motion_planner.test)."""

import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Pose
from sensor_msgs.msg import JointState

from dual_arm_htn.msg import SceneObject
from dual_arm_htn.ros.sim_client import SimClient
from dual_arm_htn.srv import CheckState, ComputeIK, PlanCartesian, PlanMotion, UpdateScene

WAIT = 20.0  # wall s for any single wait
ARRIVAL_TOLERANCE = 0.02  # rad
HOME = [0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0]  # config/world.yaml
REACH_OUT = [0.0, 1.45, 0.0, 0.1, 0.0, 0.0, 0.0]  # both arms stretched towards each other


def tool_down(x, y, z):
    """A tool pose pointing straight down (tool z = world -z) at (x, y, z)."""
    p = Pose()
    p.position.x, p.position.y, p.position.z = x, y, z
    p.orientation.x, p.orientation.w = 1.0, 0.0  # 180 deg about x
    return p


class TestMotionPlanner(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_motion_planner")
        cls.srv = {}
        for name, kind in [
            ("compute_ik", ComputeIK),
            ("plan", PlanMotion),
            ("plan_cartesian", PlanCartesian),
            ("check_state", CheckState),
            ("update_scene", UpdateScene),
        ]:
            rospy.wait_for_service("motion/" + name, timeout=WAIT)
            cls.srv[name] = rospy.ServiceProxy("motion/" + name, kind, persistent=True)
        cls.joints = {}
        cls.lock = threading.Lock()
        rospy.Subscriber("joint_states", JointState, cls._joints)

    @classmethod
    def _joints(cls, msg):
        with cls.lock:
            q = dict(zip(msg.name, msg.position))
            for arm in ("picker", "catcher"):
                cls.joints[arm] = [q[f"{arm}_joint_{i}"] for i in range(1, 8)]

    def wait_for(self, cond, timeout=WAIT):
        end = time.time() + timeout
        while time.time() < end:
            if cond():
                return True
            time.sleep(0.05)
        return False

    def test_ik_round_trip_and_errors(self):
        res = self.srv["compute_ik"](
            arm="picker",
            pose=tool_down(0.5, 0.25, 0.815),
            seed=HOME,
            timeout=0.0,
            avoid_collisions=True,
            other_joints=[],
        )
        self.assertTrue(res.success, res.error)
        self.assertEqual(len(res.joints), 7)
        bad = self.srv["compute_ik"](
            arm="left",
            pose=tool_down(0.5, 0.25, 0.8),
            seed=[],
            timeout=0.0,
            avoid_collisions=False,
            other_joints=[],
        )
        self.assertFalse(bad.success)
        self.assertIn("unknown arm", bad.error)
        far = self.srv["compute_ik"](
            arm="catcher",
            pose=tool_down(3.0, 0.0, 1.0),
            seed=[],
            timeout=0.0,
            avoid_collisions=False,
            other_joints=[],
        )
        self.assertFalse(far.success)
        self.assertIn("out of reach", far.error)
        zero_q = tool_down(0.5, 0.25, 0.8)
        zero_q.orientation.x = 0.0
        self.assertFalse(
            self.srv["compute_ik"](
                arm="picker",
                pose=zero_q,
                seed=[],
                timeout=0.0,
                avoid_collisions=False,
                other_joints=[],
            ).success
        )

    def test_check_state_names_the_colliding_links(self):
        free = self.srv["check_state"](picker_joints=[], catcher_joints=[])
        self.assertTrue(free.success, free.error)
        self.assertFalse(free.in_collision)
        hit = self.srv["check_state"](picker_joints=REACH_OUT, catcher_joints=REACH_OUT)
        self.assertTrue(hit.success)
        self.assertTrue(hit.in_collision)
        self.assertTrue(any("picker_" in c and "catcher_" in c for c in hit.contacts), hit.contacts)
        self.assertFalse(
            self.srv["check_state"](picker_joints=[0.0] * 6, catcher_joints=[]).success
        )

    def test_plan_bad_requests(self):
        cases = [
            (dict(arm="both", start=HOME, goal=HOME), "expected 14"),
            (dict(arm="picker", start=HOME[:6] + [float("nan")], goal=HOME), "finite"),
            (dict(arm="picker", start=HOME, goal=HOME[:3] + [9.0] + HOME[4:]), "outside"),
            (dict(arm="picker", start=HOME, goal=HOME, time_limit=-1.0), "time_limit"),
            (
                dict(arm="picker", start=HOME, goal=REACH_OUT, other_joints=REACH_OUT),
                "goal in collision",
            ),
            (dict(arm="arm3", start=HOME, goal=HOME), "unknown arm"),
        ]
        for kwargs, text in cases:
            res = self.srv["plan"](**kwargs)
            self.assertFalse(res.success, kwargs)
            self.assertIn(text, res.error)

    def test_scene_pieces_cache_and_cartesian(self):
        piece = SceneObject(id="7", shape="hexagon", colour="green")
        piece.pose.position.x, piece.pose.position.y, piece.pose.position.z = 0.5, 0.25, 0.70
        piece.pose.orientation.w = 1.0
        up = self.srv["update_scene"](
            pieces=[piece], held="", held_shape="", held_colour="", held_pose_in_tool=Pose()
        )
        self.assertTrue(up.success, up.error)
        bad = self.srv["update_scene"](
            pieces=[SceneObject(id="8", shape="blob", colour="")],
            held="",
            held_shape="",
            held_colour="",
            held_pose_in_tool=Pose(),
        )
        self.assertFalse(bad.success)
        self.assertIn("unknown shape", bad.error)
        pre = tool_down(0.5, 0.25, 0.715 + 0.10)
        a = self.srv["plan"](
            arm="picker", start=HOME, goal=[], goal_poses=[pre], other_joints=[], time_limit=0.0
        )
        self.assertTrue(a.success, a.error)
        self.assertFalse(a.cached)
        b = self.srv["plan"](
            arm="picker", start=HOME, goal=[], goal_poses=[pre], other_joints=[], time_limit=0.0
        )
        self.assertTrue(b.cached)
        self.assertAlmostEqual(a.duration, b.duration)
        at = list(a.trajectory.points[-1].positions)
        grasp = tool_down(0.5, 0.25, 0.715)
        # The open fingers straddle the hexagon: the line down and back up is free even with the
        # piece checked.
        line = self.srv["plan_cartesian"](
            arm="picker",
            start=at,
            waypoints=[grasp, pre],
            other_joints=[],
            max_step=0.0,
            check_collisions=True,
        )
        self.assertTrue(line.success, line.error)
        self.assertEqual(line.fraction, 1.0)
        # Into the table: blocked part of the way, with the share achieved.
        blocked = self.srv["plan_cartesian"](
            arm="picker",
            start=at,
            waypoints=[tool_down(0.5, 0.25, 0.60)],
            other_joints=[],
            max_step=0.0,
            check_collisions=False,
        )
        self.assertFalse(blocked.success)
        self.assertGreater(blocked.fraction, 0.0)
        self.assertLess(blocked.fraction, 1.0)
        self.assertIn("collision", blocked.error)
        up2 = self.srv["update_scene"](
            pieces=[], held="", held_shape="", held_colour="", held_pose_in_tool=Pose()
        )
        self.assertGreater(up2.scene_version, up.scene_version)

    def test_planned_dual_arm_trajectory_executes_to_the_goal(self):
        self.assertTrue(self.wait_for(lambda: len(self.joints) == 2), "no joint states")
        with self.lock:
            start = self.joints["picker"] + self.joints["catcher"]
        goal = [0.3, -1.2, 0.2, 2.2, 0.0, 0.6, 0.0] + [-0.3, -1.0, -0.2, 2.0, 0.1, 0.5, 0.3]
        res = self.srv["plan"](
            arm="both", start=start, goal=goal, goal_poses=[], other_joints=[], time_limit=2.0
        )
        self.assertTrue(res.success, res.error)
        self.assertEqual(len(res.trajectory.joint_names), 14)
        # As the executive does: one FollowJointTrajectory goal per arm with a shared stamp.
        points = [
            (p.time_from_start.to_sec(), p.positions, p.velocities) for p in res.trajectory.points
        ]
        result = SimClient(timeout=WAIT).execute(res.trajectory.joint_names, points)
        self.assertTrue(result.success, result.error)

        def arrived():
            with self.lock:
                now = self.joints["picker"] + self.joints["catcher"]
            return max(abs(a - b) for a, b in zip(now, goal)) < ARRIVAL_TOLERANCE

        self.assertTrue(self.wait_for(arrived, 5.0))
        with self.lock:
            p, c = self.joints["picker"], self.joints["catcher"]
        self.assertFalse(self.srv["check_state"](picker_joints=p, catcher_joints=c).in_collision)


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_motion_planner", TestMotionPlanner, sys.argv)
