"""``make soak``: many seeded random cluttered layouts run end to end, to find what fails rarely.

Every run is a whole system run (:mod:`.runs`) of a generated layout (``random-10-clutter``: ten
pieces, about a third of them too close to a neighbour to grasp before a push) with strategy F or
D, seeds from ``--first-seed`` upwards (the seed draws the layout, the camera noise and the motion
planner's samples, so a run can be repeated alone with ``roslaunch dual_arm_htn system.launch
scenario:=random-10-clutter seed:=N strategy:=F``, or a few with ``--only D/1005,F/1001``). The runs go ``--jobs`` at once through
:class:`~.sweep.Sweep`; every record is appended to ``<out>/results.jsonl`` as its run ends. The
last line printed is one JSON object: ``runs``, ``completed`` (runs that inserted every piece),
``mistakes`` (the simulator's count, summed), ``collisions`` and ``limit_violations`` (each record's
``safety``, summed), ``crashes`` (runs whose record says a node died, or that left no final record
of the referee) and ``median_total_s`` (the median ``total_s`` of the completed runs), with
``wall_s`` and the failed runs' seeds beside them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from dual_arm_htn.benchmark.runs import RunSpec, solved
from dual_arm_htn.benchmark.sweep import Progress, Sweep

#: The generated layouts of the soak (sim.scenarios.load's grammar).
SCENARIO = "random-10-clutter"
#: Runs per strategy (D first: its runs are the longest, and a sweep should not end on one).
RUNS = (("D", 20), ("F", 50))


def soak_specs(runs: Sequence[tuple] = RUNS, first_seed: int = 1000) -> List[RunSpec]:
    """The soak's runs: for each (strategy, n) the seeds ``first_seed .. first_seed + n - 1`` (the
    strategies meet the same layouts)."""
    return [
        RunSpec(SCENARIO, strategy, first_seed + k) for strategy, n in runs for k in range(int(n))
    ]


def crashed(record: dict) -> bool:
    """A run whose record says a node died, or that has no final record (the driver's
    ``mistakes`` never came: the run crashed, hung or timed out)."""
    if record.get("mistakes") is None:
        return True
    return "died" in str(record.get("error") or "")


def _safety(record: dict, key: str) -> int:
    value = (record.get("safety") or {}).get(key) or 0
    return len(value) if isinstance(value, (list, tuple)) else int(value)


def summary(records: Sequence[dict]) -> Dict[str, object]:
    """The soak's figures over the runs' records (:mod:`.soak`'s docstring says what each is)."""
    done = [r for r in records if solved(r)]
    totals = [float(r["total_s"]) for r in done if r.get("total_s") is not None]
    return {
        "runs": len(records),
        "completed": len(done),
        "mistakes": sum(int(r.get("mistakes") or 0) for r in records),
        "collisions": sum(_safety(r, "collisions") for r in records),
        "limit_violations": sum(_safety(r, "limit_violations") for r in records),
        "crashes": sum(crashed(r) for r in records),
        "median_total_s": round(statistics.median(totals), 1) if totals else None,
    }


def _only_arg(text: str) -> List[RunSpec]:
    """``D/1005,F/1001`` (the form of the ``failed`` list the soak prints) -> those runs."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        strategy, _, seed = part.partition("/")
        if not strategy.strip() or not seed.strip().isdigit():
            raise argparse.ArgumentTypeError(f"only: STRATEGY/SEED[,...], got {part!r}")
        out.append(RunSpec(SCENARIO, strategy.strip().upper(), int(seed)))
    return out


def _runs_arg(text: str) -> List[tuple]:
    """``F=50,D=20`` -> [("F", 50), ("D", 20)]."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        strategy, _, n = part.partition("=")
        if not strategy or not n.isdigit():
            raise argparse.ArgumentTypeError(f"runs: STRATEGY=N[,...], got {part!r}")
        out.append((strategy.strip().upper(), int(n)))
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the soak; 0 when every target holds (every figure of :func:`summary` as aimed)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/soak", help="output folder")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once on this machine")
    ap.add_argument("--scheduler", default="", help="a Dask scheduler (tcp://host:port)")
    ap.add_argument("--timeout", type=float, default=900.0, help="wall s per run")
    ap.add_argument("--first-seed", type=int, default=1000, help="the first layout's seed")
    ap.add_argument(
        "--runs",
        type=_runs_arg,
        default=list(RUNS),
        help="runs per strategy, e.g. D=20,F=50 (a short try: D=1,F=2)",
    )
    ap.add_argument(
        "--only",
        type=_only_arg,
        default=None,
        help="just these runs, e.g. D/1005,F/1001 (a soak's failed list, run again)",
    )
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    results.write_text("")
    specs = args.only or soak_specs(args.runs, args.first_seed)
    bar = Progress(len(specs))
    sweep = Sweep(
        out / "runs", results, args.jobs, args.scheduler or None, args.timeout, bar.update
    )
    records = sweep.run(specs)
    figures = summary(records)
    failed = [f"{r.get('strategy')}/{r.get('seed')}" for r in records if not solved(r)]
    print(json.dumps({"failed": failed, "wall_s": round(time.monotonic() - t0, 1)}), flush=True)
    print(json.dumps(figures), flush=True)
    ok = (
        figures["runs"] > 0
        and figures["completed"] >= 0.98 * figures["runs"]
        and not any(figures[k] for k in ("mistakes", "collisions", "limit_violations", "crashes"))
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
