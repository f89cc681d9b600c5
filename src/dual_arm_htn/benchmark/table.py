"""``make bench-table``: the paper's Table I re-run on this system.

The same experiment: strategies A-F on s1_five_pieces (Fig. 4a), A, B, C, D, F on s2_ten_pieces
(Fig. 4b) and D, F on s3_push_required (Fig. 4c), several seeds each (the paper ran five). Writes
``table.md`` (mean ± standard deviation of the planning, execution and total time; re-plans and
mistakes as a value or [min, max]), ``table.json``, ``table.png``; prints one JSON line last.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Dict, List

from dual_arm_htn.benchmark.runs import RunFailed, run_system
from dual_arm_htn.htn.registry import LETTERS

EXPERIMENT = {
    "s1_five_pieces": LETTERS,
    "s2_ten_pieces": "ABCDF",
    "s3_push_required": "DF",
}
#: Table I of the paper: total time (s) per scenario and strategy.
PAPER_TOTAL = {
    "s1_five_pieces": {"A": 140.3, "B": 165.6, "C": 140.7, "D": 168.2, "E": 359.1, "F": 116.3},
    "s2_ten_pieces": {"A": 280.8, "B": 325.7, "C": 279.6, "D": 425.0, "F": 218.1},
    "s3_push_required": {"D": 183.7, "F": 132.3},
}


def _ms(xs: List[float]) -> str:
    if not xs:
        return "-"
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return f"{statistics.mean(xs):.1f} ± {sd:.1f}"


def _range(xs: List) -> str:
    xs = [x for x in xs if x is not None]
    if not xs:
        return "-"
    lo, hi = min(xs), max(xs)
    return str(lo) if lo == hi else f"[{lo}, {hi}]"


def table(runs: List[dict]) -> str:
    """Markdown tables, one per scenario, in the layout of Table I."""
    out = []
    for scenario, strategies in EXPERIMENT.items():
        rows = [r for r in runs if r.get("scenario") == scenario]
        if not rows:
            continue
        out.append(f"**{scenario}**\n")
        out.append(
            "| Alg. | Plan. (s) | Exe. (s) | Time (s) | #Re-plan | #Mist. | solved | paper Time (s) |"
        )
        out.append("|---|---|---|---|---|---|---|---|")
        for s in strategies:
            rs = [r for r in rows if r["strategy"] == s]
            if not rs:
                continue
            solved = sum(r["inserted"] == r["pieces"] for r in rs)
            out.append(
                f"| {s} | {_ms([r['plan_s'] for r in rs])} | {_ms([r['exec_s'] for r in rs])} | "
                f"{_ms([r['total_s'] for r in rs])} | {_range([r['replans'] for r in rs])} | "
                f"{_range([r['mistakes'] for r in rs])} | {solved}/{len(rs)} | "
                f"{PAPER_TOTAL[scenario][s]} |"
            )
        out.append("")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--scenarios", default=",".join(EXPERIMENT))
    args = ap.parse_args()
    out = Path(args.out)
    runs: List[dict] = []
    failed = 0
    for scenario in args.scenarios.split(","):
        for strategy in EXPERIMENT[scenario]:
            for seed in range(args.seeds):
                d = out / "table" / f"{scenario}_{strategy}_{seed}"
                try:
                    m = run_system(scenario, strategy, seed, d)
                except RunFailed as e:
                    print(f"run failed: {e}", flush=True)
                    failed += 1
                    continue
                print(json.dumps(m), flush=True)
                runs.append(m)
    md = table(runs)
    (out / "table.md").write_text(md + "\n")
    (out / "table.json").write_text(json.dumps(runs, indent=1))
    print(md)
    summary: Dict[str, float] = {}
    groups = {}
    for scenario, strategies in EXPERIMENT.items():
        for s in strategies:
            rs = [r["total_s"] for r in runs if r["scenario"] == scenario and r["strategy"] == s]
            if rs:
                summary[f"{scenario[:2]}_{s}_total_s"] = round(statistics.mean(rs), 1)
                groups[f"{scenario[:2]} {s}"] = (statistics.mean(rs), PAPER_TOTAL[scenario][s])
    try:
        from dual_arm_htn.benchmark.charts import bars

        bars(
            out / "table.png",
            "Total time per run (s): this system vs the paper's Table I",
            groups,
            ("dual_arm_htn", "paper"),
        )
    except ImportError as e:
        print(f"no chart: {e}")
    summary["runs"] = len(runs)
    summary["failed_runs"] = failed
    print(json.dumps(summary))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
