"""The ``rviz_screenshots`` node of ``make demo-rviz``: pictures of the RViz window at moments of the
run, recognised from what the run publishes (never from the clock).

Moments (:data:`MOMENTS`), each taken once, into ``~out`` as ``rviz_<n>_<moment>.png``:

- ``first_observation``: the first markers that show pieces (the run is planning);
- ``dual_arm_move``: the step being executed moves both arms (``plan_current`` has both paths);
- ``close_examination``: the step being executed is an ``examine`` (the picker holds the piece up
  to the camera);
- ``end``: the executive's last progress (``finished`` or ``stopped``), or the executive is gone.

A screenshot is the whole X screen (ImageMagick's ``import -window root``; RViz's window fills it),
taken a moment after its trigger so that RViz has drawn what triggered it. The node ends after the
last one (``make demo-rviz`` marks it required: the launch ends with it).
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

MOMENTS = ("first_observation", "dual_arm_move", "close_examination", "end")
#: Wall seconds between a trigger and its picture: RViz draws a frame every ~30-100 ms with software
#: OpenGL; what triggered a picture lasts longer than this (planning after an observation, the dwell
#: of an examination) except a dual-arm move, taken at once.
SETTLE = {"first_observation": 0.8, "dual_arm_move": 0.0, "close_examination": 0.4, "end": 0.8}
#: Wall seconds allowed to ImageMagick for one picture, and to RViz to come up.
IMPORT_TIMEOUT = 20.0
RVIZ_TIMEOUT = 60.0


def moment_of_markers(msg: MarkerArray, taken) -> Optional[str]:
    """The moment a MarkerArray makes (None: none, or taken already)."""
    current = {m.id for m in msg.markers if m.ns == "plan_current"}
    status = [m.text for m in msg.markers if m.ns == "status"]
    step = status[0].split(": ", 1)[-1] if status else ""
    if "first_observation" not in taken and any(m.ns == "pieces" for m in msg.markers):
        return "first_observation"
    if "dual_arm_move" not in taken and current >= {0, 1}:
        return "dual_arm_move"
    if "close_examination" not in taken and step.startswith("examine("):
        return "close_examination"
    return None


def moment_of_progress(msg: Progress, taken) -> Optional[str]:
    """The moment a progress message makes (the run's end)."""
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
        self.done = threading.Event()

    def trigger(self, moment: Optional[str]) -> None:
        """Take the picture of a moment unless it was taken (runs in the caller's thread)."""
        with self._lock:
            if moment is None or moment in self.taken:
                return
            self.taken.append(moment)
        time.sleep(SETTLE[moment])
        path = self.out / f"rviz_{MOMENTS.index(moment) + 1}_{moment}.png"
        cmd = ["import", "-display", self.display, "-window", "root", str(path)]
        try:
            subprocess.run(cmd, check=True, timeout=IMPORT_TIMEOUT, capture_output=True)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as e:
            rospy.logerr(f"rviz_screenshots: {moment}: {' '.join(cmd)} failed: {e}")
        else:
            self.files.append(path)
            rospy.loginfo(f"rviz_screenshots: {moment}: {path}")
        if moment == "end":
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


def main() -> int:
    """Parse ~out, take the pictures, exit 0 when every one was taken."""
    rospy.init_node("rviz_screenshots")
    out = Path(rospy.get_param("~out", "out/demo-rviz"))
    shots = Screenshots(out)
    topic, progress = rospy.resolve_name("viz/markers"), rospy.resolve_name("htn/progress")
    deadline = time.monotonic() + RVIZ_TIMEOUT
    while not _subscribed(topic, "rviz") and time.monotonic() < deadline:
        time.sleep(0.1)
    if not _subscribed(topic, "rviz"):
        rospy.logerr(f"rviz_screenshots: RViz did not subscribe to {topic} in {RVIZ_TIMEOUT:.0f} s")
    # Callbacks run on rospy's threads, one per topic: a picture holds up only its own topic.
    rospy.Subscriber(
        "viz/markers",
        MarkerArray,
        lambda m: shots.trigger(moment_of_markers(m, shots.taken)),
        queue_size=1,
    )
    rospy.Subscriber(
        "htn/progress",
        Progress,
        lambda m: shots.trigger(moment_of_progress(m, shots.taken)),
        queue_size=10,
    )
    # The executive may die without a last progress message: its publisher going away ends it too.
    seen = False
    while not rospy.is_shutdown() and not shots.done.is_set():
        up = _published(progress)
        seen = seen or bool(up)
        if seen and up is False:
            shots.trigger("end")
        shots.done.wait(1.0)
    missing = [m for m in MOMENTS if m not in shots.taken]
    if missing:
        rospy.logwarn(f"rviz_screenshots: no picture of {', '.join(missing)} (the run had none)")
    print(f"rviz_screenshots: {len(shots.files)} pictures in {out}", flush=True)
    return 0 if not missing else 1
