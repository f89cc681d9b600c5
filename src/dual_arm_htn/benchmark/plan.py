"""``make bench-plan``: planning time of the whole system on s1_five_pieces with strategies F, D and E
(3 seeds each), against the paper's Table I(a) (F 24.7 s, D 74.8 s, E 264.4 s; 4.98 s per re-plan).

Prints one JSON line last: ``{"plan_F_s", "plan_D_s", "plan_E_s", "replan_s", ...}`` — medians of
the runs' ``plan_s`` and the median wall time of one re-plan; writes ``plan.json`` and ``plan.png``.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from dual_arm_htn.benchmark.runs import RunFailed, run_system

PAPER_PLAN_S = {"F": 24.7, "D": 74.8, "E": 264.4}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--strategies", default="FDE")
    ap.add_argument("--scenario", default="s1_five_pieces")
    args = ap.parse_args()
    out = Path(args.out)
    runs = []
    replans = []
    for strategy in args.strategies:
        for seed in range(args.seeds):
            d = out / "plan" / f"{strategy}_{seed}"
            try:
                m = run_system(args.scenario, strategy, seed, d)
            except RunFailed as e:
                print(f"run failed: {e}", flush=True)
                runs.append({"strategy": strategy, "seed": seed, "error": str(e)})
                continue
            print(json.dumps(m), flush=True)
            runs.append(m)
            rp = d / "replans.json"
            if rp.exists():
                replans += json.loads(rp.read_text())["replan_s"]
    result = {}
    for strategy in args.strategies:
        xs = [r["plan_s"] for r in runs if r.get("strategy") == strategy and "plan_s" in r]
        result[f"plan_{strategy}_s"] = round(statistics.median(xs), 3) if xs else None
        ex = [r["exec_s"] for r in runs if r.get("strategy") == strategy and "exec_s" in r]
        result[f"exec_{strategy}_s"] = round(statistics.median(ex), 1) if ex else None
    result["replan_s"] = round(statistics.median(replans), 4) if replans else None
    result["runs"] = len([r for r in runs if "plan_s" in r])
    # Every record has "error" now ("" when the run solved the puzzle): a failed run has a reason.
    result["failed_runs"] = len([r for r in runs if r.get("error")])
    (out / "plan.json").write_text(json.dumps({"summary": result, "runs": runs}, indent=1))
    try:
        # Optional dependency: the chart needs matplotlib; the figures do not.
        from dual_arm_htn.benchmark.charts import bars

        bars(
            out / "plan.png",
            "Planning time on s1 (s, log scale): this system vs the paper",
            {s: (result.get(f"plan_{s}_s"), PAPER_PLAN_S[s]) for s in args.strategies},
            ("dual_arm_htn", "paper"),
            log=True,
        )
    except ImportError as e:
        print(f"no chart: {e}")
    print(json.dumps(result))
    return 0 if result["failed_runs"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
