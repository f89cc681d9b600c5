"""The paper's Table I: its experiment, its figures, and the same table made from a sweep's records.

The experiment (paper §VI): strategies A-F on s1_five_pieces (Fig. 4a), A, B, C, D, F on
s2_ten_pieces (Fig. 4b), D and F on s3_push_required (Fig. 4c) — here with every other strategy that
solves s3 as well — five seeds each. A cell is the mean ± standard deviation over the seeds of the
runs that solved the puzzle; #Re-plan and #Mist. are a value, or [min, max] when they vary (as the
paper reports them); a run that failed is counted in "solved" and listed under its table, never
dropped.
"""

from __future__ import annotations

import statistics
from typing import Dict, List, Optional, Sequence

from dual_arm_htn.benchmark.runs import solved
from dual_arm_htn.htn.registry import LETTERS

#: Scenario -> the strategies run on it. s3: the paper ran D and F; A, B, C and E solve it too.
EXPERIMENT: Dict[str, str] = {
    "s1_five_pieces": LETTERS,
    "s2_ten_pieces": "ABCDF",
    "s3_push_required": LETTERS,
}

#: The short names of the summary JSON.
SHORT = {"s1_five_pieces": "s1", "s2_ten_pieces": "s2", "s3_push_required": "s3"}

#: The paper's Table I (a)-(c): (plan mean, sd), (exec mean, sd), (total mean, sd), re-plans
#: (value or (min, max); None: "-"), mistakes. Plan None: the paper's "-" (no planner).
PAPER: Dict[str, Dict[str, tuple]] = {
    "s1_five_pieces": {
        "A": (None, (140.3, 7.6), (140.3, 7.6), None, 2),
        "B": (None, (165.6, 8.0), (165.6, 8.0), None, 0),
        "C": ((0.3, 0.1), (140.4, 8.3), (140.7, 8.4), 2, 0),
        "D": ((74.8, 11.6), (93.4, 9.7), (168.2, 11.5), (2, 4), 0),
        "E": ((264.4, 47.1), (94.7, 6.6), (359.1, 48.5), (2, 4), 0),
        "F": ((24.7, 3.4), (91.6, 6.3), (116.3, 7.2), 2, 0),
    },
    "s2_ten_pieces": {
        "A": (None, (280.8, 9.3), (280.8, 9.3), None, 2),
        "B": (None, (325.7, 9.0), (325.7, 9.0), None, 0),
        "C": ((0.7, 0.2), (278.9, 9.7), (279.6, 9.5), 2, 0),
        "D": ((247.0, 8.9), (178.0, 12.4), (425.0, 18.5), (4, 6), 0),
        "F": ((41.9, 1.9), (176.2, 6.9), (218.1, 6.7), 4, 0),
    },
    "s3_push_required": {
        "D": ((80.0, 8.8), (103.7, 6.0), (183.7, 10.2), 2, 0),
        "F": ((26.0, 3.0), (106.4, 9.6), (132.3, 8.7), 2, 0),
    },
}

#: The paper's best order of s1 over all 120 (§VI): "around 84.9 s".
PAPER_OPTIMAL_EXEC_S1 = 84.9

#: Figures of a cell in the summary JSON.
FIGURES = ("plan_s", "exec_s", "total_s", "replans", "mistakes")


def _mean_sd(xs: Sequence[float]) -> Optional[tuple]:
    xs = [float(x) for x in xs if x is not None]
    if not xs:
        return None
    return statistics.mean(xs), statistics.stdev(xs) if len(xs) > 1 else 0.0


def _fmt_ms(v: Optional[tuple], digits: int = 1) -> str:
    if v is None:
        return "-"
    return f"{v[0]:.{digits}f} ± {v[1]:.{digits}f}"


def _range(xs: Sequence) -> str:
    xs = [x for x in xs if x is not None]
    if not xs:
        return "-"
    lo, hi = min(xs), max(xs)
    return str(lo) if lo == hi else f"[{lo}, {hi}]"


def _paper_range(v) -> str:
    if v is None:
        return "-"
    return f"[{v[0]}, {v[1]}]" if isinstance(v, tuple) else str(v)


def cells(records: Sequence[dict]) -> Dict[str, Dict[str, dict]]:
    """Scenario -> strategy -> the cell: ``runs``, ``solved`` (count), the solved runs' figures
    (lists), and the failed runs' records. Only Table I runs (no ``tag``) count."""
    out: Dict[str, Dict[str, dict]] = {}
    for r in records:
        if r.get("tag") or r.get("scenario") not in EXPERIMENT:
            continue
        c = out.setdefault(r["scenario"], {}).setdefault(
            r["strategy"], {"runs": 0, "solved": 0, "failed": [], **{k: [] for k in FIGURES}}
        )
        c["runs"] += 1
        if solved(r):
            c["solved"] += 1
            for k in FIGURES:
                c[k].append(r.get(k))
        else:
            c["failed"].append(r)
    return out


