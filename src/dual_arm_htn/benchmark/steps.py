"""Where the seconds of a run go, and how well the plan costs predict them.

Runs the whole system once per case (``scenario:strategy:seed``) and reads each run's step log
(``steps.jsonl``, :mod:`dual_arm_htn.executive.step_log`): the executed seconds by step kind (the
time between steps -- the arms clearing the camera's view, in-hand corrections -- included), and the
relative error of every step's expected cost against its executed duration (steps of a few tenths
of a second, the gripper's, by their absolute error too). Its last line is one JSON::

    python3 -m dual_arm_htn.benchmark.steps --out out/steps s1_five_pieces:F:0 s2_ten_pieces:D:1

``--from`` reads the step logs of runs made before (folders holding steps.jsonl and metrics.json)
instead of running the system.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np

from dual_arm_htn.benchmark.runs import RunFailed, run_system
from dual_arm_htn.executive.step_log import breakdown, step_kind

#: Short scenario names as the benchmarks write them.
SCENARIOS = {"s1": "s1_five_pieces", "s2": "s2_ten_pieces", "s3": "s3_push_required"}


def read_run(folder: Path) -> dict:
    """A run's metrics and step records."""
    metrics = json.loads((folder / "metrics.json").read_text())
    records = [json.loads(line) for line in (folder / "steps.jsonl").read_text().splitlines()]
    return {"metrics": metrics, "records": records}


def errors(records: List[dict]) -> List[dict]:
    """Per step with an expected cost: kind, expected, executed, relative error (executed over
    expected, minus 1)."""
    out = []
    for r in records:
        if r["event"] != "step" or not r["ok"] or r["expected"] <= 0:
            continue
        out.append(
            {
                "kind": step_kind(r),
                "expected": r["expected"],
                "executed": r["executed"],
                "rel": r["executed"] / r["expected"] - 1.0,
            }
        )
    return out


def summary(runs: List[dict]) -> dict:
    """The breakdown over all runs (seconds per run on average) and the error distribution."""
    kinds: Dict[str, Dict[str, float]] = {}
    errs: List[dict] = []
    for run in runs:
        for k, v in breakdown(run["records"]).items():
            acc = kinds.setdefault(k, {"n": 0, "executed": 0.0, "expected": 0.0})
            for f in acc:
                acc[f] += v[f]
        errs += errors(run["records"])
    n = max(1, len(runs))
    per_run = {
        k: {f: round(v[f] / n, 3) for f in ("n", "executed", "expected")}
        for k, v in sorted(kinds.items(), key=lambda kv: -kv[1]["executed"])
    }
    rel = np.abs([e["rel"] for e in errs]) if errs else np.zeros(0)
    dist = {}
    if rel.size:
        dist = {
            "steps": int(rel.size),
            "median_abs_rel": round(float(np.median(rel)), 4),
            "p90_abs_rel": round(float(np.percentile(rel, 90)), 4),
            "max_abs_rel": round(float(rel.max()), 4),
            "within_5pct": round(float(np.mean(rel <= 0.05)), 4),
        }
    by_kind = {}
    for kind in sorted({e["kind"] for e in errs}):
        r = np.array([e["rel"] for e in errs if e["kind"] == kind])
        by_kind[kind] = {
            "n": int(r.size),
            "mean_rel": round(float(r.mean()), 4),
            "max_abs_rel": round(float(np.abs(r).max()), 4),
        }
    return {
        "runs": len(runs),
        "exec_s": [r["metrics"]["exec_s"] for r in runs],
        "seconds_per_run": per_run,
        "error": dist,
        "error_by_kind": by_kind,
    }


def main(argv=None) -> int:
    """Run (or read) the cases; print the breakdown and one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", help="scenario:strategy:seed (s1, s2, s3 for short)")
    ap.add_argument("--out", default="out/steps", help="folder for the runs")
    ap.add_argument("--from", dest="read", nargs="*", default=[], help="run folders to read")
    ap.add_argument("--timeout", type=float, default=600.0, help="wall seconds per run")
    args = ap.parse_args(argv)
    runs = [read_run(Path(f)) for f in args.read]
    if args.cases:
        for case in args.cases:
            scenario, strategy, seed = case.split(":")
            scenario = SCENARIOS.get(scenario, scenario)
            folder = Path(args.out) / f"{scenario}_{strategy}_{seed}"
            try:
                run_system(scenario, strategy, int(seed), folder, args.timeout)
            except RunFailed as e:
                print(f"steps: {e}", file=sys.stderr)
                continue
            runs.append(read_run(folder))
            m = runs[-1]["metrics"]
            print(
                f"{case}: exec {m['exec_s']:.1f} s, replans {m['replans']}, "
                f"inserted {m['inserted']}/{m['pieces']}",
                flush=True,
            )
    out = summary(runs)
    for kind, v in out["seconds_per_run"].items():
        print(
            f"  {kind:22s} n {v['n']:5.1f}  executed {v['executed']:7.2f} s  "
            f"expected {v['expected']:7.2f} s"
        )
    print(json.dumps(out))
    return 0 if runs else 1


if __name__ == "__main__":
    sys.exit(main())
