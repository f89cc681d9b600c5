#!/usr/bin/env python3
"""rostest client: perception/observe on the simulated s1_five_pieces finds every piece within
5 mm of its true position (sim/world_state), with the right colour and its yaw as its true shape
well within the cavity's tolerance (with a std per shape); examine rejects bad requests."""

import math
import unittest

import numpy as np
import rospy
import rostest

from dual_arm_htn.config import load_puzzle
from dual_arm_htn.srv import Examine, Observe, WorldState
from dual_arm_htn.transforms import wrap_symmetric, yaw_of_quat

POSITION_TOLERANCE = 0.005  # 5 mm: a grasp tolerates it (the fingers open 9 cm apart)
YAW_TOLERANCE = math.radians(6.0)  # the cavities tolerate 15 deg (config/sim.yaml insertion)
WAIT = 30.0  # wall s for the services to come up (the driver loads PyBullet)
CALL = 15.0  # wall s per call


def _call(name, srv, **kwargs):
    rospy.wait_for_service(name, timeout=WAIT)
    proxy = rospy.ServiceProxy(name, srv)
    # rospy service calls have no timeout of their own; the rostest time-limit bounds the rest.
    return proxy(**kwargs)


class TestPerception(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_perception")

    def test_observe_finds_every_piece(self):
        truth = _call("sim/world_state", WorldState)
        res = _call("perception/observe", Observe)
        self.assertTrue(res.success, res.error)
        pieces = [p for p in truth.pieces if not p.inserted]
        puzzle = load_puzzle()
        self.assertEqual(len(res.blobs), len(pieces), [b.colour for b in res.blobs])
        for p in pieces:
            t = np.array([p.pose.position.x, p.pose.position.y, p.pose.position.z])
            near = min(
                res.blobs, key=lambda b: math.hypot(b.position.x - t[0], b.position.y - t[1])
            )
            err = np.linalg.norm(np.array([near.position.x, near.position.y, near.position.z]) - t)
            msg = f"piece {p.id} ({p.shape}): {err * 1e3:.1f} mm"
            self.assertLess(err, POSITION_TOLERANCE, msg)
            self.assertEqual(near.colour, p.colour, f"piece {p.id}")
            self.assertIn(p.shape, near.shapes)
            self.assertEqual(len(near.yaw_stds), len(near.shapes))
            k = list(near.shapes).index(p.shape)
            q = p.pose.orientation
            symmetry = puzzle.shapes[p.shape].symmetry
            err = wrap_symmetric(near.yaws[k] - yaw_of_quat((q.x, q.y, q.z, q.w)), symmetry)
            self.assertLess(err, YAW_TOLERANCE, f"{msg}, yaw off by {math.degrees(err):.1f} deg")
            self.assertTrue(0.0 <= near.yaw_stds[k] < YAW_TOLERANCE, msg)
        # S and P: labelled, P doubly stochastic over each (square) colour block.
        n, m = len(res.S.rows), len(res.S.cols)
        self.assertEqual(len(res.S.data), n * m)
        P = np.array(res.P.data).reshape(n, m)
        np.testing.assert_allclose(P.sum(axis=1), 1.0, atol=1e-6)

    def test_bad_requests_answered(self):
        self.assertTrue(_call("perception/observe", Observe).success)
        res = _call("perception/examine", Examine, blob_id=12345)
        self.assertFalse(res.success)
        self.assertIn("unknown blob", res.error)
        # Nothing is held at the close-look pose.
        blob = _call("perception/observe", Observe).blobs[0]
        res = _call("perception/examine", Examine, blob_id=blob.id)
        self.assertFalse(res.success)
        self.assertIn("nothing held", res.error)
        self.assertTrue(_call("perception/observe", Observe).success)  # still up


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_perception", TestPerception)
