"""``make bench``: the paper's Table I as the paper ran it, and the best order of s1.

1. Table I (:mod:`.table`): every (scenario, strategy) of the experiment, ``--seeds`` seeds each,
   and, beside them, the cost of every order of s1's pieces computed from the framework's plans
   on each seed (:mod:`.orders`);
2. the best :data:`~.orders.EXECUTED` orders (by mean computed cost) executed for real on every
   seed, with the executive's order fixed (its ``order`` launch arg).

Runs go ``--jobs`` at once on this machine, or to a Dask distributed cluster (``--scheduler
tcp://host:port``), longest first. Writes into ``--out``:

- ``results.jsonl``: one record per run (the metrics line, failed runs too, with ``run``: what was
  run), appended as each run ends; ``orders.jsonl``: one record per order computation;
- ``table1.md`` (Table I in the paper's layout, the paper's figures beside, each strategy's
  execution time over the best order's on s1, the best orders), ``table1.png``;
- ``runs/<scenario>_<strategy>_<seed>[_<tag>]/``: each run's folder (metrics.json, plan.txt,
  pictures, logs).

Prints a progress bar (stderr) and one JSON line last: ``{"s1": {"A": {"plan_s", "exec_s",
"total_s", "replans", "mistakes", "solved"}, ...}, "s2": ..., "s3": ..., "optimal_exec_s1",
"optimal_cost_s1", "runs", "failed_runs", "wall_s"}`` (means over seeds).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from dual_arm_htn.benchmark import orders as best_order
from dual_arm_htn.benchmark import table
from dual_arm_htn.benchmark.runs import RunSpec, solved
from dual_arm_htn.benchmark.sweep import Progress, Sweep, longest_first

#: The scenario whose orders are all evaluated (the paper's §VI did it on its first).
ORDER_SCENARIO = "s1_five_pieces"
#: The strategy whose domain plans the orders and runs them (D, E, F share the framework's).
ORDER_STRATEGY = "F"

#: Rough wall seconds of a run (run_s of a five-seed make bench, two at once: start-up included),
#: to start the longest first: only the order of the runs depends on it.
_RUN_S = {
    "s1_five_pieces": {"A": 12.0, "B": 16.0, "C": 12.0, "D": 11.0, "E": 12.0, "F": 12.0},
    "s2_ten_pieces": {"A": 22.0, "B": 27.0, "C": 23.0, "D": 20.0, "E": 30.0, "F": 20.0},
    "s3_push_required": {"A": 17.0, "B": 22.0, "C": 19.0, "D": 20.0, "E": 47.0, "F": 16.0},
}
#: ... of an order computation (120 orders planned), and of a run with a fixed order.
_ORDERS_S, _FIXED_ORDER_S = 25.0, 10.0


def expected_wall(spec: RunSpec) -> float:
    """A rough guess of a run's wall seconds (for the order of the sweep only)."""
    if spec.kind == "orders":
        return _ORDERS_S
    if spec.tag.startswith("order_"):
        return _FIXED_ORDER_S
    return _RUN_S.get(spec.scenario, {}).get(spec.strategy, 20.0)


def table_specs(seeds: int, scenarios: Sequence[str], strategies: str = "") -> List[RunSpec]:
    """The runs of Table I (``strategies``: only those letters, e.g. for a short sweep)."""
    return [
        RunSpec(sc, s, seed)
        for sc in scenarios
        for s in table.EXPERIMENT[sc]
        if not strategies or s in strategies
        for seed in range(seeds)
    ]


def order_specs(seeds: int) -> List[RunSpec]:
    """The order computations of s1, one per seed."""
    return [
        RunSpec(ORDER_SCENARIO, ORDER_STRATEGY, seed, tag="orders", kind="orders")
        for seed in range(seeds)
    ]


def executed_order_specs(ranked, seeds: int) -> List[RunSpec]:
    """Real runs of the best orders (the executive's ``order`` parameter), every seed."""
    return [
        RunSpec(
            ORDER_SCENARIO,
            ORDER_STRATEGY,
            seed,
            args=(("order", key.replace("-", ",")),),
            tag=f"order_{key}",
        )
        for key, _ in ranked[: best_order.EXECUTED]
        for seed in range(seeds)
    ]


def order_tables(root: Path, records: Sequence[dict]) -> List[dict]:
    """The ``orders.json`` of the order computations that succeeded."""
    out = []
    for r in records:
        if r.get("kind") != "orders" or not r.get("completed"):
            continue
        spec = RunSpec(r["scenario"], r["strategy"], r["seed"], tag="orders", kind="orders")
        try:
            out.append(json.loads((root / spec.name / "orders.json").read_text()))
        except (OSError, ValueError):
            continue
    return out


