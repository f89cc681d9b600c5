"""The referee of a simulated run (no ROS): what it adds to the run's record and the pictures it
draws. Only the simulator knows how many releases were mistakes; the referee, on the simulator's
side, writes that count into the executive's ``metrics.json`` once the run is over (a robot could
not), and draws the scene before and after from the ground truth.

The ROS node is :mod:`dual_arm_htn.ros.sim_referee_node`.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Dict, Iterable, Optional, Sequence, Tuple

from dual_arm_htn.sim import snapshot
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


def draw_scene(
    world: World,
    joints: Dict[str, Sequence[float]],
    pieces: Iterable[Tuple[str, Sequence[float], Sequence[float], bool]],
    path: Path,
) -> Path:
    """The oblique picture of a state (arm joints, pieces ``(id, position, quaternion,
    inserted)``), drawn in ``world`` (a local copy of the scenario), written as a PNG."""
    snapshot.mirror(world, joints, pieces)
    return snapshot.save_png(path, snapshot.render_scene(world))
