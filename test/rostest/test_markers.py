#!/usr/bin/env python3
"""rostest client of markers.test: the RViz markers of a whole run against what the run did.

The executive's ``perception/observe`` is remapped to this node, which forwards every call to the
perception node and records the answer: the test knows exactly what the executive observed. It
records every ``viz/markers`` MarkerArray, the joint states and TF (robot_state_publisher's, from
the URDF). At the end of the run it checks:

- every MarkerArray's pieces against the observation before it: one marker per blob, within
  :data:`POSE_TOLERANCE` of the blob's estimated position, in its colour of config/puzzle.yaml
  (a piece the arms hide, which the executive plans with as last seen, at its last blob's);
- every cavity: a marker on the sphere (the ``catcher_tool`` frame, which TF puts where the
  catcher's forward kinematics does) at its pose from config/puzzle.yaml;
- every highlighted step's tool path: it starts at the arm's tool (the forward kinematics of its
  joint states, which TF agrees with) at rest when the step started (at its stamp or within
  :data:`LAG` after it), within :data:`START_TOLERANCE`, and ends where the arm's tool rested
  before the next step of the same plan started (the step's goal, reached), within
  :data:`END_TOLERANCE`;
- the cavities of the inserted pieces (sim/world_state, ground truth for tests) are filled in their
  colour and labelled inserted, the others open.
"""

import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from dual_arm_htn.config import load_puzzle
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import Service, wait_until
from dual_arm_htn.srv import Observe, ObserveResponse, WorldState
from dual_arm_htn.transforms import quat_to_matrix
from dual_arm_htn.viz.cavities import CAVITY_OPEN_RGBA, SPHERE_FRAME

POSE_TOLERANCE = 0.005  # m: a blob's marker at its estimated position
START_TOLERANCE = 0.001  # m: a path's first point at the tool when its step starts
# m: a path's last point at the tool when the next step starts (the driver follows a trajectory to
# well within a millimetre at the tool: its arrival tolerance, 0.01 rad a joint, is a bound only).
END_TOLERANCE = 0.001
CAVITY_TOLERANCE = 1e-6  # m, rad: a cavity marker's pose is the puzzle's
#: rad/s a joint: an arm whose joints all turn slower is at rest (a motion's end state)
REST = 0.02
#: simulated s the executive's clock may lag the driver's when it starts a step
LAG = 2.0
CONNECT_WAIT = 60.0  # wall s for this node's subscriptions to connect
PUZZLE = load_puzzle()
KINEMATICS = WamKinematics()


def _xyz(p):
    return np.array([p.x, p.y, p.z])


def _step_index(status_text):
    """(k, n) of a status text 'step k/n: ...' (k from 1), or None."""
    head = status_text.split(":", 1)[0]
    if not head.startswith("step "):
        return None
    k, n = head[len("step ") :].split("/")
    return int(k), int(n)


