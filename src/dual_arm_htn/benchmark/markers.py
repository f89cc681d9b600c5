"""What the RViz markers cost the executive in whole runs of the system: ``system.launch`` as
``make bench`` runs it (every node on this machine's cores), strategy F on a scenario, the
executive's marker publisher measuring itself (``<out>/markers.json``, see
:class:`~dual_arm_htn.ros.markers.Costs`).

Per executed plan step, in the executive's process: the CPU of the executive's thread queueing the
observer calls, and the CPU of the marker thread (applying the events, building, converting and
serialising the markers, publishing them); their sum is the figure to keep under 2 ms. Nothing
subscribes to ``viz/markers`` here (as in ``make bench``): rospy then skips its own copy of the
array, about a tenth of a millisecond a picture; the marker thread's work is the same with RViz
watching (markers.test's client subscribes: the executive logs the same figures there).

One JSON line last::

    python3 -m dual_arm_htn.benchmark.markers --scenario s1_five_pieces --runs 3
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import List, Optional

from dual_arm_htn.benchmark.runs import RunFailed, run_system

#: Wall seconds the executive may take to write markers.json after the run's final record (it
#: writes it before its last progress message, which the referee waits for: normally none).
COSTS_WAIT = 5.0


def read_costs(path: Path, timeout: float = COSTS_WAIT) -> Optional[dict]:
    """The executive's markers.json, waiting for it up to ``timeout`` wall seconds; None if none."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return json.loads(Path(path).read_text())
        except (OSError, ValueError):
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.1)


def summary(scenario: str, costs: List[dict], records: List[dict]) -> dict:
    """The runs' costs in one record: per step the mean and the worst run of each figure."""

    def stat(key: str) -> dict:
        values = [c[key] for c in costs]
        return {"mean": round(statistics.mean(values), 3), "max": round(max(values), 3)}

    return {
        "scenario": scenario,
        "strategy": "F",
        "runs": len(costs),
        "solved": sum(bool(r.get("completed")) for r in records),
        "steps": [c["steps"] for c in costs],
        "publishes": [c["publishes"] for c in costs],
        "cpu_ms_per_step": stat("cpu_ms_per_step"),
        "marker_thread_cpu_ms_per_step": stat("marker_thread_cpu_ms_per_step"),
        "executive_thread_cpu_ms_per_step": stat("executive_thread_cpu_ms_per_step"),
        "executive_thread_us_per_call_mean": stat("executive_thread_us_per_call_mean"),
        "executive_thread_us_per_call_max": stat("executive_thread_us_per_call_max"),
        "marker_thread_cpu_ms_per_publish_max": stat("marker_thread_cpu_ms_per_publish_max"),
        "each_run_cpu_ms_per_step": [c["cpu_ms_per_step"] for c in costs],
    }


def main(argv=None) -> int:
    """Run the system ``--runs`` times, print each run's costs and the summary (one JSON line)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="s1_five_pieces")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument(
        "--out", type=Path, default=None, help="runs' folder (default: a temporary one)"
    )
    ap.add_argument("--timeout", type=float, default=600.0, help="wall s a run may take")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_markers_"))
    costs, records = [], []
    for i in range(args.runs):
        out = root / f"{args.scenario}_F_{args.seed}_{i}"
        (out / "markers.json").unlink(missing_ok=True)
        try:
            records.append(run_system(args.scenario, "F", args.seed, out, args.timeout))
        except RunFailed as e:
            raise SystemExit(f"markers benchmark: {e}") from None
        c = read_costs(out / "markers.json")
        if c is None:
            raise SystemExit(f"markers benchmark: the executive wrote no {out / 'markers.json'}")
        print(json.dumps({"run": i, **c}), flush=True)
        costs.append(c)
    print(json.dumps(summary(args.scenario, costs, records)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