def summary(records: Sequence[dict]) -> Dict[str, Dict[str, dict]]:
    """The summary JSON's scenario part: ``{"s1": {"A": {"plan_s", "exec_s", "total_s",
    "replans", "mistakes", "solved"}, ...}, ...}``, means over the solved runs (``solved``: the
    share of runs that solved the puzzle; a figure no run has is null)."""
    out: Dict[str, Dict[str, dict]] = {}
    for scenario, by in cells(records).items():
        for s in EXPERIMENT[scenario]:
            if s not in by:
                continue
            c = by[s]
            entry = {}
            for k in FIGURES:
                ms = _mean_sd(c[k])
                entry[k] = None if ms is None else round(ms[0], 3 if k == "plan_s" else 2)
            entry["solved"] = round(c["solved"] / c["runs"], 3) if c["runs"] else 0.0
            out.setdefault(SHORT[scenario], {})[s] = entry
    return out


def markdown(records: Sequence[dict], optimal_exec_s1: Optional[float] = None) -> str:
    """Table I in the paper's layout, one table per scenario, the paper's figures beside ours.

    :param optimal_exec_s1: the best order's execution time on s1: adds a column with each
        strategy's execution time over it.
    """
    lines: List[str] = []
    by_scenario = cells(records)
    letters = "abc"
    for n, (scenario, strategies) in enumerate(EXPERIMENT.items()):
        by = by_scenario.get(scenario)
        if not by:
            continue
        ratio = scenario == "s1_five_pieces" and optimal_exec_s1
        lines.append(f"**({letters[n]}) {scenario}**\n")
        head = (
            "| Alg. | Plan. (s) | paper | Exe. (s) | paper | Time (s) | paper | #Re-plan | paper "
            "| #Mist. | paper | solved |"
        )
        if ratio:
            head += " Exe. / best order |"
        lines += [head, _rule(head)]
        failed = []
        for s in strategies:
            if s not in by:
                continue
            c = by[s]
            p = PAPER.get(scenario, {}).get(s)
            exe = _mean_sd(c["exec_s"])
            row = (
                f"| {s} | {_fmt_ms(_mean_sd(c['plan_s']), 2)} | {_fmt_ms(p and p[0])} "
                f"| {_fmt_ms(exe)} | {_fmt_ms(p and p[1])} "
                f"| {_fmt_ms(_mean_sd(c['total_s']))} | {_fmt_ms(p and p[2])} "
                f"| {_range(c['replans'])} | {_paper_range(p[3]) if p else ''} "
                f"| {_range(c['mistakes'])} | {p[4] if p else ''} | {c['solved']}/{c['runs']} |"
            )
            if ratio:
                row += f" {exe[0] / optimal_exec_s1:.3f} |" if exe else " - |"
            lines.append(row)
            failed += c["failed"]
        lines.append("")
        for r in failed:
            lines.append(
                f"- failed: {r['strategy']} seed {r['seed']}: {r.get('error') or 'not solved'} "
                f"({r.get('inserted')}/{r.get('pieces')} inserted)"
            )
        if failed:
            lines.append("")
    lines.append(
        "Mean ± standard deviation over the seeds' solved runs; #Re-plan and #Mist. a value or "
        "[min, max]; 'paper': the paper's Table I (its '-': no planner); 'solved': runs that "
        "inserted every piece."
    )
    return "\n".join(lines)


def _rule(head: str) -> str:
    return "|" + "---|" * (head.count("|") - 1)


def chart_groups(records: Sequence[dict]) -> Dict[str, tuple]:
    """Chart data: ``"s1 F" -> (our mean total_s, the paper's)`` for every cell."""
    groups = {}
    by_scenario = cells(records)
    for scenario in EXPERIMENT:  # the paper's order, whichever run ended first
        by = by_scenario.get(scenario, {})
        for s in EXPERIMENT[scenario]:
            if s not in by:
                continue
            ms = _mean_sd(by[s]["total_s"])
            p = PAPER.get(scenario, {}).get(s)
            groups[f"{SHORT[scenario]} {s}"] = (
                ms[0] if ms else None,
                p[2][0] if p else None,
            )
    return groups