def order_markdown(result: dict, f_exec: Optional[float]) -> str:
    """The best-order result as a short table."""
    lines = [
        f"**Best order of {ORDER_SCENARIO}** ({result['orders']} orders, computed from the "
        f"framework's plans; best three executed)\n",
        "| order (blob ids) | shapes | computed (s) | executed (s) | solved |",
        "|---|---|---|---|---|",
    ]
    for b in result["best"]:
        lines.append(
            f"| {b['order']} | {', '.join(str(s) for s in b['shapes'])} | {b['computed_s']} | "
            f"{b['exec_s'] if b['exec_s'] is not None else '-'} | {b['solved']}/{b['runs']} |"
        )
    lines.append("")
    lines.append(
        f"Computed over all orders: best {_r(result['computed_best'])} s, median "
        f"{_r(result['computed_median'])} s, worst {_r(result['computed_worst'])} s; strategy "
        f"{ORDER_STRATEGY}'s own order computed {_r(result['strategy_computed_s'])} s, executed "
        f"{_r(f_exec)} s; the paper's best order {table.PAPER_OPTIMAL_EXEC_S1} s."
    )
    return "\n".join(lines)


def _r(x: Optional[float]) -> str:
    return "-" if x is None else f"{x:.1f}"


def main(argv=None) -> int:
    """Run the evaluation; 0 when every run solved its puzzle."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="output folder")
    ap.add_argument("--seeds", type=int, default=5, help="seeds per (scenario, strategy)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once on this machine")
    ap.add_argument("--scheduler", default="", help="a Dask scheduler (tcp://host:port)")
    ap.add_argument("--timeout", type=float, default=900.0, help="wall s per run")
    ap.add_argument("--scenarios", default=",".join(table.EXPERIMENT), help="comma-separated")
    ap.add_argument("--strategies", default="", help="only these letters (e.g. DF); all: empty")
    ap.add_argument("--no-orders", action="store_true", help="skip the best order of s1")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    results, order_results = out / "results.jsonl", out / "orders.jsonl"
    for f in (results, order_results):
        f.write_text("")
    scenarios = [s for s in args.scenarios.split(",") if s]
    unknown = [s for s in scenarios if s not in table.EXPERIMENT]
    if unknown:
        ap.error(f"unknown scenario(s) {unknown}; Table I has {list(table.EXPERIMENT)}")
    do_orders = not args.no_orders and ORDER_SCENARIO in scenarios
    first = table_specs(args.seeds, scenarios, args.strategies)
    if do_orders:
        first += order_specs(args.seeds)
    total = len(first) + (best_order.EXECUTED * args.seeds if do_orders else 0)
    bar = Progress(total)

    # The order computations' records go to orders.jsonl, the runs' to results.jsonl.
    recorded = Sweep(
        out / "runs",
        results,
        args.jobs,
        args.scheduler or None,
        args.timeout,
        bar.update,
        {"orders": order_results},
    )
    # The best orders' real runs join the sweep as soon as every order is computed (the order
    # computations, among the longest, start first), while Table I's runs go on.
    ranked: List = []

    def best_orders(done: Dict[int, dict]) -> List[RunSpec]:
        # By what was run: a computation that failed has a record of no kind.
        computed = [r for r in done.values() if r["run"]["kind"] == "orders"]
        if not do_orders or ranked or len(computed) < args.seeds:
            return []
        ranked.append(best_order.rank(order_tables(out / "runs", computed)))
        return longest_first(executed_order_specs(ranked[0], args.seeds), expected_wall)

    records = recorded.run(longest_first(first, expected_wall), best_orders)
    optimal = None
    if do_orders:
        tables = order_tables(out / "runs", records)
        executed = [r for r in records if str(r.get("tag", "")).startswith("order_")]
        optimal = best_order.summary(tables, executed)
        (out / "orders.json").write_text(json.dumps(optimal, indent=1) + "\n")
    runs = [r for r in records if r.get("kind") != "orders"]
    optimal_exec = optimal["optimal_exec_s"] if optimal else None
    md = table.markdown(runs, optimal_exec)
    if optimal:
        f_exec = table.summary(runs).get("s1", {}).get(ORDER_STRATEGY, {}).get("exec_s")
        md += "\n\n" + order_markdown(optimal, f_exec)
    (out / "table1.md").write_text(md + "\n")
    _chart(out / "table1.png", runs)
    summary: Dict[str, object] = dict(table.summary(runs))
    summary["optimal_exec_s1"] = optimal_exec
    summary["optimal_cost_s1"] = optimal["computed_best"] if optimal else None
    summary["runs"] = len(runs)
    summary["failed_runs"] = sum(not solved(r) for r in runs)
    summary["failed_order_computations"] = sum(
        not r.get("completed") for r in records if r.get("kind") == "orders"
    )
    summary["wall_s"] = round(time.monotonic() - t0, 1)
    print(md, flush=True)
    print(json.dumps(summary), flush=True)
    return 0 if summary["failed_runs"] == 0 else 1


def _chart(path: Path, runs: Sequence[dict]) -> None:
    try:
        # Optional dependency: the chart needs matplotlib; the figures do not.
        from dual_arm_htn.benchmark.charts import bars
    except ImportError as e:
        print(f"no chart: {e}")
        return
    bars(
        path,
        "Table I: total time per run (s), mean over seeds: this system vs the paper",
        table.chart_groups(runs),
        ("dual_arm_htn", "paper"),
    )


if __name__ == "__main__":
    raise SystemExit(main())