class Markers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_markers")
        cls.lock = threading.Lock()
        cls.observations = []  # (wall time, ObserveResponse)
        cls.arrays = []  # (wall time, MarkerArray)
        cls.end = None
        cls.catcher_joints = None
        cls.joint_history = []  # every JointState, in order
        cls.first_tf = None  # stamp of the first /tf message heard
        # The buffer is fed here rather than by a TransformListener, so that the first transform
        # it holds is the first this node heard.
        cls.tf = tf2_ros.Buffer(cache_time=rospy.Duration(3600.0))
        timeout = float(rospy.get_param("~timeout", 260.0))
        perception = Service("perception/observe", Observe, timeout=60.0)
        perception.wait(60.0)

        def observe(req):
            res = perception()
            with cls.lock:
                cls.observations.append((time.monotonic(), res))
            return ObserveResponse(res.success, res.error, res.blobs, res.S, res.P, res.stamp)

        def on_markers(msg):
            with cls.lock:
                cls.arrays.append((time.monotonic(), msg))

        def on_joints(msg):
            if "catcher_joint_1" in msg.name:
                cls.catcher_joints = msg
            cls.joint_history.append(msg)

        def on_tf(msg, static):
            for t in msg.transforms:
                if static:
                    cls.tf.set_transform_static(t, "test_markers")
                else:
                    cls.tf.set_transform(t, "test_markers")
            if not static and cls.first_tf is None and msg.transforms:
                cls.first_tf = msg.transforms[0].header.stamp

        def on_progress(msg):
            if msg.phase in ("finished", "stopped"):
                cls.end = msg

        subs = [
            rospy.Subscriber("viz/markers", MarkerArray, on_markers, queue_size=100),
            rospy.Subscriber("htn/progress", Progress, on_progress, queue_size=50),
            # All 14 joints (robot_state_publisher's input), latched.
            rospy.Subscriber("joint_states", JointState, on_joints, queue_size=50),
            rospy.Subscriber("/tf", TFMessage, on_tf, False, queue_size=100),
            rospy.Subscriber("/tf_static", TFMessage, on_tf, True, queue_size=100),
        ]
        # The run starts with the first observation, served here once this node hears everything
        # it records (the executive waits for its perception service).
        assert wait_until(lambda: all(s.get_num_connections() > 0 for s in subs), CONNECT_WAIT), [
            s.name for s in subs if not s.get_num_connections()
        ]
        cls.srv = rospy.Service("test_markers/observe", Observe, observe)
        deadline = time.monotonic() + timeout
        while cls.end is None and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)
        # The marker thread publishes the last picture as the run ends.
        time.sleep(1.0)

    def setUp(self):
        self.assertIsNotNone(self.end, "the run did not end within the time limit")
        self.assertEqual(self.end.phase, "finished", self.end.message)

    def tool(self, arm, stamp):
        """The arm's tool in the world at ``stamp``: (position, rotation matrix).

        From the TF recorded during the run (no wait: simulated time stands still once the run is
        over). A stamp after the last transform is the last one: the driver publishes joint states
        whenever simulated time advances and anything moves, so the arm has not moved since. A
        stamp before the first transform this node heard (TF is not latched, and the run may be
        well under way before the first one arrives) is the forward kinematics of the arm's joint
        states at that stamp (latched, so heard from the start;
        test_every_cavity_is_on_the_sphere_at_its_pose checks that TF and the kinematics agree)."""
        frame = f"{arm}_tool"
        latest = self.tf.lookup_transform("world", frame, rospy.Time(0))
        if stamp.is_zero() or stamp > latest.header.stamp:
            at = latest
        elif self.first_tf is None or stamp < self.first_tf:
            fk = KINEMATICS.fk(arm, self.joints_at(arm, stamp))
            return fk[:3, 3], fk[:3, :3]
        else:
            at = self.tf.lookup_transform("world", frame, stamp)
        q = at.transform.rotation
        return _xyz(at.transform.translation), quat_to_matrix((q.x, q.y, q.z, q.w))

    def joints_at(self, arm, stamp):
        """The arm's joints of the last joint states at or before ``stamp``."""
        names = [f"{arm}_joint_{j}" for j in range(1, 8)]
        before = [m for m in self.joint_history if m.header.stamp <= stamp and names[0] in m.name]
        self.assertTrue(before, f"no joint states of {arm} at {stamp.to_sec()} s")
        m = before[-1]
        return [m.position[m.name.index(n)] for n in names]

    def tools_at_rest(self, arm, start, end):
        """The arm's tool positions (forward kinematics of its joint states) at every rest from the
        joint states at ``start`` up to ``end`` (simulated s): the states whose joints all turn
        slower than :data:`REST`."""
        names = [f"{arm}_joint_{j}" for j in range(1, 8)]
        states = [m for m in self.joint_history if names[0] in m.name]
        self.assertTrue(states, f"no joint states of {arm}")
        i = max([k for k, m in enumerate(states) if m.header.stamp.to_sec() <= start], default=0)
        out = []
        for m in states[i:]:
            if m.header.stamp.to_sec() > end:
                break
            v = [m.velocity[m.name.index(n)] for n in names] if m.velocity else [0.0] * 7
            if np.abs(v).max() < REST:
                q = [m.position[m.name.index(n)] for n in names]
                out.append(KINEMATICS.fk(arm, q)[:3, 3])
        self.assertTrue(out, f"{arm} never at rest in {start:.2f} .. {end:.2f} s")
        return np.array(out)

    # ---- pieces ---------------------------------------------------------------------------------
    def test_every_observed_blob_has_a_marker_at_its_pose_in_its_colour(self):
        first = {}  # observation index -> piece ids of the first picture of it
        for t, arr in self.arrays:
            pieces = {m.id: m for m in arr.markers if m.ns == "pieces"}
            if not pieces:
                continue
            # The pieces are stamped with their image's time: the observation they show is the
            # last one of that image before the picture.
            stamps = {m.header.stamp.to_sec() for m in pieces.values()}
            self.assertLess(max(stamps) - min(stamps), 1e-6, "pieces of several images at once")
            seen = [
                k
                for k, (to, o) in enumerate(self.observations)
                if to < t and abs(o.stamp - min(stamps)) < 1e-6
            ]
            self.assertTrue(seen, f"pieces of an image at {min(stamps)} s that nobody observed")
            k = seen[-1]
            blobs = {b.id: b for b in self.observations[k][1].blobs}
            # A piece the arms hide in this view is planned with (and shown) as its last view saw
            # it (executive/memory.py): its blob as the latest earlier observation answered it.
            earlier = {}
            for _, o in self.observations[:k]:
                earlier.update({b.id: b for b in o.blobs})
            if k not in first:
                # The first picture after an observation shows every blob of it.
                first[k] = sorted(pieces)
                self.assertLessEqual(set(blobs), set(pieces), f"observation {k}")
            for i, m in pieces.items():
                self.assertTrue(
                    i in blobs or i in earlier, f"observation {k}: a marker for no blob"
                )
                b = blobs.get(i) or earlier[i]
                d = np.linalg.norm(_xyz(m.pose.position) - _xyz(b.position))
                self.assertLessEqual(d, POSE_TOLERANCE, f"blob {i}: marker {d * 1000:.1f} mm off")
                self.assertEqual(m.header.frame_id, "world")
                rgb = PUZZLE.rgb(b.colour)
                self.assertTrue(np.allclose([m.color.r, m.color.g, m.color.b], rgb), (i, b.colour))
        # Every round plans from one observation: as many observations shown as pieces at least.
        self.assertGreaterEqual(len(first), self.end.pieces, (sorted(first), self.end.pieces))

    # ---- the sphere -----------------------------------------------------------------------------
    def test_every_cavity_is_on_the_sphere_at_its_pose(self):
        last = self.arrays[-1][1]
        outlines = {m.id: m for m in last.markers if m.ns == "cavities"}
        self.assertEqual(len(outlines), len(PUZZLE.cavities))
        for i, (shape, cav) in enumerate(PUZZLE.cavities.items()):
            m = outlines[i]
            self.assertEqual((m.header.frame_id, m.frame_locked), (SPHERE_FRAME, True), shape)
            self.assertLess(np.abs(_xyz(m.pose.position) - cav.position).max(), CAVITY_TOLERANCE)
            q = m.pose.orientation
            R = quat_to_matrix((q.x, q.y, q.z, q.w))
            self.assertLess(np.abs(R - cav.rotation).max(), CAVITY_TOLERANCE)
        # The sphere frame is where the catcher's forward kinematics puts its tool.
        js = self.catcher_joints
        self.assertIsNotNone(js, "no joint states of the catcher")
        q = [js.position[js.name.index(f"catcher_joint_{j}")] for j in range(1, 8)]
        fk = KINEMATICS.fk("catcher", q)
        at, R = self.tool("catcher", rospy.Time(0))
        self.assertLess(np.linalg.norm(at - fk[:3, 3]), 0.001)
        self.assertLess(np.abs(R - fk[:3, :3]).max(), 0.001)

    # ---- the plan -------------------------------------------------------------------------------
    def test_each_highlighted_path_starts_at_the_tool_and_ends_at_the_steps_goal(self):
        steps = []  # (stamp, (k, n), {arm: points})
        for _, arr in self.arrays:
            status = [m for m in arr.markers if m.ns == "status"]
            index = _step_index(status[0].text) if status else None
            if index is None or (steps and steps[-1][1] == index):
                continue
            paths = {
                ("picker", "catcher")[m.id]: np.array([_xyz(p) for p in m.points])
                for m in arr.markers
                if m.ns == "plan_current"
            }
            steps.append((status[0].header.stamp, index, paths))
        starts, ends = [], []  # distances (m)
        for j, (stamp, (k, n), paths) in enumerate(steps):
            t = stamp.to_sec()
            nxt = steps[j + 1][0].to_sec() if j + 1 < len(steps) else t + LAG
            for arm, pts in paths.items():
                # The step starts from rest: the arm's rest at the step's stamp or just after it
                # (the executive's clock may lag the driver's as a step starts).
                d = np.linalg.norm(self.tools_at_rest(arm, t, t + LAG) - pts[0], axis=1).min()
                self.assertLessEqual(d, START_TOLERANCE, f"step {k}/{n} {arm}: {d * 1000:.2f} mm")
                starts.append(d)
                # Its goal: where the arm rests when the next step of the same plan starts.
                if j + 1 < len(steps) and steps[j + 1][1] == (k + 1, n):
                    rests = self.tools_at_rest(arm, t, nxt + LAG)
                    d = np.linalg.norm(rests - pts[-1], axis=1).min()
                    self.assertLessEqual(
                        d, END_TOLERANCE, f"step {k}/{n} {arm} end: {d * 1000:.2f} mm"
                    )
                    ends.append(d)
        print(
            f"paths: {len(starts)} starts (largest {max(starts, default=0) * 1000:.2f} mm off), "
            f"{len(ends)} ends (largest {max(ends, default=0) * 1000:.2f} mm off)",
            flush=True,
        )
        self.assertGreaterEqual(len(starts), 5)
        self.assertGreaterEqual(len(ends), 3)

    # ---- insertions -----------------------------------------------------------------------------
    def test_inserted_cavities_are_marked_inserted(self):
        ws = Service("sim/world_state", WorldState, timeout=10.0)()
        self.assertTrue(ws.success, ws.error)
        inserted = {p.shape for p in ws.pieces if p.inserted}
        self.assertEqual(len(inserted), self.end.inserted)
        last = self.arrays[-1][1]
        fills = {m.id: m for m in last.markers if m.ns == "cavity_fill"}
        labels = {m.id: m for m in last.markers if m.ns == "cavity_labels"}
        for i, shape in enumerate(PUZZLE.cavities):
            rgba = [fills[i].color.r, fills[i].color.g, fills[i].color.b, fills[i].color.a]
            if shape in inserted:
                self.assertTrue(np.allclose(rgba[:3], PUZZLE.rgb(PUZZLE.shapes[shape].colour)))
                self.assertEqual(labels[i].text, f"{shape} (in)")
            else:
                self.assertTrue(np.allclose(rgba, CAVITY_OPEN_RGBA), shape)
                self.assertEqual(labels[i].text, shape)
        status = [m for m in last.markers if m.ns == "status"][0].text
        self.assertTrue(status.startswith("finished\ninserted "), status)


if __name__ == "__main__":
    rostest.rosrun("dual_arm_htn", "test_markers", Markers, sys.argv)
