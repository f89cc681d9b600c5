"""The ``rviz_screenshots`` node of ``make demo-rviz``: pictures of the RViz window at moments of the
run, recognised from what the run publishes (never from the clock).

Moments (:data:`MOMENTS`), each taken once, into ``~out`` as ``rviz_<n>_<moment>.png``:

- ``first_observation``: the first markers that show pieces (the run is about to plan);
- ``dual_arm_move``: the step being executed is a ``move_j_both`` (the status marker says so);
- ``close_examination``: the executive reports a close look (progress ``examine``, or a re-plan
  because of one): the picker holds the piece up to the camera, whose view RViz shows;
- ``end``: the executive's last progress (``finished`` or ``stopped``), or the executive is gone.

A screenshot is the whole X screen (ImageMagick's ``import -window root``; RViz's window fills it),
taken in a thread of its own a moment after its trigger so that RViz has drawn what triggered it.

The executive starts as soon as the system is up, which may be before RViz draws anything: the
node therefore gates the start of the run. The executive's ``perception/observe`` is remapped to ``~observe`` (launch/demo_rviz.launch),
which this node advertises only once RViz is up, and forwards to perception. The node ends after
the last picture and once the run's record ``~wait_for`` (a ``metrics.json``) is final, its
``mistakes`` set (the simulated driver completes it after the run's end): the launch marks it
required, so the launch ends with it.
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path
from typing import List, Optional

import rospy
from visualization_msgs.msg import MarkerArray

from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import CallError, Service
from dual_arm_htn.sim.referee import read_metrics
from dual_arm_htn.srv import Observe, ObserveResponse

MOMENTS = ("first_observation", "dual_arm_move", "close_examination", "end")
#: Wall seconds between a trigger and its picture, for RViz to draw what triggered it (a frame
#: every ~35 ms with software OpenGL) and, for a move, for the arms to be under way (the robot of
#: demo-rviz moves in real time: a dual-arm move takes seconds, a close look about two).
SETTLE = {"first_observation": 0.3, "dual_arm_move": 1.0, "close_examination": 0.3, "end": 0.5}
#: Wall seconds allowed to ImageMagick for one picture, to RViz to come up, and for RViz to load
#: the robot and draw its first frames once it has subscribed (the first frames come late on a
#: loaded machine: the whole system starts at once).
IMPORT_TIMEOUT = 20.0
RVIZ_TIMEOUT = 90.0
RVIZ_WARM_UP = 3.0
#: Wall seconds to wait, after the last picture, for the record ``~wait_for`` to be final.
WAIT_FOR_TIMEOUT = 60.0


def picture_name(moment: str) -> str:
    """The file a moment's picture goes to: ``rviz_<n>_<moment>.png``."""
    return f"rviz_{MOMENTS.index(moment) + 1}_{moment}.png"


def moment_of_markers(msg: MarkerArray, taken) -> Optional[str]:
    """The moment a MarkerArray makes (None: none, or taken already)."""
    if "first_observation" not in taken and any(m.ns == "pieces" for m in msg.markers):
        return "first_observation"
    status = [m.text for m in msg.markers if m.ns == "status"]
    step = status[0].split("\n")[0].split(": ", 1)[-1] if status else ""
    if "dual_arm_move" not in taken and step.startswith("move_j_both("):
        return "dual_arm_move"
    return None


def moment_of_progress(msg: Progress, taken) -> Optional[str]:
    """The moment a progress message makes: a close look, or the run's end."""
    look = msg.phase == "examine" or (msg.phase == "replan" and msg.message.startswith("examined"))
    if "close_examination" not in taken and look:
        return "close_examination"
    if "end" not in taken and msg.phase in ("finished", "stopped"):
        return "end"
    return None


