"""The same scenario, strategy and seed give the same run: one case run twice, side by side (two
masters at once, as ``make bench JOBS=2`` runs them, so each run also has the other's load), and
the two runs' plans and figures compared.

What may differ between the runs is only what a clock measures (planning times, wall times); the
plans (every step, its arms and expected cost), the re-plans and mistakes must be the same and
``exec_s`` within 1 %. Brings the whole system up twice: run it under the system lock, as the
rostests.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dual_arm_htn.benchmark.runs import RunSpec, solved
from dual_arm_htn.benchmark.sweep import Sweep

#: s1 with F: the framework plans with the motion planner (dual-arm searches among its queries),
#: perception reads noisy frames; seed 1, not the launch default.
CASE = ("s1_five_pieces", "F", 1)
#: Wall seconds per run (about 20 s each on an idle 2-core machine, two at once).
RUN_TIMEOUT = 300.0
#: exec_s may differ by this fraction (the simulated start of a goal is a physics step's multiple).
EXEC_TOLERANCE = 0.01

_TIMING = re.compile(r"planned in [0-9.]+ (m?s)")


def plans(folder: Path) -> str:
    """A run's plan.txt without the planning times (wall-clock measurements)."""
    return _TIMING.sub("planned in <t>", (folder / "plan.txt").read_text())


@pytest.fixture(scope="module")
def twice(tmp_path_factory):
    """(folder, record) of the case's two runs, made at the same time."""
    root = tmp_path_factory.mktemp("reproducible")
    specs = [RunSpec(*CASE, tag=t) for t in ("first", "second")]
    records = Sweep(root / "runs", root / "results.jsonl", jobs=2, timeout=RUN_TIMEOUT).run(specs)
    return [(root / "runs" / s.name, r) for s, r in zip(specs, records)]


def test_both_runs_solve_the_case(twice):
    for folder, record in twice:
        assert solved(record), f"{folder.name}: {record.get('error')}; see {folder}/roslaunch.log"


def test_the_same_plans(twice):
    (a, _), (b, _) = twice
    first, second = plans(a), plans(b)
    assert "=== plan 1 ===" in first
    assert first == second


def test_the_same_figures(twice):
    (_, a), (_, b) = twice
    for key in ("replans", "mistakes", "inserted", "pieces"):
        assert a[key] == b[key], key
    assert b["exec_s"] == pytest.approx(a["exec_s"], rel=EXEC_TOLERANCE)


def test_the_comparison_sees_a_changed_plan(twice, tmp_path):
    """The comparison can fail: one expected cost changed in a copy is a different plan."""
    (a, _), _ = twice
    text = (a / "plan.txt").read_text()
    costs = re.findall(r"\s(\d+\.\d\d) s\n", text)
    assert costs, "no step costs in plan.txt"
    changed = text.replace(f" {costs[0]} s\n", f" {float(costs[0]) + 0.01:.2f} s\n", 1)
    (tmp_path / "plan.txt").write_text(changed)
    assert plans(tmp_path) != plans(a)
