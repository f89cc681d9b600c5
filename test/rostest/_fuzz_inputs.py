"""Bad input for the fuzz rostest (test_fuzz.py): seeded generators of malformed values, and an
action's goal and result topics used directly."""

import random
import time

import rospy
from geometry_msgs.msg import Point, Pose, Quaternion

NAN, INF = float("nan"), float("inf")
HUGE = 100_000  # elements of a huge array, characters of a huge string


class Bad:
    """Generators of bad values (one seeded random source)."""

    def __init__(self, seed: int):
        self.r = random.Random(seed)

    def pick(self, options):
        return options[self.r.randrange(len(options))]

    def number(self):
        return self.pick([NAN, INF, -INF, 1e308, -1e308])

    def string(self):
        return self.pick(
            ["", " ", "left", "PICKER", "picker\x00", "both;rm -rf /", "\u00e9\u4e2d", "x" * HUGE]
        )

    def joints(self, n=7):
        """A joint vector that is wrong: its size, a non-finite value, or far outside limits."""
        kind = self.r.randrange(4)
        if kind == 0:
            return [0.0] * self.pick([1, 3, 6, 8, 13, 15, 100])
        if kind == 1:
            return [0.0] * HUGE
        q = [0.0] * n
        q[self.r.randrange(n)] = self.number() if kind == 2 else self.pick([10.0, -10.0, 7.0])
        return q

    def pose(self):
        """A pose that is not one: non-finite, a zero quaternion, or far out of reach."""
        kind = self.r.randrange(3)
        p, q = Point(0.4, 0.0, 1.0), Quaternion(0, 0, 0, 1)
        if kind == 0:
            setattr(p, self.pick("xyz"), self.number())
        elif kind == 1:
            q = Quaternion(*(self.pick([[0, 0, 0, 0], [NAN, 0, 0, 1], [INF, INF, 0, 0]])))
        else:
            p = Point(self.pick([50.0, -50.0]), 30.0, -20.0)
        return Pose(p, q)

    def broken_pose(self):
        """A pose with a NaN or inf, or a zero quaternion (a far one is still a pose)."""
        pose = Pose(Point(0.5, 0.0, 0.8), Quaternion(0, 0, 0, 1))
        if self.r.randrange(2):
            setattr(pose.position, self.pick("xyz"), self.pick([NAN, INF, -INF]))
        else:
            pose.orientation = Quaternion(*(self.pick([[0, 0, 0, 0], [NAN, 0, 0, 1]])))
        return pose


class RawAction:
    """An action's goal and result topics used directly: each goal has its own id and its result is
    awaited on a wall-clock deadline (a client library's state machine, and simulated time that
    stands still while the robot is idle, stay out of what is measured)."""

    def __init__(self, ns, goal_type, result_type):
        self.results = {}
        self.pub = rospy.Publisher(f"{ns}/goal", goal_type, queue_size=10)
        self.sub = rospy.Subscriber(f"{ns}/result", result_type, self._on_result, queue_size=50)
        self.goal_type = goal_type
        self.count = 0
        deadline = time.monotonic() + 10.0
        while self.pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # the result subscription connected too

    def _on_result(self, msg):
        self.results[msg.status.goal_id.id] = msg

    def send(self, goal, timeout):
        """The result message of ``goal`` (the action's goal message), or None after ``timeout``."""
        self.count += 1
        gid = f"fuzz-{self.count}-{time.monotonic()}"
        msg = self.goal_type(goal=goal)
        msg.goal_id.id = gid
        self.pub.publish(msg)
        deadline = time.monotonic() + timeout
        while gid not in self.results and time.monotonic() < deadline:
            time.sleep(0.002)
        return self.results.get(gid)
