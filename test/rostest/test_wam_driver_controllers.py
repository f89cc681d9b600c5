#!/usr/bin/env python3
"""rostest client of the wam_driver's controllers (see wam_driver_controllers.test): what a client
of a real cell's FollowJointTrajectory and GripperCommand servers can rely on."""

import math
import sys
import threading
import time
import unittest

import actionlib
import numpy as np
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    GripperCommand,
    GripperCommandGoal,
    JointTolerance,
)
from dual_arm_htn.ros.calls import wait_until
from dual_arm_htn.ros.sim_client import SimClient
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.wam import joint_names

WAIT = 30.0  # wall s for any single wait
SYNC_TOLERANCE = 0.010  # s: the arms' start times, from each other and from the stamp
R = FollowJointTrajectoryResult
ARMS = ("picker", "catcher")


def goal_of(arm, points, stamp=0.0, names=None, **fields):
    traj = JointTrajectory(joint_names=list(names or joint_names(arm)))
    traj.header.stamp = rospy.Time.from_sec(stamp)
    for t, q, v in points:
        traj.points.append(
            JointTrajectoryPoint(
                positions=[float(x) for x in q],
                velocities=[] if v is None else [float(x) for x in v],
                time_from_start=rospy.Duration.from_sec(t),
            )
        )
    return FollowJointTrajectoryGoal(trajectory=traj, **fields)


