"""The referee of a simulated run (no ROS): what it adds to the run's record and the pictures it
draws. Only the simulator knows how many releases were mistakes; the referee, on the simulator's
side, writes that count into the executive's ``metrics.json`` once the run is over (a robot could
not), and draws the scene before and after.

:class:`RunReferee` works in the simulator's own process, on its own :class:`World` (the one whose
physics the run is): the pictures are drawn from it, the safety invariants
(:mod:`dual_arm_htn.sim.safety`) are checked on every joint state the simulator publishes, with its
own collision test of the state it is in, and the mistake count is the world's. Its ROS side is
:mod:`dual_arm_htn.ros.sim_referee`, a part of the ``wam_driver`` node.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Dict, Optional

from dual_arm_htn.sim import safety, snapshot
from dual_arm_htn.sim import trajectory as tr
from dual_arm_htn.sim.world import World

#: The executive's last progress phases: the run is over.
FINAL_PHASES = ("finished", "stopped")
#: The keys of the metrics line, in its order.
KEYS = (
    "scenario",
    "strategy",
    "seed",
    "plan_s",
    "exec_s",
    "total_s",
    "replans",
    "mistakes",
    "inserted",
    "pieces",
    "completed",
    "error",
    "wall_s",
)
EXECUTIVE_DIED = "executive died"


def final_record(
    metrics: Optional[dict], mistakes: int, run: Dict[str, object], died: bool
) -> dict:
    """The run's record with the simulator's mistake count.

    :param metrics: what the executive wrote (None: nothing, or nothing readable).
    :param mistakes: the simulator's count of releases at another shape's cavity.
    :param run: ``scenario``, ``strategy``, ``seed`` of the run (for a record the executive did
        not write) and ``inserted``, ``pieces`` from the ground truth.
    :param died: the executive ended without its last progress message.
    :returns: every key of the metrics line; a run whose executive died is not completed, its error
        says so (and what the executive had written, if anything, is kept).
    """
    out = {k: None for k in KEYS}
    out.update({k: run.get(k) for k in ("scenario", "strategy", "seed", "inserted", "pieces")})
    out.update(metrics or {})
    out["mistakes"] = int(mistakes)
    if died:
        out["completed"] = False
        out["error"] = EXECUTIVE_DIED
    elif out.get("completed") is None:
        out["completed"] = bool(out.get("inserted") == out.get("pieces") and out.get("pieces"))
    if out.get("error") is None:
        out["error"] = ""
    extra = {k: v for k, v in out.items() if k not in KEYS}
    return {**{k: out[k] for k in KEYS}, **extra}


def read_metrics(path: Path) -> Optional[dict]:
    """The JSON object in ``path``, or None when it is missing or not an object."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def write_json_atomic(path: Path, record: dict) -> None:
    """Replace ``path`` by ``record`` as one JSON line, atomically (a reader sees the old file or
    the new one, never a part)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent))
    try:
        os.fchmod(fd, 0o644)  # as the file it replaces (mkstemp makes it private)
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(record) + "\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class RunReferee:
    """The referee of one run, in the process that owns ``world`` (every method is called from
    the thread that steps it: PyBullet is not thread-safe).

    :param world: the simulated world of the run (not a copy).
    :param out: the run's folder (``metrics.json``, the pictures).
    :param run: ``scenario``, ``strategy``, ``seed`` of the run (for a record the executive did not
        write, and the safety verdict's strategy).
    :param margins: the safety check's measurement margins.
    """

    def __init__(self, world: World, out: Path, run: Dict[str, object], margins=None):
        self.world = world
        self.out = Path(out)
        self.run = dict(run)
        self.monitor = safety.SafetyMonitor(
            safety.load_limits(), margins or safety.Margins(), safety.live_contact_check(world)
        )
        #: The record, once written: the referee's work is done.
        self.record: Optional[dict] = None
        # A picture of an earlier run in the same folder is not this run's end.
        (self.out / "scene_after.png").unlink(missing_ok=True)

    def draw(self, name: str) -> Path:
        """The oblique picture of the world now, ``<out>/<name>``."""
        return snapshot.save_png(self.out / name, snapshot.render_scene(self.world))

    def sample(self, stamp: float, names, positions, velocities) -> None:
        """A joint state the simulator published (the world is in that state now)."""
        if self.record is None:
            self.monitor.sample(stamp, names, positions, velocities)

    def motion_ended(self, outcome: tr.Outcome) -> None:
        """An arm's motion ended: a collision that stopped it counts."""
        if outcome.status == tr.PATH_TOLERANCE and "collision" in outcome.error:
            self.monitor.reported_collision(outcome.error)

    def finish(self, metrics: Optional[dict], died: bool) -> dict:
        """``scene_after.png`` and the run's record: the executive's ``metrics`` with the world's
        mistake count and the safety verdict, written atomically to ``<out>/metrics.json``.

        :param metrics: what the executive wrote (None: nothing).
        :param died: the executive ended without its last progress message.
        """
        self.draw("scene_after.png")
        st = self.world.world_state()
        run = {**self.run, "inserted": st["inserted"], "pieces": len(st["pieces"])}
        record = final_record(metrics, st["mistakes"], run, died)
        record["safety"] = self.monitor.verdict(str(self.run.get("strategy", "")), st["mistakes"])
        write_json_atomic(self.out / "metrics.json", record)
        self.record = record
        return record
