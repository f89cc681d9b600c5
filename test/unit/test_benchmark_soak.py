"""The soak benchmark's runs and figures (no system is brought up)."""

import pytest

from dual_arm_htn.benchmark import soak


def _record(seed, completed=True, mistakes=0, safety=None, error="", total_s=100.0):
    return {
        "scenario": soak.SCENARIO,
        "strategy": "F",
        "seed": seed,
        "completed": completed,
        "mistakes": mistakes,
        "error": error,
        "total_s": total_s if completed else None,
        "safety": safety if safety is not None else {"collisions": 0, "limit_violations": 0},
    }


def test_specs_are_seeded_layouts_per_strategy():
    specs = soak.soak_specs((("D", 2), ("F", 3)), 1000)
    assert [(s.strategy, s.seed) for s in specs] == [
        ("D", 1000),
        ("D", 1001),
        ("F", 1000),
        ("F", 1001),
        ("F", 1002),
    ]
    assert all(s.scenario == "random-10-clutter" for s in specs)
    assert len(soak.soak_specs()) == 70


def test_summary_counts_failures_crashes_and_safety():
    records = [
        _record(1, total_s=90.0),
        _record(2, total_s=110.0),
        _record(3, total_s=400.0, safety={"collisions": 2, "limit_violations": 1}),
        _record(4, completed=False, mistakes=1, error="stopped after 60 rounds"),
        _record(5, completed=False, error="executive died"),
        # A run that left no final record (benchmark.runs.failed_record): a crash.
        {"seed": 6, "completed": False, "mistakes": None, "error": "timed out", "safety": None},
    ]
    got = soak.summary(records)
    assert got == {
        "runs": 6,
        "completed": 3,
        "mistakes": 1,
        "collisions": 2,
        "limit_violations": 1,
        "crashes": 2,
        "median_total_s": 110.0,
    }
    assert soak.summary([])["median_total_s"] is None


def test_runs_argument():
    assert soak._runs_arg("f=2, D=1") == [("F", 2), ("D", 1)]
    with pytest.raises(Exception, match="STRATEGY=N"):
        soak._runs_arg("F")


def test_only_runs_the_runs_named_as_the_failed_list_names_them():
    specs = soak._only_arg("D/1005, f/1013")
    assert [(s.scenario, s.strategy, s.seed) for s in specs] == [
        (soak.SCENARIO, "D", 1005),
        (soak.SCENARIO, "F", 1013),
    ]
    with pytest.raises(Exception, match="STRATEGY/SEED"):
        soak._only_arg("D1005")