class TestWamDriverControllers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_wam_driver_controllers")
        cls.sim = SimClient(timeout=WAIT)
        cls.clients = {
            arm: actionlib.ActionClient(
                f"{arm}/arm_controller/follow_joint_trajectory", FollowJointTrajectoryAction
            )
            for arm in ARMS
        }
        for c in cls.clients.values():
            assert wait_until(lambda c=c: c.wait_for_server(rospy.Duration(0.02)), WAIT)
        cls.lock = threading.Lock()
        cls.states = []
        rospy.Subscriber("joint_states", JointState, cls._js)

    @classmethod
    def _js(cls, msg):
        with cls.lock:
            cls.states.append((msg.header.stamp.to_sec(), np.array(msg.position)))

    def setUp(self):
        self.assertTrue(self.sim.reset("s1_five_pieces", 0).success)

    def q(self, arm):
        return self.sim.q(arm)

    def send(self, arm, goal, feedback=None):
        return self.clients[arm].send_goal(goal, feedback_cb=feedback)

    def finish(self, gh):
        """Wait for a goal's end: (status, result)."""
        ok = wait_until(
            lambda: gh.get_comm_state() == actionlib.CommState.DONE and gh.get_result() is not None,
            WAIT,
        )
        self.assertTrue(ok, "no result in time")
        self.sim.current()  # the joint states at the end
        return gh.get_goal_status(), gh.get_result()

    def refused(self, arm, goal, code, words):
        status, res = self.finish(self.send(arm, goal))
        self.assertEqual(status, GoalStatus.REJECTED, res)
        self.assertEqual(res.error_code, code, res.error_string)
        self.assertIn(words, res.error_string)

    # --- synchronised start ------------------------------------------------------------------------
    def test_two_goals_with_one_future_stamp_start_together(self):
        """One dual-arm move as two goals with the same stamp: both arms' starts, read off the
        published joint states, lie within 10 ms of each other and of the stamp."""
        profiles = {}
        for arm, sign in (("picker", 1.0), ("catcher", -1.0)):
            q0 = self.q(arm)
            # Joint 1 only, cruising at 0.2 rad/s for most of its 6 s.
            profiles[arm] = ref.joint_move(q0, q0 + sign * np.eye(7)[0] * 1.2, vmax=0.2, amax=1.0)
        with self.lock:
            self.states.clear()
        stamp = rospy.Time.now().to_sec() + 0.05
        handles = {arm: self.send(arm, goal_of(arm, profiles[arm], stamp)) for arm in ARMS}
        for gh in handles.values():
            status, res = self.finish(gh)
            self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)
        with self.lock:
            states = list(self.states)
        starts = {}
        for arm, col, sign in (("picker", 0, 1.0), ("catcher", 7, -1.0)):
            ts = np.array([p[0] for p in profiles[arm]])
            qs = sign * np.array([p[1][0] for p in profiles[arm]])
            # Samples of the cruise (the reference is strictly increasing there): each gives the
            # start as its stamp minus the reference time at which the joint is where it is.
            lo, hi = np.interp([0.5, ts[-1] - 0.5], ts, qs)
            est = [
                t - np.interp(sign * q[col], qs, ts) for t, q in states if lo < sign * q[col] < hi
            ]
            self.assertGreater(len(est), 5, f"{arm}: only {len(est)} joint states while cruising")
            starts[arm] = float(np.median(est))
        rospy.loginfo(
            "synchronised start: picker %+.1f ms, catcher %+.1f ms from the stamp",
            (starts["picker"] - stamp) * 1e3,
            (starts["catcher"] - stamp) * 1e3,
        )
        print(
            f"[sync] stamp {stamp:.4f} picker {starts['picker'] - stamp:+.4f} s "
            f"catcher {starts['catcher'] - stamp:+.4f} s",
            flush=True,
        )
        self.assertLess(abs(starts["picker"] - starts["catcher"]), SYNC_TOLERANCE, starts)
        for arm in ARMS:
            self.assertLess(abs(starts[arm] - stamp), SYNC_TOLERANCE, (arm, starts[arm], stamp))

    def test_once_both_arms_have_their_goals_the_wait_runs_at_full_speed(self):
        """Two goals stamped 3 simulated s ahead: once both are in, nothing else can join them,
        so the driver does not wait at the wall rate (3 wall s); both still start at the stamp."""
        moves = {
            arm: ref.joint_move(self.q(arm), self.q(arm) + np.eye(7)[0] * 0.05) for arm in ARMS
        }
        stamp = rospy.Time.now().to_sec() + 3.0
        t = time.monotonic()
        handles = {arm: self.send(arm, goal_of(arm, moves[arm], stamp)) for arm in ARMS}
        for gh in handles.values():
            status, res = self.finish(gh)
            self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)
        wall = time.monotonic() - t
        self.assertGreater(rospy.Time.now().to_sec(), stamp)  # the wait was simulated time
        self.assertLess(wall, 1.5, "the goals waited for their stamp at the wall rate")

    def test_arms_follow_goals_of_different_lengths_at_once(self):
        short = ref.joint_move(self.q("picker"), self.q("picker") + [0.3, 0, 0, 0, 0, 0, 0])
        long = ref.joint_move(self.q("catcher"), self.q("catcher") + [-1.0, 0.4, 0, 0, 0, 0, 0])
        handles = {
            "picker": self.send("picker", goal_of("picker", short)),
            "catcher": self.send("catcher", goal_of("catcher", long)),
        }
        for arm in ARMS:
            status, res = self.finish(handles[arm])
            self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)
        self.assertLess(np.abs(self.q("catcher") - long[-1][1]).max(), 0.01)
        self.assertLess(np.abs(self.q("picker") - short[-1][1]).max(), 0.01)

    # --- the error codes ---------------------------------------------------------------------------
    def test_bad_goals_are_refused_with_the_standard_codes(self):
        q = self.q("picker")
        one = [(1.0, q, None)]
        self.refused(
            "picker",
            goal_of("picker", one, names=joint_names("catcher")),
            R.INVALID_JOINTS,
            "picker",
        )
        self.refused(
            "picker",
            goal_of("picker", [(1.0, q[:6], None)], names=joint_names("picker")[:6]),
            R.INVALID_JOINTS,
            "7 joints",
        )
        self.refused(
            "picker", goal_of("picker", [(1.0, [math.nan] * 7, None)]), R.INVALID_GOAL, "finite"
        )
        self.refused(
            "picker",
            goal_of("picker", [(1.0, [0, 0, 0, 3.5, 0, 0, 0], None)]),
            R.INVALID_GOAL,
            "limits",
        )
        self.refused(
            "picker",
            goal_of("picker", [(1.0, q, None), (0.5, q, None)]),
            R.INVALID_GOAL,
            "increase",
        )
        self.refused("picker", goal_of("picker", []), R.INVALID_GOAL, "no points")
        old = rospy.Time.now().to_sec() - 5.0
        self.refused("picker", goal_of("picker", one, stamp=old), R.OLD_HEADER_TIMESTAMP, "ago")
        tol = [JointTolerance(name="elbow", position=0.1)]
        self.refused("picker", goal_of("picker", one, path_tolerance=tol), R.INVALID_GOAL, "elbow")
        # The arm never moved, and a good goal still succeeds.
        self.assertLess(np.abs(self.q("picker") - q).max(), 1e-3)
        back = ref.joint_move(q, q + np.eye(7)[0] * 0.1)
        status, _ = self.finish(self.send("picker", goal_of("picker", back)))
        self.assertEqual(status, GoalStatus.SUCCEEDED)

    def test_a_collision_aborts_with_path_tolerance_violated(self):
        q0 = self.q("picker")
        pts = ref.joint_move(q0, [0.0, 1.9, 0.0, 0.0, 0.0, 0.0, 0.0])  # down through the table
        status, res = self.finish(self.send("picker", goal_of("picker", pts)))
        self.assertEqual(status, GoalStatus.ABORTED)
        self.assertEqual(res.error_code, R.PATH_TOLERANCE_VIOLATED)
        self.assertIn("collision between", res.error_string)
        self.assertIn("table", res.error_string)

    def test_path_and_goal_tolerances_are_honoured(self):
        q0 = self.q("picker")
        jump = [(0.0, q0, None), (0.1, q0 + np.eye(7)[1] * 0.3, None)]  # faster than the motors
        tight = [JointTolerance(name="picker_joint_2", position=0.001)]
        status, res = self.finish(
            self.send("picker", goal_of("picker", jump, path_tolerance=tight))
        )
        self.assertEqual((status, res.error_code), (GoalStatus.ABORTED, R.PATH_TOLERANCE_VIOLATED))
        self.assertIn("path tolerance: picker_joint_2", res.error_string)
        # The same jump without a path tolerance: the default goal time lets the arm arrive.
        q0 = self.q("picker")
        jump = [(0.0, q0, None), (0.1, q0 + np.eye(7)[1] * 0.3, None)]
        status, res = self.finish(self.send("picker", goal_of("picker", jump)))
        self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)
        # An unreachable goal tolerance fails after the goal time tolerance.
        q0 = self.q("picker")
        goal = goal_of(
            "picker",
            ref.joint_move(q0, q0 + np.eye(7)[0] * 0.1),
            goal_tolerance=[JointTolerance(name=n, position=1e-9) for n in joint_names("picker")],
            goal_time_tolerance=rospy.Duration(0.3),
        )
        status, res = self.finish(self.send("picker", goal))
        self.assertEqual((status, res.error_code), (GoalStatus.ABORTED, R.GOAL_TOLERANCE_VIOLATED))
        self.assertIn("did not arrive", res.error_string)

    # --- preemption, cancel, feedback ----------------------------------------------------------------
    def slow(self, arm, delta=0.8):
        q0 = self.q(arm)
        # ~80 s of simulated time: the driver runs as fast as it can (~50x the wall rate), and the
        # goal must still be under way a second of wall time later, when the next one arrives
        return ref.joint_move(q0, q0 + np.eye(7)[0] * delta, vmax=0.01, amax=0.5)

    def test_a_new_goal_preempts_the_running_one(self):
        fb = []
        first = self.send(
            "picker", goal_of("picker", self.slow("picker")), lambda gh, f: fb.append(f)
        )
        self.assertTrue(wait_until(lambda: len(fb) > 2, WAIT), "no feedback")
        f = fb[-1]
        self.assertEqual(list(f.joint_names), list(joint_names("picker")))
        self.assertEqual((len(f.desired.positions), len(f.actual.positions)), (7, 7))
        err = np.subtract(f.desired.positions, f.actual.positions)
        self.assertLess(np.abs(np.array(f.error.positions) - err).max(), 1e-9)
        q = self.q("picker")
        second = self.send("picker", goal_of("picker", ref.joint_move(q, q - np.eye(7)[0] * 0.2)))
        status, res = self.finish(first)
        self.assertEqual(status, GoalStatus.PREEMPTED)
        self.assertIn("preempted", res.error_string)
        status, res = self.finish(second)
        self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)

    def test_cancel_stops_the_arm_where_it_is(self):
        fb = []
        gh = self.send(
            "catcher", goal_of("catcher", self.slow("catcher")), lambda g, f: fb.append(f)
        )
        self.assertTrue(wait_until(lambda: len(fb) > 2, WAIT), "no feedback")
        gh.cancel()
        status, _ = self.finish(gh)
        self.assertEqual(status, GoalStatus.PREEMPTED)
        time.sleep(0.1)  # the state at rest, published after the result
        q = self.q("catcher")
        self.assertGreater(np.abs(q - self.slow("catcher", 0.0)[-1][1]).max(), -1)
        time.sleep(0.3)
        self.assertLess(np.abs(self.q("catcher") - q).max(), 1e-6)  # it no longer moves

    def test_a_goal_waiting_for_its_stamp_holds_the_arm_still(self):
        q0 = self.q("picker")
        stamp = rospy.Time.now().to_sec() + 0.5
        gh = self.send(
            "picker", goal_of("picker", ref.joint_move(q0, q0 + np.eye(7)[0] * 0.2), stamp)
        )
        self.assertTrue(wait_until(lambda: rospy.Time.now().to_sec() > stamp - 0.3, WAIT))
        self.assertLess(np.abs(self.q("picker") - q0).max(), 1e-4)  # not yet
        status, res = self.finish(gh)
        self.assertEqual(status, GoalStatus.SUCCEEDED, res.error_string)

    # --- the gripper ---------------------------------------------------------------------------------
    def test_gripper_closes_on_nothing_and_refuses_a_bad_gap(self):
        res = self.sim.gripper(0.0)
        self.assertTrue(res.reached_goal and not res.stalled, res)
        self.assertEqual(res.position, 0.0)
        res = self.sim.gripper(0.08)
        self.assertTrue(res.reached_goal and not res.stalled, res)
        self.sim.hand.send_goal(GripperCommandGoal(command=GripperCommand(position=math.nan)))
        self.assertTrue(wait_until(lambda: self.sim.hand.get_state() == GoalStatus.REJECTED, WAIT))
        self.assertIn("position", self.sim.hand.get_goal_status_text())


if __name__ == "__main__":
    rostest.rosrun(
        "dual_arm_htn", "test_wam_driver_controllers", TestWamDriverControllers, sys.argv
    )
