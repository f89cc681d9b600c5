#!/usr/bin/env python3
"""rostest client of the wam_driver node (see wam_driver.test), through a real cell's interfaces:
the arms' FollowJointTrajectory controllers, the GripperCommand, joint_states, the Kinect topics, and
the simulation's own services (ground truth to check against).

Joint configurations come from the reference IK on a local, ROS-free copy of the same world
(dual_arm_htn.sim.reference), so that this test does not depend on the motion planner.
"""

import math
import sys
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
import tf2_ros
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from tf2_msgs.msg import TFMessage

from dual_arm_htn.ros.calls import wait_until
from dual_arm_htn.ros.sim_client import SimClient
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim.world import World

ARRIVAL_TOLERANCE = 0.01  # rad
DURATION_TOLERANCE = 0.05  # relative
WAIT = 30.0  # wall s for any single wait
SCENARIO = "s1_five_pieces"
OPEN, CLOSED = 0.08, 0.0  # m: the gripper's gap


class TestWamDriver(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_wam_driver")
        cls.clock = None
        rospy.Subscriber("/clock", Clock, cls._clock)
        cls.sim = SimClient(timeout=WAIT)
        cls.local = World(SCENARIO, seed=0)

    @classmethod
    def _clock(cls, msg):
        cls.clock = msg.clock.to_sec()

    def setUp(self):
        res = self.sim.reset(SCENARIO, 0)
        self.assertTrue(res.success, res.error)
        self.local.reset(SCENARIO, 0)

    # --- helpers -----------------------------------------------------------------------------------
    def q(self, arm):
        return self.sim.q(arm)

    def move(self, arm, goal, vmax=1.0):
        res = self.sim.execute(
            self.local.arm_joints[arm], ref.joint_move(self.q(arm), goal, vmax=vmax)
        )
        self.assertTrue(res.success, res.error)
        self.local.set_joint_positions(arm, goal)
        # The joint states after the result are the end state.
        wait_until(lambda: np.abs(self.q(arm) - goal).max() <= ARRIVAL_TOLERANCE, 2.0)
        return res

    # --- tests -------------------------------------------------------------------------------------
    def test_joint_states_name_all_14_joints_latched_and_only_as_time_advances(self):
        msg = rospy.wait_for_message("joint_states", JointState, timeout=WAIT)  # a late subscriber
        self.assertEqual(
            msg.name, [f"{a}_joint_{i}" for a in ("picker", "catcher") for i in range(1, 8)]
        )
        self.assertEqual((len(msg.position), len(msg.velocity), len(msg.effort)), (14, 14, 14))
        home = np.array(self.local.world_cfg["arms"]["picker"]["home"])
        self.assertLess(np.abs(self.q("picker") - home).max(), 1e-3)
        stamps = []
        sub = rospy.Subscriber("joint_states", JointState, lambda m: stamps.append(m.header.stamp))
        try:
            time.sleep(1.0)  # idle: simulated time stands still, nothing new is published
            idle = list(stamps)
            self.move("picker", self.q("picker") + np.array([0.3, 0, 0, 0, 0, 0, 0]))
            time.sleep(0.2)
        finally:
            sub.unregister()
        self.assertLessEqual(len(idle), 1, idle)  # at most the latched one on connecting
        moving = stamps[len(idle) :]
        self.assertGreater(len(moving), 1)
        self.assertTrue(all(b > a for a, b in zip(moving, moving[1:])), "a stamp repeated")

    def test_trajectory_reaches_goal_on_time(self):
        start = self.q("picker")
        goal = start + np.array([0.4, 0.3, -0.3, -0.5, 0.3, 0.2, 0.5])
        pts = ref.joint_move(start, goal)
        c0 = self.clock
        res = self.sim.execute(self.local.arm_joints["picker"], pts)
        self.assertTrue(res.success, res.error)
        self.assertEqual(res.codes, {"picker": 0})
        self.assertLess(abs(res.duration - pts[-1][0]), DURATION_TOLERANCE * pts[-1][0])
        self.assertTrue(
            wait_until(lambda: np.abs(self.q("picker") - goal).max() <= ARRIVAL_TOLERANCE, 5.0),
            f"{self.q('picker')} vs {goal}",
        )
        # Simulated time advanced by the execution (and no more than a control tick of publishing lag).
        self.assertTrue(wait_until(lambda: self.clock - c0 >= res.duration - 0.01, 5.0))

    def test_tf_of_the_tool_matches_the_joint_states(self):
        """robot_state_publisher's TF of the joint states the driver publishes; the driver itself
        publishes no TF (no link, no piece)."""
        pubs, _, _ = rosgraph.Master("/test_wam_driver").getSystemState()
        for topic in ("/tf", "/tf_static"):
            self.assertEqual(dict(pubs).get(topic), ["/robot_state_publisher"], topic)
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        start = self.q("picker")
        goal = start + np.array([0.3, 0.4, 0.2, -0.4, 0.3, 0.2, 0.5])
        self.move("picker", goal)
        self.assertTrue(
            wait_until(lambda: buf.can_transform("world", "picker_tool", rospy.Time(0)), WAIT)
        )
        self.assertTrue(
            wait_until(
                lambda: buf.can_transform("world", "kinect_rgb_optical_frame", rospy.Time(0)), WAIT
            )
        )

        def error():
            t = buf.lookup_transform("world", "picker_tool", rospy.Time(0)).transform.translation
            self.local.set_joint_positions("picker", self.q("picker"))
            want = self.local.tool_pose("picker")[:3, 3]
            return float(np.linalg.norm(np.array([t.x, t.y, t.z]) - want))

        self.assertTrue(wait_until(lambda: error() < 1e-3, 5.0), error())

    def test_no_transform_is_published_twice_with_one_stamp(self):
        """Idle, moving and across a reset, /tf never repeats a (frame, stamp) pair: a repeat is what
        makes every tf2 listener print TF_REPEATED_DATA."""
        seen, repeats = set(), []

        def on_tf(msg):
            for t in msg.transforms:
                key = (t.child_frame_id, t.header.stamp.to_nsec())
                if key in seen:
                    repeats.append(key)
                seen.add(key)

        sub = rospy.Subscriber("/tf", TFMessage, on_tf)
        try:
            time.sleep(1.0)
            self.move("picker", self.q("picker") + np.array([0.3, 0, 0, 0, 0, 0, 0]))
            time.sleep(0.5)
            self.assertTrue(self.sim.reset(SCENARIO, 0).success)
            time.sleep(1.0)
        finally:
            sub.unregister()
        self.assertGreater(len(seen), 7)
        self.assertEqual(repeats, [])

    def test_dual_arm_trajectory(self):
        names = self.local.arm_joints["picker"] + self.local.arm_joints["catcher"]
        start = np.concatenate([self.q("picker"), self.q("catcher")])
        goal = start + np.array([0.3, 0.2, 0, -0.3, 0, 0, 0, -0.3, 0.2, 0, -0.3, 0, 0, 0])
        res = self.sim.execute(names, ref.joint_move(start, goal))
        self.assertTrue(res.success, res.error)
        self.assertEqual(res.codes, {"picker": 0, "catcher": 0})
        self.assertTrue(
            wait_until(
                lambda: np.abs(np.concatenate([self.q("picker"), self.q("catcher")]) - goal).max()
                <= ARRIVAL_TOLERANCE,
                5.0,
            )
        )

    def grasp(self, pid):
        pre, q = ref.grasp_configs(self.local, pid)
        self.move("picker", pre)
        self.move("picker", q, vmax=0.3)
        res = self.sim.gripper(CLOSED, max_effort=20.0)
        # Held: the fingers stalled at the piece's width, pressing with the effort asked for.
        self.assertTrue(res.stalled and not res.reached_goal, res)
        self.assertGreater(res.position, 0.01)
        self.assertLess(res.position, OPEN)
        self.assertEqual(res.effort, 20.0)
        self.assertEqual(self.sim.world_state().held, pid)
        self.move("picker", pre, vmax=0.3)
        self.move("picker", np.array(self.local.world_cfg["arms"]["picker"]["home"]))

    def insert_at(self, shape):
        qc = ref.show_cavity_config(self.local, shape)
        self.assertIsNotNone(qc)
        self.move("catcher", qc)
        pre, q = ref.insert_configs(self.local, shape)
        self.move("picker", pre)
        self.move("picker", q, vmax=0.3)
        res = self.sim.gripper(OPEN)
        # The result says the fingers opened, never what became of the piece.
        self.assertTrue(res.reached_goal and not res.stalled, res)
        self.assertAlmostEqual(res.position, OPEN)
        return res

    def test_grasp_and_insert_the_right_piece(self):
        pid = "1"  # the octagram
        self.grasp(pid)
        self.insert_at("octagram")
        st = self.sim.world_state()
        self.assertTrue(st.success)
        self.assertEqual((st.inserted, st.mistakes, st.held), (1, 0, ""))
        self.assertTrue([p.inserted for p in st.pieces if p.id == pid][0])

    def test_wrong_cavity_counts_a_mistake(self):
        pid = "1"  # the octagram, at the hexagon's cavity
        self.grasp(pid)
        self.insert_at("hexagon")
        st = self.sim.world_state()
        self.assertEqual((st.inserted, st.mistakes), (0, 1))
        piece = [p for p in st.pieces if p.id == pid][0]
        self.assertFalse(piece.inserted)
        self.assertLess(abs(piece.pose.position.z - 0.70), 0.01)  # back on the table

    def test_images_have_the_right_size_and_encoding(self):
        msgs = {}
        for topic, cls in (
            ("kinect/rgb/image_raw", Image),
            ("kinect/depth/image_raw", Image),
            ("kinect/rgb/camera_info", CameraInfo),
        ):
            msgs[topic] = rospy.wait_for_message(topic, cls, timeout=WAIT)
        rgb, depth, info = (
            msgs["kinect/rgb/image_raw"],
            msgs["kinect/depth/image_raw"],
            msgs["kinect/rgb/camera_info"],
        )
        self.assertEqual(
            (rgb.width, rgb.height, rgb.encoding, len(rgb.data)), (640, 480, "rgb8", 640 * 480 * 3)
        )
        self.assertEqual(
            (depth.width, depth.height, depth.encoding, len(depth.data)),
            (640, 480, "32FC1", 640 * 480 * 4),
        )
        self.assertEqual(rgb.header.frame_id, "kinect_rgb_optical_frame")
        self.assertEqual((info.width, info.height), (640, 480))
        fy = 240 / math.tan(math.radians(43.0) / 2)
        self.assertAlmostEqual(info.K[4], fy, places=3)
        d = np.frombuffer(depth.data, dtype="<f4").reshape(480, 640)
        # The table's centre (0.5, 0, 0.70) is 1.6 m below the camera at (0.5, 0.2, 2.3), 0.2 m to
        # the image's right (+u is world -y): u = 319.5 + fx * 0.2 / 1.6.
        u = int(round(319.5 + fy * 0.2 / 1.6))
        self.assertAlmostEqual(float(np.median(d[235:245, u - 5 : u + 5])), 1.6, delta=0.01)

    def test_time_stands_still_while_idle(self):
        self.assertTrue(wait_until(lambda: self.clock is not None, WAIT))
        c0 = self.clock
        time.sleep(0.5)
        self.assertEqual(self.clock, c0)
        r = self.sim.reset("no_such_scenario", 0)
        self.assertFalse(r.success)
        self.assertIn("unknown scenario", r.error)
        self.assertTrue(self.sim.world_state().success)

    def test_clock_flows_while_moving_and_the_driver_is_its_only_source(self):
        """/clock keeps coming at a wall rate while the robot moves (a message every
        ``clock_period`` wall seconds, monotonic), and the driver, its publisher, does not
        subscribe to it (its rospy time is set where it publishes)."""
        stamps = []
        sub = rospy.Subscriber("/clock", Clock, lambda m: stamps.append(m.clock.to_sec()))
        try:
            q0 = self.q("picker")
            goal = q0 + np.array([0.6, 0.5, -0.4, -0.6, 0.4, 0.3, 0.6])
            pts = ref.joint_move(q0, goal)
            t = time.perf_counter()
            res = self.sim.execute(self.local.arm_joints["picker"], pts)
            wall = time.perf_counter() - t
            self.assertTrue(res.success, res.error)
        finally:
            sub.unregister()
        moving = [s for s in stamps if s > 0]
        # 100 Hz of wall time (clock_period 0.01) for the execution's wall time, give or take.
        self.assertGreater(len(moving), 0.4 * wall / 0.01, (len(moving), wall))
        self.assertTrue(all(b >= a for a, b in zip(moving, moving[1:])), "clock went backwards")
        pubs, subs, _ = rosgraph.Master("/test_wam_driver").getSystemState()
        clock_subs = dict(subs).get("/clock", [])
        clock_pubs = dict(pubs).get("/clock", [])
        self.assertEqual(clock_pubs, ["/wam_driver"])
        self.assertNotIn("/wam_driver", clock_subs)


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_wam_driver", TestWamDriver, sys.argv)
