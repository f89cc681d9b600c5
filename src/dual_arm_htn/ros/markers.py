"""The run's markers on ``viz/markers`` (visualization_msgs/MarkerArray, latched), for RViz.

:class:`MarkerPublisher` is one of the executive's run observers. Its callbacks run on the
executive's thread and only queue what happened (a few microseconds); a worker thread applies the
events to a :class:`~dual_arm_htn.viz.scene.RunScene` (those that come together in one go, see
:data:`COALESCE`), converts the markers and publishes the whole picture (a DELETEALL, then every marker), so that a late subscriber gets all of it from the latched
message. A marker goes on the wire as bytes written directly from its numpy points, once: markers
that did not change keep their bytes, so that a step costs the worker the few markers it changed
(the sphere's cavities and the plan's paths, thousands of points, are written once).
"""

from __future__ import annotations

import io
import json
import os
import struct
import threading
import time
import traceback
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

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
#: Wall seconds the worker waits after an event for the ones that follow it before it publishes
#: (a step's end and the next one's start come within a millisecond; a plan right after its
#: observation): one picture for them. RViz draws at 30 fps at most.
COALESCE = 0.02
#: Wall seconds a piece event, a step's end or an observation may wait for the next step's start or
#: the plan, so that a step costs one picture, not two: the piece in the gripper, or the new
#: observation, shows at most this late (a step of the robot in real time lasts seconds).
HOLD = 0.5
#: Events that are worth a picture of their own at once (with what came before them).
EAGER = frozenset(("markers", "planned", "step_started", "finished"))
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
    """What the markers cost the executive's process: on the executive's thread, queueing the
    callbacks (wall seconds, what holds the robot up, and CPU seconds); on the marker thread,
    applying the events, building, converting and publishing the markers (CPU seconds: its own
    time, not the time it waits for the interpreter lock or a core)."""

    callbacks: int = 0
    callback_s: float = 0.0
    callback_max_s: float = 0.0
    callback_cpu_s: float = 0.0
    publishes: int = 0
    worker_s: float = 0.0
    worker_max_s: float = 0.0
    steps: int = 0  # plan steps started

    def as_dict(self) -> dict:
        """The costs, per call, per publish and per executed plan step (ms, us)."""
        steps = max(1, self.steps)
        return {
            "steps": self.steps,
            "observer_calls": self.callbacks,
            "publishes": self.publishes,
            "executive_thread_us_per_call_mean": round(
                self.callback_s / max(1, self.callbacks) * 1e6, 1
            ),
            "executive_thread_us_per_call_max": round(self.callback_max_s * 1e6, 1),
            "executive_thread_cpu_ms_per_step": round(self.callback_cpu_s / steps * 1e3, 3),
            "marker_thread_cpu_ms_per_publish_mean": round(
                self.worker_s / max(1, self.publishes) * 1e3, 2
            ),
            "marker_thread_cpu_ms_per_publish_max": round(self.worker_max_s * 1e3, 2),
            "marker_thread_cpu_ms_per_step": round(self.worker_s / steps * 1e3, 2),
            "cpu_ms_per_step": round((self.worker_s + self.callback_cpu_s) / steps * 1e3, 2),
        }

    def line(self) -> str:
        """The costs as one line of text."""
        d = self.as_dict()
        return (
            f"markers: {self.callbacks} observer calls, {d['executive_thread_us_per_call_mean']:.0f}"
            f" us mean ({d['executive_thread_us_per_call_max']:.0f} us max) on the executive's "
            f"thread; {self.publishes} publishes, {d['marker_thread_cpu_ms_per_publish_mean']:.1f}"
            f" ms CPU mean ({d['marker_thread_cpu_ms_per_publish_max']:.1f} ms max) on the marker "
            f"thread; {self.steps} steps, {d['cpu_ms_per_step']:.2f} ms CPU a step (both threads)"
        )


