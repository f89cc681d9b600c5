#!/usr/bin/env python3
"""rostest client of reset.test: after ``sim/reset`` from s1 to s3 (another seed too) every node
answers about s3: the ``kit`` parameter, perception's blobs (s3's pieces only, ids from 0 again:
the old layout's tracks forgotten), htn_planner's plan (s3's shapes, every s3 piece; with
``observe`` false as well: the last observation was of the old puzzle) and the motion planner's
scene (a configuration whose finger is where an s1 piece lay, and no s3 piece is, is free once
htn/plan has planned for s3)."""

import math
import unittest

import rospy
import rostest
from geometry_msgs.msg import Pose

from dual_arm_htn.msg import SceneObject
from dual_arm_htn.ros.calls import Service
from dual_arm_htn.srv import (
    CheckState,
    ComputeIK,
    HtnPlan,
    Observe,
    ResetSim,
    UpdateScene,
    WorldState,
)

WAIT = 60.0  # wall s for the system to come up
CALL = 60.0  # wall s per call (a plan of s3 with F takes a few)
POSITION_TOLERANCE = 0.01  # m between a blob and its piece
S3_SEED = 3
HOME = [0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0]  # config/world.yaml
#: s1's octagram (config/scenarios/s1_five_pieces.yaml), 6 cm and more from every s3 piece.
S1_SPOT = (0.52, 0.13)
#: The open fingers' centre off the tool frame along tool x (sim/scenarios.py FINGER_INNER/OUTER).
FINGER_OFFSET = 0.046
TABLE_Z = 0.70


def _call(name, srv, **fields):
    s = Service(name, srv, CALL)
    s.wait(WAIT)
    return s(**fields)


def _finger_in_s1_spot() -> Pose:
    """Tool down, fingers along world y, one finger over S1_SPOT at mid-piece height."""
    p = Pose()
    p.position.x, p.position.y, p.position.z = S1_SPOT[0], S1_SPOT[1] - FINGER_OFFSET, 0.715
    # 180 deg about (1, 1, 0)/sqrt(2): tool z down, tool x (the fingers' axis) along world y.
    p.orientation.x = p.orientation.y = math.sqrt(0.5)
    p.orientation.z = p.orientation.w = 0.0
    return p


def _scene_of(truth):
    return [
        SceneObject(id=p.id, shape=p.shape, colour=p.colour, pose=p.pose)
        for p in truth.pieces
        if not p.inserted
    ]


class TestReset(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_reset")

    def assert_blobs_are(self, blobs, truth):
        pieces = [p for p in truth.pieces if not p.inserted and not p.held]
        self.assertEqual(len(blobs), len(pieces), [b.colour for b in blobs])
        for p in pieces:
            near = min(
                blobs,
                key=lambda b: math.hypot(
                    b.position.x - p.pose.position.x, b.position.y - p.pose.position.y
                ),
            )
            d = math.hypot(near.position.x - p.pose.position.x, near.position.y - p.pose.position.y)
            self.assertLess(d, POSITION_TOLERANCE, f"piece {p.id} ({p.shape}): {d * 1e3:.0f} mm")
            self.assertIn(p.shape, near.shapes)

    def test_every_node_follows_the_reset(self):
        s1 = _call("sim/world_state", WorldState)
        self.assertEqual(s1.scenario, "s1_five_pieces")
        first = _call("perception/observe", Observe)
        self.assertTrue(first.success, first.error)
        self.assert_blobs_are(first.blobs, s1)
        plan = _call("htn/plan", HtnPlan, strategy="F", pieces=[], observe=True, in_order=False)
        self.assertTrue(plan.success, plan.error)

        # The scene an executive of the s1 run would have left: a finger in the octagram.
        ik = _call(
            "motion/compute_ik",
            ComputeIK,
            arm="picker",
            pose=_finger_in_s1_spot(),
            seed=HOME,
            timeout=0.0,
            avoid_collisions=False,
            other_joints=[],
        )
        self.assertTrue(ik.success, ik.error)
        self.assertTrue(_call("motion/update_scene", UpdateScene, pieces=_scene_of(s1)).success)
        hit = _call("motion/check_state", CheckState, picker_joints=ik.joints, catcher_joints=[])
        self.assertTrue(hit.success, hit.error)
        self.assertTrue(hit.in_collision, "the check cannot see an s1 piece")

        reset = _call("sim/reset", ResetSim, scenario="s3_push_required", seed=S3_SEED)
        self.assertTrue(reset.success, reset.error)
        s3 = _call("sim/world_state", WorldState)
        self.assertEqual(s3.scenario, "s3_push_required")
        s3_shapes = sorted(p.shape for p in s3.pieces)
        self.assertEqual(sorted(rospy.get_param("kit").split(",")), s3_shapes)

        # htn/plan with observe false: the last observation was of s1's puzzle, not to be used.
        plan = _call("htn/plan", HtnPlan, strategy="F", pieces=[], observe=False, in_order=False)
        self.assertTrue(plan.success, plan.error)
        seen = _call("perception/observe", Observe)
        self.assertTrue(seen.success, seen.error)
        self.assert_blobs_are(seen.blobs, s3)
        # The old layout's tracks are forgotten: the ids start again from 0.
        self.assertEqual(sorted(b.id for b in seen.blobs), list(range(len(s3.pieces))))
        self.assertEqual(
            sorted(plan.order), sorted(str(b.id) for b in seen.blobs), plan.tree[-500:]
        )
        inserts = [tuple(s.args) for s in plan.steps if s.op == "insert"]
        self.assertTrue(inserts, "no insertion planned")
        self.assertTrue(all(shape in s3_shapes for _blob, shape in inserts), inserts)

        # Planning for s3 left s3's pieces in the scene: nothing where the octagram lay.
        free = _call("motion/check_state", CheckState, picker_joints=ik.joints, catcher_joints=[])
        self.assertTrue(free.success, free.error)
        self.assertFalse(free.in_collision, f"blocked after the reset: {list(free.contacts)}")


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_reset", TestReset)
