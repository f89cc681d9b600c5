"""The best order of a scenario's pieces, as the paper's §VI checked its heuristic on s1: the
execution time of every order (5 pieces: 120), computed from the framework's plans — the HTN's
chained plan costs through the states it predicts (``htn/plan`` with ``in_order``: the pieces
planned in the order given, each from the state the previous one leaves) — and the best orders
then executed for real (the executive's ``order`` parameter, an evaluation tool: the strategy's
domain, with the order fixed).

One computation (:func:`job`) brings the system up without the executive (``executive:=false``:
the simulated cell, the motion planner, perception, the HTN planner), asks ``htn/plan`` for the
strategy's own choice and then for every order of the pieces it observed, and writes
``orders.json`` in its folder: ``{"scenario", "seed", "strategy", "pieces", "shapes",
"strategy_order", "strategy_cost", "costs": {"0-1-2-3-4": seconds or null}, "errors"}``.

    python3 -m dual_arm_htn.benchmark.orders --compute --out DIR   # inside a running system
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from dual_arm_htn.benchmark.runs import Launch, RunSpec, failed_record, stop_later

#: How many of the best orders are executed for real.
EXECUTED = 3


def order_key(order: Sequence[str]) -> str:
    """An order as text: blob ids joined by ``-`` (``"3-0-1-2-4"``)."""
    return "-".join(str(b) for b in order)


def _num(b: str):
    return (0, int(b), "") if str(b).isdigit() else (1, 0, str(b))


def compute(out: Path, strategy: str, startup: float, call_timeout: float) -> dict:
    """In a running system: the plan cost of every order of the observed pieces (``orders.json``).

    :param out: the folder for orders.json.
    :param strategy: the strategy whose domain plans (D, E and F share the framework's).
    :param startup: wall seconds to wait for ``htn/plan``.
    :param call_timeout: wall seconds per call.
    """
    # rospy and the service types only in the computing process (inside the system).
    import rospy

    from dual_arm_htn.ros.calls import CallError, Service
    from dual_arm_htn.srv import HtnPlan

    rospy.init_node("order_costs", anonymous=True, disable_signals=True)
    plan = Service("htn/plan", HtnPlan, call_timeout)
    result: Dict[str, object] = {"strategy": strategy, "costs": {}, "errors": {}}
    try:
        plan.wait(startup)
        first = plan(strategy=strategy, pieces=[], observe=True, in_order=False)
        if not first.success:
            raise CallError(f"htn/plan: {first.error}")
        pieces = sorted(first.order, key=_num)
        result.update(
            pieces=pieces,
            shapes={s.args[0]: s.args[1] for s in first.steps if s.op == "insert"},
            strategy_order=list(first.order),
            strategy_cost=first.total_cost,
        )
        for order in itertools.permutations(pieces):
            r = plan(strategy=strategy, pieces=list(order), observe=False, in_order=True)
            key = order_key(order)
            result["costs"][key] = r.total_cost if r.success else None
            if not r.success:
                result["errors"][key] = r.error
    except CallError as e:
        result["error"] = str(e)
    (Path(out) / "orders.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def job(spec: RunSpec, root: Path, timeout: float) -> dict:
    """One computation of every order's cost for (scenario, seed): the system without the
    executive, :func:`compute` against it; a record of what it found (never raises)."""
    t0 = time.monotonic()
    folder = Path(root) / spec.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "orders.json").unlink(missing_ok=True)
    args = [
        ("scenario", spec.scenario),
        ("strategy", spec.strategy),
        ("seed", str(spec.seed)),
        ("out", str(folder)),
        ("executive", "false"),
    ] + list(spec.args)
    try:
        system = Launch(folder, "system.launch", args).__enter__()
        try:
            system.drain()
            with open(folder / "compute.log", "w") as log:
                subprocess.run(
                    [sys.executable, "-m", "dual_arm_htn.benchmark.orders", "--compute"]
                    + ["--out", str(folder), "--strategy", spec.strategy],
                    env=system.env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    timeout=timeout,
                    check=False,
                )
        finally:
            stop_later(system)  # orders.json is written: the next run need not wait for the stop
        found = json.loads((folder / "orders.json").read_text())
    except (OSError, ValueError, subprocess.TimeoutExpired) as e:
        return failed_record(spec, f"orders: {type(e).__name__}: {e}", time.monotonic() - t0)
    costs = {k: v for k, v in found.get("costs", {}).items() if v is not None}
    best = sorted(costs.items(), key=lambda kv: kv[1])[:EXECUTED]
    record = failed_record(spec, found.get("error", ""), time.monotonic() - t0)
    record.update(
        kind="orders",
        completed=bool(costs) and not found.get("error"),
        orders=len(found.get("costs", {})),
        planned=len(costs),
        best=[[k, round(v, 3)] for k, v in best],
        strategy_order=order_key(found.get("strategy_order", [])),
        strategy_cost=found.get("strategy_cost"),
    )
    return record


def rank(tables: Sequence[dict]) -> List[Tuple[str, float]]:
    """Orders by their mean cost over the seeds' ``orders.json`` (an order that could not be planned
    on some seed is left out), cheapest first."""
    by: Dict[str, List[float]] = {}
    for t in tables:
        for k, v in t.get("costs", {}).items():
            by.setdefault(k, []).append(v)
    n = len(tables)
    ok = {k: statistics.mean(v) for k, v in by.items() if len(v) == n and None not in v}
    return sorted(ok.items(), key=lambda kv: (kv[1], kv[0]))


def summary(tables: Sequence[dict], executed: Sequence[dict]) -> dict:
    """The best-order result: the computed costs (every order, mean over seeds), the best
    :data:`EXECUTED` with their executed ``exec_s`` (mean over seeds), the strategy's own order.

    :param tables: the seeds' ``orders.json``.
    :param executed: the records of the best orders' real runs (``tag`` ``order_<key>``).
    """
    ranked = rank(tables)
    out: Dict[str, object] = {
        "orders": len(ranked),
        "computed_best": ranked[0][1] if ranked else None,
        "computed_worst": ranked[-1][1] if ranked else None,
        "computed_median": statistics.median([c for _, c in ranked]) if ranked else None,
    }
    best = []
    for key, cost in ranked[:EXECUTED]:
        runs = [r for r in executed if r.get("tag") == f"order_{key}"]
        done = [r["exec_s"] for r in runs if r.get("completed") and r.get("exec_s") is not None]
        best.append(
            {
                "order": key,
                "shapes": [_shape(tables, b) for b in key.split("-")],
                "computed_s": round(cost, 2),
                "exec_s": round(statistics.mean(done), 2) if done else None,
                "runs": len(runs),
                "solved": len(done),
            }
        )
    out["best"] = best
    executed_means = [b["exec_s"] for b in best if b["exec_s"] is not None]
    out["optimal_exec_s"] = min(executed_means) if executed_means else None
    own = [t.get("strategy_cost") for t in tables if t.get("strategy_cost") is not None]
    out["strategy_computed_s"] = round(statistics.mean(own), 2) if own else None
    return out


def _shape(tables: Sequence[dict], blob: str) -> Optional[str]:
    for t in tables:
        if blob in t.get("shapes", {}):
            return t["shapes"][blob]
    return None


def main(argv=None) -> int:
    """``--compute`` inside a running system (what :func:`job` starts)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compute", action="store_true", help="compute against the running system")
    ap.add_argument("--out", required=True)
    ap.add_argument("--strategy", default="F")
    ap.add_argument("--startup", type=float, default=120.0, help="wall s to wait for htn/plan")
    ap.add_argument("--call-timeout", type=float, default=60.0, help="wall s per htn/plan call")
    args = ap.parse_args(argv)
    if not args.compute:
        ap.error("only --compute is run by hand; make bench runs the whole evaluation")
    result = compute(Path(args.out), args.strategy, args.startup, args.call_timeout)
    print(json.dumps({k: v for k, v in result.items() if k not in ("costs", "errors")}))
    return 0 if not result.get("error") else 1


if __name__ == "__main__":
    raise SystemExit(main())