class Screenshots:
    """Takes the pictures (see the module docstring).

    :param out: folder for the PNG files.
    :param display: the X display (default: ``$DISPLAY``).
    """

    def __init__(self, out: Path, display: Optional[str] = None):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.display = display or os.environ.get("DISPLAY", "")
        self.taken: List[str] = []
        self.files: List[Path] = []
        self._lock = threading.Lock()
        self._threads: List[threading.Thread] = []
        self.done = threading.Event()

    def trigger(self, moment: Optional[str]) -> None:
        """Take the picture of a moment unless it was taken; returns at once (a picture takes
        ~0.1 s, during which the next moment may come)."""
        with self._lock:
            if moment is None or moment in self.taken:
                return
            self.taken.append(moment)
            t = threading.Thread(
                target=self._take, args=(moment, time.monotonic(), rospy.get_time()), daemon=True
            )
            self._threads.append(t)
        t.start()

    def _take(self, moment: str, wall: float, sim: float) -> None:
        time.sleep(SETTLE[moment])
        path = self.out / picture_name(moment)
        cmd = ["import", "-display", self.display, "-window", "root", str(path)]
        try:
            subprocess.run(cmd, check=True, timeout=IMPORT_TIMEOUT, capture_output=True)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as e:
            rospy.logerr(f"rviz_screenshots: {moment}: {' '.join(cmd)} failed: {e}")
        else:
            with self._lock:
                self.files.append(path)
            rospy.loginfo(
                f"rviz_screenshots: {moment}: {path} (triggered at {sim:.2f} s simulated, "
                f"written {time.monotonic() - wall:.2f} s later, at {rospy.get_time():.2f} s)"
            )
        if moment == "end":
            # The last picture: wait for the others still being written, then let main end.
            for t in list(self._threads):
                if t is not threading.current_thread():
                    t.join(IMPORT_TIMEOUT)
            self.done.set()


def _system_state():
    """The master's (publishers, subscribers, services), or None when it does not answer."""
    try:
        code, _, state = rospy.get_master().getSystemState()
    except OSError:
        return None
    return state if code == 1 else None


def _subscribed(topic: str, node_suffix: str) -> bool:
    """A node whose name ends with ``node_suffix`` subscribes to ``topic``."""
    state = _system_state()
    return bool(state) and any(
        t == topic and any(n.endswith(node_suffix) for n in ns) for t, ns in state[1]
    )


def _published(topic: str) -> Optional[bool]:
    """Someone publishes ``topic`` (None: the master did not answer)."""
    state = _system_state()
    return None if state is None else any(t == topic and ns for t, ns in state[0])


def _wait_for_rviz(topic: str) -> None:
    """Until RViz subscribes to the markers and has had time to draw (bounded)."""
    deadline = time.monotonic() + RVIZ_TIMEOUT
    while not _subscribed(topic, "rviz") and time.monotonic() < deadline:
        if rospy.is_shutdown():
            return
        time.sleep(0.1)
    if not _subscribed(topic, "rviz"):
        rospy.logerr(f"rviz_screenshots: RViz did not subscribe to {topic} in {RVIZ_TIMEOUT:.0f} s")
        return
    time.sleep(RVIZ_WARM_UP)


def main() -> int:
    """Parse ~out, open the gate, take the pictures; exit 0 when every one was taken."""
    rospy.init_node("rviz_screenshots")
    out = Path(rospy.get_param("~out", "out/demo-rviz"))
    shots = Screenshots(out)
    topic, progress = rospy.resolve_name("viz/markers"), rospy.resolve_name("htn/progress")
    rospy.Subscriber(
        "viz/markers",
        MarkerArray,
        lambda m: shots.trigger(moment_of_markers(m, shots.taken)),
        queue_size=20,
    )
    rospy.Subscriber(
        "htn/progress",
        Progress,
        lambda m: shots.trigger(moment_of_progress(m, shots.taken)),
        queue_size=20,
    )
    _wait_for_rviz(topic)
    perception = Service("perception/observe", Observe, timeout=60.0)

    def observe(_req):
        try:
            r = perception()
        except CallError as e:
            return ObserveResponse(success=False, error=str(e))
        return ObserveResponse(r.success, r.error, r.blobs, r.S, r.P, r.stamp)

    rospy.Service("~observe", Observe, observe)  # the gate opens: the run starts
    # The executive may die without a last progress message: its publisher going away ends it too.
    seen = False
    while not rospy.is_shutdown() and not shots.done.is_set():
        up = _published(progress)
        seen = seen or bool(up)
        if seen and up is False:
            shots.trigger("end")
        shots.done.wait(1.0)
    # The record the simulated driver finishes after the run's end: the launch ends with this node,
    # so it waits for it (bounded).
    record = str(rospy.get_param("~wait_for", ""))
    deadline = time.monotonic() + WAIT_FOR_TIMEOUT
    while record and not rospy.is_shutdown() and time.monotonic() < deadline:
        if (read_metrics(Path(record)) or {}).get("mistakes") is not None:
            break
        time.sleep(0.2)
    missing = [m for m in MOMENTS if m not in shots.taken]
    if missing:
        rospy.logwarn(f"rviz_screenshots: no picture of {', '.join(missing)} (the run had none)")
    print(f"rviz_screenshots: {len(shots.files)} pictures in {out}", flush=True)
    return 0 if not missing else 1
