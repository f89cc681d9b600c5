#!/usr/bin/env python3
"""rostest client: bad input at every interface of the running system (fuzz.test).

Each service and the arms' trajectory and the gripper actions get ``~per_interface`` malformed or
hostile requests (NaN and inf, wrong sizes and names, huge strings and arrays, unknown arms, pieces,
scenarios and strategies, non-monotonic and empty trajectories, paths outside the package as
scenarios), drawn from a seeded generator. Each must be answered within ``ANSWER_S`` wall seconds
with ``success`` false (an action: not succeeded, an error code) and an error string; no node may
die; and a valid request right after succeeds.
"""

import math
import time
import unittest

import actionlib
import rospy
import rostest
from _fuzz_inputs import HUGE, INF, NAN, Bad, RawAction
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Point, Pose, Quaternion
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryActionGoal,
    FollowJointTrajectoryActionResult,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandActionGoal,
    GripperCommandActionResult,
    GripperCommandGoal,
)
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.msg import Blob, SceneObject
from dual_arm_htn.ros.liveness import node_pid
from dual_arm_htn.srv import (
    CheckState,
    ComputeIK,
    Examine,
    HtnPlan,
    Observe,
    PlanCartesian,
    PlanMotion,
    ResetSim,
    RestoreTracks,
    UpdateScene,
)
from dual_arm_htn.transforms import matrix_to_quat
from dual_arm_htn.wam import joint_names

ANSWER_S = 2.0  # wall s within which every bad request is answered
#: The nodes that must outlive the bad input.
NODES = ("/wam_driver", "/motion_planner", "/perception", "/htn_planner", "/robot_state_publisher")
#: A reachable configuration of either arm (rad): its tool pose is a valid IK target.
REACH = [0.0, -1.0, 0.0, 2.0, 0.0, 0.5, 0.0]


