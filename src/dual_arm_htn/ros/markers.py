"""The run's markers on ``viz/markers`` (visualization_msgs/MarkerArray, latched), for RViz.

:class:`MarkerPublisher` is one of the executive's run observers. Its callbacks run on the
executive's thread and only queue what happened (a few microseconds); a worker thread applies the
events to a :class:`~dual_arm_htn.viz.scene.RunScene`, converts the markers and publishes the whole
picture (a DELETEALL, then every marker), so that a late subscriber gets all of it from the latched
message. Markers that did not change keep their converted message and its wire bytes, so that a
step costs the worker the conversion and serialisation of the few markers it changed (the sphere's
cavities and the plan's paths, thousands of points, are serialised once).
"""

from __future__ import annotations

import io
import struct
import threading
import time
import traceback
from collections import deque
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np
import rospy
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker as MarkerMsg
from visualization_msgs.msg import MarkerArray

from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.viz.markers import Marker
from dual_arm_htn.viz.scene import RunScene

TOPIC = "viz/markers"
TYPES = {
    "triangles": MarkerMsg.TRIANGLE_LIST,
    "line_strip": MarkerMsg.LINE_STRIP,
    "line_list": MarkerMsg.LINE_LIST,
    "text": MarkerMsg.TEXT_VIEW_FACING,
    "sphere": MarkerMsg.SPHERE,
}


def points_msg(points: np.ndarray) -> List[Point]:
    """(N, 3) points as geometry_msgs/Point."""
    return [Point(x, y, z) for x, y, z in np.asarray(points, float).tolist()]


def marker_msg(m: Marker, points: Optional[List[Point]] = None) -> MarkerMsg:
    """A plain :class:`Marker` as visualization_msgs/Marker (``points``: already converted)."""
    msg = MarkerMsg()
    msg.header.frame_id = m.frame
    msg.header.stamp = rospy.Time.from_sec(m.stamp) if m.stamp > 0 else rospy.Time(0)
    msg.ns, msg.id, msg.type, msg.action = m.ns, int(m.id), TYPES[m.kind], MarkerMsg.ADD
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in m.position)
    q.x, q.y, q.z, q.w = (float(v) for v in m.orientation)
    msg.scale.x, msg.scale.y, msg.scale.z = (float(v) for v in m.scale)
    c = msg.color
    c.r, c.g, c.b, c.a = (float(v) for v in m.rgba)
    msg.points = points if points is not None else points_msg(m.points)
    msg.text = m.text
    msg.frame_locked = m.frame_locked
    return msg


@dataclass
class Costs:
    """What the markers cost: wall seconds on the executive's thread (queueing the callbacks) and
    CPU seconds of the worker thread (applying the events, building, converting and publishing the
    markers: its own time, not the time it waits for the interpreter lock or a core)."""

    callbacks: int = 0
    callback_s: float = 0.0
    callback_max_s: float = 0.0
    publishes: int = 0
    worker_s: float = 0.0
    worker_max_s: float = 0.0
    steps: int = 0  # plan steps started

    def line(self) -> str:
        """The costs as one line of text."""
        cb = self.callback_s / max(1, self.callbacks)
        wk = self.worker_s / max(1, self.publishes)
        return (
            f"markers: {self.callbacks} observer calls, {cb * 1e6:.0f} us mean "
            f"({self.callback_max_s * 1e6:.0f} us max) on the executive's thread; "
            f"{self.publishes} publishes, {wk * 1e3:.1f} ms CPU mean ({self.worker_max_s * 1e3:.1f} "
            f"ms max) on the marker thread; {self.steps} steps, "
            f"{self.worker_s / max(1, self.steps) * 1e3:.1f} ms CPU a step on the marker thread"
        )


def wire_bytes(msg) -> bytes:
    """A message as it goes on the wire."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


class WireMarkerArray(MarkerArray):
    """A MarkerArray that goes on the wire as its markers' bytes serialised before (genpy packs a
    marker's points one by one: a few milliseconds for the sphere's cavities). Publishers and
    subscribers see a plain visualization_msgs/MarkerArray."""

    def __init__(self, markers: List[MarkerMsg], wire: List[bytes]):
        super().__init__()
        self.markers = markers
        self._wire = wire

    def serialize(self, buff) -> None:
        """Write the array as MarkerArray.serialize would, from the markers' cached bytes."""
        buff.write(struct.pack("<I", len(self._wire)))
        for b in self._wire:
            buff.write(b)


