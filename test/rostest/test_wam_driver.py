#!/usr/bin/env python3
"""rostest client of the wam_driver node (see wam_driver.test).

Joint configurations come from PyBullet IK on a local, ROS-free copy of the same world
(dual_arm_htn.sim.reference), so that this test does not depend on the motion planner.
"""

import math
import sys
import threading
import time
import unittest

import actionlib
import numpy as np
import rosgraph
import rospy
import rostest
import tf2_ros
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from dual_arm_htn.msg import ExecuteTrajectoryAction, ExecuteTrajectoryGoal
from dual_arm_htn.ros.calls import Service, wait_until
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim.world import World
from dual_arm_htn.srv import Dwell, Gripper, ResetSim, WorldState

ARRIVAL_TOLERANCE = 0.01  # rad
DURATION_TOLERANCE = 0.05  # relative
WAIT = 30.0  # wall s for any single wait
SCENARIO = "s1_five_pieces"


class TestWamDriver(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_wam_driver")
        cls.joints = {}
        cls.clock = None
        cls.lock = threading.Lock()
        rospy.Subscriber("picker/joint_states", JointState, cls._js, "picker")
        rospy.Subscriber("catcher/joint_states", JointState, cls._js, "catcher")
        rospy.Subscriber("/clock", Clock, cls._clock)
        cls.gripper = Service("picker/gripper", Gripper, timeout=WAIT)
        cls.reset = Service("sim/reset", ResetSim, timeout=WAIT)
        cls.state = Service("sim/world_state", WorldState, timeout=WAIT)
        cls.dwell = Service("sim/dwell", Dwell, timeout=WAIT)
        for s in (cls.gripper, cls.reset, cls.state, cls.dwell):
            s.wait(WAIT)
        cls.client = actionlib.SimpleActionClient("execute_trajectory", ExecuteTrajectoryAction)
        assert wait_until(
            lambda: cls.client.wait_for_server(rospy.Duration(0.05)), WAIT
        ), "no action server"
        cls.local = World(SCENARIO, seed=0)

    @classmethod
    def _js(cls, msg, arm):
        with cls.lock:
            cls.joints[arm] = msg

    @classmethod
    def _clock(cls, msg):
        cls.clock = msg.clock.to_sec()

    def setUp(self):
        res = self.reset(SCENARIO, 0)
        self.assertTrue(res.success, res.error)
        self.local.reset(SCENARIO, 0)

    # --- helpers -----------------------------------------------------------------------------------
    def q(self, arm):
        with self.lock:
            msg = self.joints[arm]
        return np.array(msg.position)

    def execute(self, arm, points, names=None):
        traj = JointTrajectory()
        traj.joint_names = names or self.local.arm_joints[arm]
        for t, q, v in points:
            traj.points.append(
                JointTrajectoryPoint(
                    positions=list(q),
                    velocities=list(v) if v is not None else [],
                    time_from_start=rospy.Duration.from_sec(t),
                )
            )
        self.client.send_goal(ExecuteTrajectoryGoal(trajectory=traj))
        done = wait_until(
            lambda: self.client.get_state()
            not in (actionlib.GoalStatus.PENDING, actionlib.GoalStatus.ACTIVE),
            WAIT,
        )
        self.assertTrue(done, "no result in time")
        wait_until(lambda: self.client.get_result() is not None, WAIT)
        return self.client.get_result()

    def move(self, arm, goal, vmax=1.0):
        start = self.q(arm)
        res = self.execute(arm, ref.joint_move(start, goal, vmax=vmax))
        self.assertTrue(res.success, res.error)
        self.local.set_joint_positions(arm, goal)
        # The joint states after the result are the end state.
        wait_until(lambda: np.abs(self.q(arm) - goal).max() <= ARRIVAL_TOLERANCE, 2.0)
        return res

    # --- tests -------------------------------------------------------------------------------------
    def test_both_joint_state_topics_publish(self):
        for arm in ("picker", "catcher"):
            self.assertTrue(wait_until(lambda arm=arm: arm in self.joints, WAIT), arm)
            msg = self.joints[arm]
            self.assertEqual(msg.name, [f"{arm}_joint_{i}" for i in range(1, 8)])
            self.assertEqual(len(msg.position), 7)
        home = np.array(self.local.world_cfg["arms"]["picker"]["home"])
        self.assertLess(np.abs(self.q("picker") - home).max(), 1e-3)

    def test_trajectory_reaches_goal_on_time(self):
        start = self.q("picker")
        goal = start + np.array([0.4, 0.3, -0.3, -0.5, 0.3, 0.2, 0.5])
        pts = ref.joint_move(start, goal)
        c0 = self.clock
        res = self.execute("picker", pts)
        self.assertTrue(res.success, res.error)
        self.assertLess(abs(res.duration - pts[-1][0]), DURATION_TOLERANCE * pts[-1][0])
        self.assertTrue(
            wait_until(lambda: np.abs(self.q("picker") - goal).max() <= ARRIVAL_TOLERANCE, 5.0),
            f"{self.q('picker')} vs {goal}",
        )
        # Simulated time advanced by the execution (and no more than a control tick of publishing lag).
        self.assertTrue(wait_until(lambda: self.clock - c0 >= res.duration - 0.01, 5.0))

    def test_tf_of_the_tool_matches_the_joint_states(self):
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        start = self.q("picker")
        goal = start + np.array([0.3, 0.4, 0.2, -0.4, 0.3, 0.2, 0.5])
        self.move("picker", goal)
        self.assertTrue(
            wait_until(lambda: buf.can_transform("world", "picker_tool", rospy.Time(0)), WAIT)
        )
        self.assertTrue(
            wait_until(lambda: buf.can_transform("world", "piece_0", rospy.Time(0)), WAIT)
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

    def test_dual_arm_trajectory(self):
        names = self.local.arm_joints["picker"] + self.local.arm_joints["catcher"]
        start = np.concatenate([self.q("picker"), self.q("catcher")])
        goal = start + np.array([0.3, 0.2, 0, -0.3, 0, 0, 0, -0.3, 0.2, 0, -0.3, 0, 0, 0])
        res = self.execute(None, ref.joint_move(start, goal), names=names)
        self.assertTrue(res.success, res.error)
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
        res = self.gripper("close")
        self.assertTrue(res.success, res.error)
        self.assertEqual(res.held, pid)
        self.move("picker", pre, vmax=0.3)
        self.move("picker", np.array(self.local.world_cfg["arms"]["picker"]["home"]))

    def insert_at(self, shape):
        qc = ref.show_cavity_config(self.local, shape)
        self.assertIsNotNone(qc)
        self.move("catcher", qc)
        pre, q = ref.insert_configs(self.local, shape)
        self.move("picker", pre)
        self.move("picker", q, vmax=0.3)
        return self.gripper("open")

    def test_grasp_and_insert_the_right_piece(self):
        pid = "1"  # the octagram
        self.grasp(pid)
        res = self.insert_at("octagram")
        self.assertTrue(res.success, res.error)
        self.assertEqual(res.inserted, pid)
        self.assertFalse(res.mistake)
        st = self.state()
        self.assertTrue(st.success)
        self.assertEqual((st.inserted, st.mistakes, st.held), (1, 0, ""))
        self.assertTrue([p.inserted for p in st.pieces if p.id == pid][0])

    def test_wrong_cavity_counts_a_mistake(self):
        pid = "1"  # the octagram, at the hexagon's cavity
        self.grasp(pid)
        res = self.insert_at("hexagon")
        self.assertTrue(res.success, res.error)
        self.assertTrue(res.mistake)
        self.assertEqual(res.inserted, "")
        st = self.state()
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

    def test_bad_requests_get_clear_errors_and_the_node_stays_up(self):
        res = self.execute(
            "picker",
            [(1.0, [0.0] * 7, None)],
            names=["picker_joint_%d" % i for i in range(1, 7)] + ["elbow"],
        )
        self.assertFalse(res.success)
        self.assertIn("unknown joint", res.error)
        res = self.execute("picker", [(1.0, [0.0] * 6, None)])
        self.assertFalse(res.success)
        self.assertIn("expected 7", res.error)
        res = self.execute("picker", [(1.0, [float("nan")] * 7, None)])
        self.assertFalse(res.success)
        self.assertIn("finite", res.error)
        res = self.execute("picker", [(1.0, [0.0, 0, 0, 3.5, 0, 0, 0], None)])
        self.assertFalse(res.success)
        self.assertIn("limits", res.error)
        g = self.gripper("pinch")
        self.assertFalse(g.success)
        self.assertIn("unknown gripper command", g.error)
        r = self.reset("no_such_scenario", 0)
        self.assertFalse(r.success)
        self.assertIn("unknown scenario", r.error)
        d = self.dwell(-2.0)
        self.assertFalse(d.success)
        self.assertTrue(self.state().success)

    def test_time_stands_still_while_idle_and_dwell_advances_it(self):
        self.assertTrue(wait_until(lambda: self.clock is not None, WAIT))
        c0 = self.clock
        time.sleep(0.5)
        self.assertEqual(self.clock, c0)
        d = self.dwell(2.0)
        self.assertTrue(d.success, d.error)
        self.assertTrue(wait_until(lambda: abs(self.clock - c0 - 2.0) < 0.01, 5.0), self.clock - c0)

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
            res = self.execute("picker", pts)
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