class Fuzz(unittest.TestCase):
    """Bad input everywhere; every node answers it and stays up."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_fuzz")
        cls.n = int(rospy.get_param("~per_interface", 200))
        cls.bad = Bad(int(rospy.get_param("~seed", 7)))
        cls.kin = WamKinematics()
        cls.joints = None

        def on_joints(msg):
            cls.joints = dict(zip(msg.name, msg.position))

        rospy.Subscriber("joint_states", JointState, on_joints, queue_size=1)
        for name in (
            "motion/compute_ik",
            "motion/plan",
            "motion/plan_cartesian",
            "motion/check_state",
            "motion/update_scene",
            "perception/observe",
            "perception/examine",
            "htn/plan",
            "sim/reset",
        ):
            rospy.wait_for_service(name, timeout=60.0)
        deadline = time.monotonic() + 30.0
        while cls.joints is None and time.monotonic() < deadline:
            time.sleep(0.05)
        # Their processes now: a node that dies is respawned, so "alive" means the same process.
        cls.pids = {node: node_pid(node, "/test_fuzz") for node in NODES}

    # ------------------------------------------------------------------ helpers
    def q(self, arm):
        return [self.joints[n] for n in joint_names(arm)]

    def reach_pose(self, arm, lift=0.0):
        t = self.kin.fk(arm, REACH)
        x, y, z = t[:3, 3]
        return Pose(Point(x, y, z + lift), Quaternion(*matrix_to_quat(t[:3, :3])))

    def hammer(self, name, srv_type, requests, valid):
        """Send every request in ``requests`` (kwargs), each answered in time with success false
        and an error; then ``valid`` (kwargs) succeeds; the nodes are all alive."""
        proxy = rospy.ServiceProxy(name, srv_type)
        count = 0
        for kwargs in requests:
            t0 = time.monotonic()
            try:
                res = proxy(**kwargs)
            except rospy.ServiceException as e:
                self.fail(f"{name}: no answer to {_short(kwargs)}: {e}")
            took = time.monotonic() - t0
            self.assertLess(took, ANSWER_S, f"{name}: {took:.2f} s for {_short(kwargs)}")
            self.assertFalse(res.success, f"{name} accepted {_short(kwargs)}")
            self.assertTrue(res.error, f"{name}: no error string for {_short(kwargs)}")
            count += 1
        self.assertGreaterEqual(count, self.n)
        self.assertNodesAlive()
        res = proxy(**valid)
        self.assertTrue(res.success, f"{name}: a valid request after the bad ones: {res.error}")
        return res

    def assertNodesAlive(self):
        for node in NODES:
            pid = node_pid(node, "/test_fuzz")
            self.assertIsNotNone(pid, f"{node} does not answer")
            self.assertEqual(pid, self.pids[node], f"{node} died (and was started again)")

    def several(self, make):
        return [make() for _ in range(self.n)]

    # ------------------------------------------------------------------ motion_planner
    def test_compute_ik(self):
        b = self.bad

        def make():
            kind = b.r.randrange(5)
            req = dict(arm="picker", pose=self.reach_pose("picker"), seed=[], timeout=0.0)
            if kind == 0:
                req["arm"] = b.string()
            elif kind == 1:
                req["pose"] = b.pose()
            elif kind == 2:
                req["seed"] = b.joints()
            elif kind == 3:
                req["other_joints"] = b.joints()
                req["avoid_collisions"] = True
            else:
                req["timeout"] = b.pick([NAN, -1.0, -INF])
            return req

        self.hammer(
            "motion/compute_ik",
            ComputeIK,
            self.several(make),
            dict(arm="picker", pose=self.reach_pose("picker"), seed=REACH, timeout=0.0),
        )

    def test_plan(self):
        b = self.bad

        def make():
            kind = b.r.randrange(6)
            start = self.q("picker")
            req = dict(arm="picker", start=start, goal=list(REACH))
            if kind == 0:
                req["arm"] = b.string()
            elif kind == 1:
                req["start"] = b.joints()
            elif kind == 2:
                req["goal"] = b.joints()
            elif kind == 3:
                req["goal"], req["goal_poses"] = [], [b.pose()] * b.pick([1, 1, 2, 0])
            elif kind == 4:
                req["time_limit"] = b.pick([NAN, -1.0, -INF])
            else:
                req["arm"], req["start"], req["goal"] = "both", start, REACH  # 7 for both
            return req

        self.hammer(
            "motion/plan",
            PlanMotion,
            self.several(make),
            dict(arm="picker", start=self.q("picker"), goal=REACH),
        )

    def test_plan_cartesian(self):
        b = self.bad

        def make():
            kind = b.r.randrange(5)
            req = dict(arm="catcher", start=REACH, waypoints=[self.reach_pose("catcher", 0.02)])
            if kind == 0:
                req["arm"] = b.pick(["both", "", "x" * HUGE, "Catcher"])
            elif kind == 1:
                req["start"] = b.joints()
            elif kind == 2:
                req["waypoints"] = b.pick([[], [b.pose()], [b.pose()] * 50])
            elif kind == 3:
                req["max_step"] = b.pick([NAN, -0.01, -INF, INF])
            else:
                req["other_joints"] = b.joints()
            return req

        self.hammer(
            "motion/plan_cartesian",
            PlanCartesian,
            self.several(make),
            dict(arm="catcher", start=REACH, waypoints=[self.reach_pose("catcher", 0.02)]),
        )

    def test_check_state(self):
        b = self.bad

        def make():
            return b.pick(
                [
                    dict(picker_joints=b.joints(), catcher_joints=[]),
                    dict(picker_joints=[], catcher_joints=b.joints()),
                ]
            )

        self.hammer("motion/check_state", CheckState, self.several(make), dict(picker_joints=REACH))

    def test_update_scene(self):
        b = self.bad

        def piece(**over):
            fields = dict(
                id="0",
                shape="hexagon",
                colour="green",
                pose=Pose(Point(0.5, 0.0, 0.76), Quaternion(0, 0, 0, 1)),
            )
            fields.update(over)
            return SceneObject(**{k: v for k, v in fields.items() if k in SceneObject.__slots__})

        def make():
            kind = b.r.randrange(5)
            if kind == 0:
                return dict(pieces=[piece(pose=b.broken_pose())])
            if kind == 1:
                return dict(pieces=[piece(shape=b.pick(["blob", "Hexagon", "x" * HUGE]))])
            if kind == 2:
                return dict(pieces=[piece(), piece()])  # the same id twice
            if kind == 3:
                return dict(held=b.pick(["0", "x"]), held_shape="dodecahedron")
            return dict(held="0", held_shape="hexagon", held_pose_in_tool=b.broken_pose())

        self.hammer("motion/update_scene", UpdateScene, self.several(make), dict(pieces=[piece()]))

    # ------------------------------------------------------------------ perception, htn
    def test_examine(self):
        b = self.bad
        reqs = [dict(blob_id=b.pick([-1, -(2**31), 2**31 - 1, 99, 10**6])) for _ in range(self.n)]
        proxy = rospy.ServiceProxy("perception/observe", Observe)
        self.assertTrue(proxy().success)
        # The valid request after is an observation (a valid examination needs a held piece).
        for kwargs in reqs:
            t0 = time.monotonic()
            res = rospy.ServiceProxy("perception/examine", Examine)(**kwargs)
            self.assertLess(time.monotonic() - t0, ANSWER_S)
            self.assertFalse(res.success, kwargs)
            self.assertTrue(res.error)
        self.assertNodesAlive()
        self.assertTrue(proxy().success)

    def test_htn_plan(self):
        b = self.bad

        def make():
            kind = b.r.randrange(3)
            if kind == 0:
                return dict(strategy=b.pick(["G", "", "AB", "F\x00", "Z", "x" * HUGE]))
            if kind == 1:
                return dict(strategy="F", pieces=[b.pick(["99", "-1", "", "x" * HUGE, "0 1"])])
            return dict(strategy="D", pieces=["0"] * b.pick([2, HUGE // 10]))  # repeated ids

        self.hammer("htn/plan", HtnPlan, self.several(make), dict(strategy="F", observe=True))

    def test_restore_tracks(self):
        b = self.bad

        def blob(i=0, colour="green", xyz=(0.5, 0.0, 0.8)):
            return Blob(id=i, colour=colour, position=Point(*xyz), isolation=0.1)

        def make():
            kind = b.r.randrange(4)
            if kind == 0:
                return dict(blobs=[blob(colour=b.pick(["purple", "", "x" * HUGE, "green\x00"]))])
            if kind == 1:
                return dict(blobs=[blob(3), blob(3, "red")])  # an id twice
            if kind == 2:
                return dict(blobs=[blob(xyz=b.pick([(NAN, 0, 0), (0, INF, 0), (0, 0, -INF)]))])
            return dict(blobs=[blob(i, "purple") for i in range(HUGE // 10)])

        # The valid request: no track (a new run); an observation after it still succeeds.
        self.hammer("perception/restore_tracks", RestoreTracks, self.several(make), dict(blobs=[]))
        self.assertTrue(rospy.ServiceProxy("perception/observe", Observe)().success)

    # ------------------------------------------------------------------ the simulator
    def test_reset(self):
        b = self.bad

        def make():
            return dict(
                scenario=b.pick(
                    [
                        "s9_nothing",
                        "/etc/passwd",
                        "../../../../etc/passwd",
                        "/etc",
                        "/dev/null",
                        "/nonexistent/x.yaml",
                        "x" * HUGE,
                        "s1_five_pieces\x00",
                    ]
                ),
                seed=b.r.randrange(-(2**31), 2**31 - 1),
            )

        self.hammer(
            "sim/reset", ResetSim, self.several(make), dict(scenario="s1_five_pieces", seed=0)
        )

    # ------------------------------------------------------------------ the controllers
    def test_trajectory_action(self):
        b = self.bad
        client = actionlib.SimpleActionClient(
            "picker/arm_controller/follow_joint_trajectory", FollowJointTrajectoryAction
        )
        self.assertTrue(client.wait_for_server(rospy.Duration(10.0)))
        names = list(joint_names("picker"))

        def point(q, t, v=None):
            return JointTrajectoryPoint(
                positions=q, velocities=v or [], time_from_start=rospy.Duration(t)
            )

        def make():
            q = self.q("picker")
            kind = b.r.randrange(7)
            tr = JointTrajectory(joint_names=names, points=[point(q, 0.5)])
            if kind == 0:
                tr.joint_names = b.pick(
                    [[], names[:6], names + ["picker_joint_8"], list(joint_names("catcher"))[:1]]
                    + [["x" * HUGE] * 7, [names[0]] * 7]
                )
            elif kind == 1:
                tr.points = []
            elif kind == 2:
                tr.points = [point(q, 1.0), point(q, 0.5)]  # time goes back
            elif kind == 3:
                tr.points = [point(b.joints(), 0.5)]
            elif kind == 4:
                v = b.joints()
                while len(v) == 7 and all(math.isfinite(x) for x in v):
                    v = b.joints()  # a large velocity is a velocity: wrong sizes, non-finite ones
                tr.points = [point(q, 0.5, v)]
            elif kind == 5:
                tr.points = [point(q, b.pick([-1.0, -1e-3, -1e6]))]
            else:
                tr.header.stamp = rospy.Time(1e-3)  # long before the trajectory's own duration
                tr.points = [point(q, 0.001)]
            return FollowJointTrajectoryGoal(trajectory=tr)

        raw = RawAction(
            "picker/arm_controller/follow_joint_trajectory",
            FollowJointTrajectoryActionGoal,
            FollowJointTrajectoryActionResult,
        )
        for _ in range(self.n):
            goal = make()
            msg = raw.send(goal, ANSWER_S)
            self.assertIsNotNone(msg, f"no result within {ANSWER_S} s: {_short(goal)}")
            self.assertNotEqual(msg.status.status, GoalStatus.SUCCEEDED, _short(goal))
            self.assertNotEqual(msg.result.error_code, FollowJointTrajectoryResult.SUCCESSFUL)
            self.assertTrue(msg.result.error_string)
        self.assertNodesAlive()
        q = self.q("picker")
        goal = list(q)
        goal[0] += 0.05
        ok = FollowJointTrajectoryGoal(
            trajectory=JointTrajectory(joint_names=names, points=[point(goal, 1.0)])
        )
        client.send_goal(ok)
        self.assertTrue(client.wait_for_result(rospy.Duration(30.0)))
        self.assertEqual(client.get_result().error_code, 0, client.get_result().error_string)

    def test_gripper_action(self):
        b = self.bad
        client = actionlib.SimpleActionClient(
            "picker/gripper_controller/gripper_cmd", GripperCommandAction
        )
        self.assertTrue(client.wait_for_server(rospy.Duration(10.0)))
        raw = RawAction(
            "picker/gripper_controller/gripper_cmd",
            GripperCommandActionGoal,
            GripperCommandActionResult,
        )
        for _ in range(self.n):
            goal = GripperCommandGoal()
            goal.command.position = b.pick([NAN, -0.01, -INF, -1e308])
            goal.command.max_effort = b.pick([0.0, 10.0, NAN])
            msg = raw.send(goal, ANSWER_S)
            self.assertIsNotNone(msg, f"no result within {ANSWER_S} s: {goal}")
            self.assertNotEqual(msg.status.status, GoalStatus.SUCCEEDED, goal)
            self.assertTrue(msg.status.text, goal)
        self.assertNodesAlive()
        goal = GripperCommandGoal()
        goal.command.position = 0.08
        client.send_goal(goal)
        self.assertTrue(client.wait_for_result(rospy.Duration(30.0)))
        self.assertEqual(client.get_state(), GoalStatus.SUCCEEDED)


def _short(obj) -> str:
    """A request as text, its huge parts cut."""
    text = str(obj)
    return text if len(text) < 300 else text[:300] + "..."


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_fuzz", Fuzz)