class MarkerConverter:
    """Turns the scene's markers into messages, reusing the message and wire bytes of a marker seen
    before (the scene hands back the same objects for what did not change) and the points of an
    array seen before (a shape's mesh is shared by every piece of that shape)."""

    _DELETEALL = MarkerMsg(action=MarkerMsg.DELETEALL)

    def __init__(self):
        self._msgs: Dict[Tuple[str, int], Tuple[Marker, MarkerMsg, bytes]] = {}
        self._points: Dict[int, Tuple[np.ndarray, List[Point]]] = {}
        self._deleteall = wire_bytes(self._DELETEALL)

    def __call__(self, markers: List[Marker]) -> WireMarkerArray:
        """A MarkerArray: DELETEALL, then every marker."""
        out, wire = [self._DELETEALL], [self._deleteall]
        seen = {}
        for m in markers:
            key = (m.ns, m.id)
            old = self._msgs.get(key)
            if old is None or old[0] is not m:
                msg = marker_msg(m, self._points_of(m.points))
                old = (m, msg, wire_bytes(msg))
            seen[key] = old
            out.append(old[1])
            wire.append(old[2])
        self._msgs = seen
        live = {id(m.points) for m in markers}
        self._points = {k: v for k, v in self._points.items() if k in live}
        return WireMarkerArray(out, wire)

    def _points_of(self, points: np.ndarray) -> List[Point]:
        hit = self._points.get(id(points))
        if hit is None or hit[0] is not points:
            hit = self._points[id(points)] = (points, points_msg(points))
        return hit[1]


class MarkerPublisher(RunObserver):
    """The run observer that publishes the markers (see the module docstring).

    :param fk: ``fk(arm, q) -> 4x4`` tool transform (default: the WAM's,
        :class:`~dual_arm_htn.kinematics.WamKinematics`).
    :param topic: the MarkerArray topic (relative: in the node's namespace).
    :param now: simulated seconds now (default: rospy's clock).
    :param publish: called with each MarkerArray (default: a latched publisher on ``topic``).
    """

    def __init__(
        self,
        fk: Optional[Callable] = None,
        topic: str = TOPIC,
        now: Optional[Callable[[], float]] = None,
        publish: Optional[Callable[[MarkerArray], None]] = None,
    ):
        if fk is None:
            kin = WamKinematics()
            self.scene = RunScene(kin.fk, tool_positions=kin.tool_positions)
        else:
            self.scene = RunScene(fk)
        self.costs = Costs()
        self._now = now or rospy.get_time
        self._convert = MarkerConverter()
        if publish is None:
            publish = rospy.Publisher(topic, MarkerArray, queue_size=2, latch=True).publish
        self._publish = publish
        self._events: deque = deque()
        self._cv = threading.Condition()
        self._idle = True
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="markers", daemon=True)
        self._thread.start()
        self._post("markers")  # the sphere's cavities before anything happens

    # ---- RunObserver ----------------------------------------------------------------------------
    def observed(self, observation, belief) -> None:
        """See :meth:`RunScene.observed`."""
        self._post("observed", observation, belief)

    def planned(self, plan) -> None:
        """See :meth:`RunScene.planned`."""
        self._post("planned", plan)

    def step_started(self, plan, index: int) -> None:
        """See :meth:`RunScene.step_started` (stamped with the simulated time now)."""
        self.costs.steps += 1
        self._post("step_started", plan, index, self._now())

    def step_finished(self, plan, index: int, ok: bool) -> None:
        """See :meth:`RunScene.step_finished`."""
        self._post("step_finished", plan, index, ok)

    def piece(self, blob, event: str) -> None:
        """See :meth:`RunScene.piece`."""
        self._post("piece", blob, event)

    def finished(self, metrics) -> None:
        """The run ended: publish the last picture before the node exits (bounded wait)."""
        self._post("finished", dict(metrics))
        self.flush(2.0)
        rospy.loginfo(self.costs.line())

    # ---- the worker -----------------------------------------------------------------------------
    def _post(self, name: str, *args) -> None:
        t0 = time.perf_counter()
        with self._cv:
            self._events.append((name, args))
            self._idle = False
            self._cv.notify()
        dt = time.perf_counter() - t0
        self.costs.callbacks += 1
        self.costs.callback_s += dt
        self.costs.callback_max_s = max(self.costs.callback_max_s, dt)

    def flush(self, timeout: float) -> bool:
        """Wait (wall seconds) until every queued event is published; False on time-out."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while not self._idle:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
        return True

    def close(self) -> None:
        """Stop the worker (after publishing what is queued)."""
        self.flush(2.0)
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self._thread.join(2.0)

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._events and not self._stop:
                    self._idle = True
                    self._cv.notify_all()
                    self._cv.wait(0.5)
                if self._stop and not self._events:
                    return
                batch = list(self._events)
                self._events.clear()
            t0 = time.thread_time()
            version = self.scene.version
            for name, args in batch:
                if name == "markers":
                    version = None  # publish the picture as it is
                    continue
                try:
                    getattr(self.scene, name)(*args)
                except Exception:  # noqa: BLE001 - a drawing bug must not stop the robot
                    rospy.logerr(f"markers: {name} failed:\n{traceback.format_exc()}")
            if self.scene.version == version:
                continue  # nothing the picture shows changed (e.g. a step that went well)
            try:
                self._publish(self._convert(self.scene.markers()))
            except Exception:  # noqa: BLE001 - as above; the next event publishes again
                rospy.logerr(f"markers: publishing failed:\n{traceback.format_exc()}")
            dt = time.thread_time() - t0
            self.costs.publishes += 1
            self.costs.worker_s += dt
            self.costs.worker_max_s = max(self.costs.worker_max_s, dt)
