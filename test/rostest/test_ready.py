#!/usr/bin/env python3
"""rostest client: a node's service answers its first request, sent the moment the service is
advertised (the .test file starts the nodes and this client together): ready means ready.

``~service`` names the service under test: ``perception/observe`` (every piece of s1 seen) or
``motion/plan`` (the picker from home to a pose over the table). The client looks the service up
on the master every few milliseconds, with no sleep before and no wait for anything else, and
calls it once it is there; the answer must be a success, not an error about missing inputs. The
.test files start the node under test (the planner) or its input (the driver, which renders the
camera) 2 s late, so that the request really comes first; the client checks that it did.
"""

import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import Pose

from dual_arm_htn.srv import Observe, PlanMotion

WAIT = 40.0  # wall s for the service to be advertised (the nodes start with this client)
POLL = 0.005  # wall s between two lookups on the master
HOME = [0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0]  # config/world.yaml
S1_PIECES = 5


def _advertised(name: str, timeout: float = WAIT) -> float:
    """Wall seconds until ``name`` is advertised (fails the test after ``timeout``)."""
    master = rosgraph.Master(rospy.get_name())
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            master.lookupService(rospy.resolve_name(name))
            return time.monotonic() - t0
        except (rosgraph.MasterError, OSError):
            time.sleep(POLL)
    raise AssertionError(f"{name} not advertised within {timeout:.0f} s")


def _registered(node: str) -> bool:
    """Whether ``node`` is registered with the master."""
    try:
        rosgraph.Master(rospy.get_name()).lookupNode(node)
        return True
    except rosgraph.MasterError:
        return False


def _over_the_table() -> Pose:
    """The tool pointing down 0.1 m over the middle of the pieces' region."""
    p = Pose()
    p.position.x, p.position.y, p.position.z = 0.5, 0.25, 0.815
    p.orientation.x, p.orientation.w = 1.0, 0.0  # 180 deg about x
    return p


class TestReady(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_ready")  # the .test file's test-name replaces it

    def test_first_request_is_answered(self):
        service = rospy.get_param("~service")
        waited = _advertised(service)
        t0 = time.monotonic()
        if service == "perception/observe":
            # The request must come before the camera's first image, or it tests no start-up.
            self.assertFalse(_registered("/wam_driver"), "the driver was up before the request")
            res = rospy.ServiceProxy(service, Observe)()
            self.assertTrue(res.success, res.error)
            self.assertEqual(len(res.blobs), S1_PIECES, [b.colour for b in res.blobs])
        elif service == "motion/plan":
            self.assertGreater(waited, 0.5, "the planner was up before the client looked")
            res = rospy.ServiceProxy(service, PlanMotion)(
                arm="picker",
                start=HOME,
                goal=[],
                goal_poses=[_over_the_table()],
                other_joints=[],
                time_limit=0.0,
            )
            self.assertTrue(res.success, res.error)
            self.assertGreater(len(res.trajectory.points), 1)
        else:
            self.fail(f"~service {service!r}: perception/observe or motion/plan")
        rospy.loginfo(
            "%s: advertised after %.2f s, first answer in %.2f s",
            service,
            waited,
            time.monotonic() - t0,
        )


if __name__ == "__main__":
    # One client for two .test files: the results go under the test-name each file gives it.
    names = [a.split(":=", 1)[1] for a in sys.argv if a.startswith("__name:=")]
    rostest.rosrun("dual_arm_htn", names[0] if names else "test_ready", TestReady)