def wire_bytes(msg) -> bytes:
    """A message as it goes on the wire."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


def _string(text: str) -> bytes:
    b = text.encode("utf-8")
    return struct.pack("<I", len(b)) + b


# Marker's fields from id to frame_locked (genpy's layout: int32 id, type, action; the pose's 7 and
# the scale's 3 float64; the colour's 4 float32; the lifetime's int32 secs, nsecs; uint8).
_FIXED = struct.Struct("<3i10d4f2iB")
#: The empty colours array, text, mesh_resource and mesh_use_embedded_materials after a marker's
#: points, but for the text.
_NO_COLOURS = struct.pack("<I", 0)
_NO_MESH = _string("") + struct.pack("<B", 0)


def points_wire(points: np.ndarray) -> bytes:
    """(N, 3) points as a geometry_msgs/Point[] on the wire: the count, then the float64s."""
    pts = np.ascontiguousarray(np.asarray(points, dtype="<f8").reshape(-1, 3))
    return struct.pack("<I", len(pts)) + pts.tobytes()


def marker_wire(m: Marker, points: Optional[bytes] = None) -> bytes:
    """A plain :class:`Marker` as the bytes of ``marker_msg(m)`` on the wire, written directly
    (genpy packs a marker's points one by one, a Python call a point; here they are one numpy copy).
    ``points``: ``points_wire(m.points)``, already made."""
    # As rospy.Time.from_sec (genpy's rounding), without making one.
    secs = int(m.stamp) if m.stamp > 0 else 0
    nsecs = int((m.stamp - secs) * 1000000000) if m.stamp > 0 else 0
    return b"".join(
        (
            struct.pack("<3I", 0, secs, nsecs),
            _string(m.frame),
            _string(m.ns),
            _FIXED.pack(
                int(m.id),
                TYPES[m.kind],
                MarkerMsg.ADD,
                *(float(v) for v in m.position),
                *(float(v) for v in m.orientation),
                *(float(v) for v in m.scale),
                *(float(v) for v in m.rgba),
                0,
                0,
                bool(m.frame_locked),
            ),
            points if points is not None else points_wire(m.points),
            _NO_COLOURS,
            _string(m.text),
            _NO_MESH,
        )
    )


class _Converted:
    """One marker's wire bytes, and its message once somebody asks for it."""

    __slots__ = ("marker", "wire", "msg")

    def __init__(self, marker: Optional[Marker], wire: bytes, msg: Optional[MarkerMsg] = None):
        self.marker, self.wire, self.msg = marker, wire, msg


class _Section:
    """One section of the scene (a list of markers the scene hands back unchanged while what it
    shows does not change): its markers converted, and all their bytes in one."""

    __slots__ = ("markers", "converted", "wire")

    def __init__(self, markers: List[Marker], converted: List[_Converted]):
        self.markers, self.converted = markers, converted
        self.wire = b"".join(c.wire for c in converted)


class WireMarkerArray(MarkerArray):
    """A MarkerArray that goes on the wire as its markers' bytes, made once per marker by
    :func:`marker_wire`; its ``markers`` (visualization_msgs/Marker) are made only when read (a
    reader in the same process: rospy itself only serialises). Publishers and subscribers see a
    plain visualization_msgs/MarkerArray."""

    # No __slots__ of its own: genpy reads MarkerArray's (``markers``, the property below).

    def __init__(self, sections: List[_Section], points: Callable[[np.ndarray], List[Point]]):
        self._sections = sections
        self._msgs = None
        self._points = points

    @property
    def markers(self) -> List[MarkerMsg]:
        """The markers as messages (made on first use, each kept for the next array)."""
        if self._msgs is None:
            converted = [c for s in self._sections for c in s.converted]
            for c in converted:
                if c.msg is None:
                    c.msg = marker_msg(c.marker, self._points(c.marker.points))
            self._msgs = [c.msg for c in converted]
        return self._msgs

    @markers.setter
    def markers(self, value) -> None:
        raise AttributeError("a WireMarkerArray's markers are its converter's")

    def serialize(self, buff) -> None:
        """Write the array as MarkerArray.serialize would, from the sections' bytes."""
        buff.write(struct.pack("<I", sum(len(s.converted) for s in self._sections)))
        for s in self._sections:
            buff.write(s.wire)


class MarkerConverter:
    """Turns the scene's sections of markers into wire bytes: a section the scene hands back as the
    same list costs nothing; in a changed one, a marker seen before (the same object) keeps its
    bytes, and points seen before (a shape's mesh is shared by every piece of that shape) theirs."""

    _DELETEALL = MarkerMsg(action=MarkerMsg.DELETEALL)

    def __init__(self):
        self._sections: Dict[int, _Section] = {}
        self._done: Dict[Tuple[str, int], _Converted] = {}
        self._points: Dict[int, Tuple[np.ndarray, bytes, Optional[List[Point]]]] = {}
        deleteall = _Converted(None, wire_bytes(self._DELETEALL), self._DELETEALL)
        self._first = _Section([], [deleteall])

    def __call__(self, sections: Sequence[List[Marker]]) -> WireMarkerArray:
        """A MarkerArray: DELETEALL, then every marker of every section."""
        out, kept = [self._first], {}
        for markers in sections:
            section = self._sections.get(id(markers))
            if section is None or section.markers is not markers:
                section = _Section(markers, [self._converted(m) for m in markers])
            kept[id(markers)] = section
            out.append(section)
        if kept.keys() != self._sections.keys():
            self._sections = kept
            self._done = {(c.marker.ns, c.marker.id): c for s in out[1:] for c in s.converted}
            live = {id(c.marker.points) for s in out[1:] for c in s.converted}
            self._points = {k: v for k, v in self._points.items() if k in live}
        return WireMarkerArray(out, self._points_msg)

    def _converted(self, m: Marker) -> _Converted:
        c = self._done.get((m.ns, m.id))
        if c is None or c.marker is not m:
            c = _Converted(m, marker_wire(m, self._cached(m.points)[1]))
        return c

    def _cached(self, points: np.ndarray):
        hit = self._points.get(id(points))
        if hit is None or hit[0] is not points:
            hit = self._points[id(points)] = (points, points_wire(points), None)
        return hit

    def _points_msg(self, points: np.ndarray) -> List[Point]:
        hit = self._cached(points)
        if hit[2] is None:
            hit = self._points[id(points)] = (hit[0], hit[1], points_msg(points))
        return hit[2]


class MarkerPublisher(RunObserver):
    """The run observer that publishes the markers (see the module docstring).

    :param fk: ``fk(arm, q) -> 4x4`` tool transform (default: the WAM's,
        :class:`~dual_arm_htn.kinematics.WamKinematics`).
    :param topic: the MarkerArray topic (relative: in the node's namespace).
    :param now: simulated seconds now (default: rospy's clock).
    :param publish: called with each MarkerArray (default: a latched publisher on ``topic``).
    :param costs: where to write :meth:`Costs.as_dict` as one JSON line when the run has finished
        (None: only logged).
    """

    def __init__(
        self,
        fk: Optional[Callable] = None,
        topic: str = TOPIC,
        now: Optional[Callable[[], float]] = None,
        publish: Optional[Callable[[MarkerArray], None]] = None,
        costs: Optional[Path] = None,
    ):
        if fk is None:
            kin = WamKinematics()
            self.scene = RunScene(kin.fk, tool_positions=kin.tool_positions)
        else:
            self.scene = RunScene(fk)
        self.costs = Costs()
        self._costs_path = None if costs is None else Path(costs)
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
        if self._costs_path is not None:
            tmp = self._costs_path.with_name(f".{self._costs_path.name}.tmp")
            tmp.write_text(json.dumps(self.costs.as_dict()) + "\n")
            os.replace(tmp, self._costs_path)

    # ---- the worker -----------------------------------------------------------------------------
    def _post(self, name: str, *args) -> None:
        t0, c0 = time.perf_counter(), time.thread_time()
        with self._cv:
            self._events.append((name, args))
            self._idle = False
            self._cv.notify()
        dt = time.perf_counter() - t0
        self.costs.callback_cpu_s += time.thread_time() - c0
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
                # What follows soon joins this picture (see COALESCE and HOLD).
                start = time.monotonic()
                while not self._stop:
                    eager = any(name in EAGER for name, _ in self._events)
                    left = start + (COALESCE if eager else HOLD) - time.monotonic()
                    if left <= 0:
                        break
                    self._cv.wait(left)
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
                self._publish(self._convert(self.scene.sections()))
            except Exception:  # noqa: BLE001 - as above; the next event publishes again
                rospy.logerr(f"markers: publishing failed:\n{traceback.format_exc()}")
            dt = time.thread_time() - t0
            self.costs.publishes += 1
            self.costs.worker_s += dt
            self.costs.worker_max_s = max(self.costs.worker_max_s, dt)
