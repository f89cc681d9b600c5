"""make bench's bookkeeping without the system: the sweep (every record kept, failed runs too, in
the order of the specs, streamed to the file), the progress bar, Table I from records (failed runs
shown, ranges where figures vary), the best-order ranking, the bench's own list of runs."""

from __future__ import annotations

import io
import json
import threading
import time

import pytest

from dual_arm_htn.benchmark import bench, orders, sweep, table
from dual_arm_htn.benchmark.runs import METRIC_KEYS, RunSpec, failed_record, solved


def record(scenario, strategy, seed, exec_s=90.0, completed=True, **kw):
    """A metrics line as the referee leaves it."""
    r = {
        "scenario": scenario,
        "strategy": strategy,
        "seed": seed,
        "plan_s": 0.3,
        "exec_s": exec_s,
        "total_s": exec_s + 0.3,
        "replans": 1,
        "mistakes": 0,
        "inserted": 5 if completed else 2,
        "pieces": 5,
        "completed": completed,
        "error": "" if completed else "htn_planner: no plan",
        "wall_s": 10.0,
    }
    r.update(kw)
    return r


def test_failed_record_has_every_metric_key_and_says_why():
    spec = RunSpec("s1_five_pieces", "D", 3, tag="order_0-1")
    r = failed_record(spec, "timed out", 12.345)
    assert list(r)[: len(METRIC_KEYS)] == list(METRIC_KEYS)
    assert r["completed"] is False and r["error"] == "timed out" and r["exec_s"] is None
    assert r["tag"] == "order_0-1" and r["run_s"] == 12.35
    assert not solved(r)
    assert spec.name == "s1_five_pieces_D_3_order_0-1"


def test_a_sweep_keeps_every_run_in_order_and_streams_them(tmp_path, monkeypatch):
    specs = [RunSpec("s1_five_pieces", s, seed) for s in "AF" for seed in range(3)]
    running, peak = [0], [0]
    lock = threading.Lock()

    def fake(spec, root, timeout):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.05 if spec.strategy == "A" else 0.01)
        with lock:
            running[0] -= 1
        if spec.seed == 1 and spec.strategy == "A":
            raise RuntimeError("a bug in one run")
        if spec.seed == 2:
            return failed_record(spec, "ended without a final record")
        return record(spec.scenario, spec.strategy, spec.seed)

    monkeypatch.setattr(sweep, "perform", fake)
    results = tmp_path / "results.jsonl"
    seen = []
    out = sweep.Sweep(tmp_path / "runs", results, jobs=2, on_record=seen.append).run(specs)
    assert [(r["strategy"], r["seed"]) for r in out] == [(s.strategy, s.seed) for s in specs]
    assert peak[0] == 2  # two at once, never more
    lines = [json.loads(x) for x in results.read_text().splitlines()]
    assert len(lines) == len(specs) == len(seen)
    assert sorted((r["strategy"], r["seed"]) for r in lines) == sorted(
        (s.strategy, s.seed) for s in specs
    )
    bug = next(r for r in out if r["strategy"] == "A" and r["seed"] == 1)
    assert not solved(bug) and "a bug in one run" in bug["error"]
    assert bug["run"] == specs[1].as_dict()
    assert sum(not solved(r) for r in out) == 3
    with pytest.raises(ValueError):
        sweep.Sweep(tmp_path, results, jobs=0)


def test_runs_added_by_more_start_before_the_others_end(tmp_path, monkeypatch):
    # A sweep's later runs (the best orders, once every order is computed) join it while the
    # first runs go on: no slot waits for the first batch's last run.
    first = [RunSpec("s1_five_pieces", "F", seed, tag="orders", kind="orders") for seed in (0, 1)]
    first += [RunSpec("s2_ten_pieces", "F", seed) for seed in range(3)]
    started = {}
    lock = threading.Lock()

    def fake(spec, root, timeout):
        with lock:
            started[spec.name] = time.monotonic()
        time.sleep(0.01 if spec.kind == "orders" else 0.15)
        r = record(spec.scenario, spec.strategy, spec.seed, tag=spec.tag)
        return dict(r, kind=spec.kind)

    def more(done):
        orders_done = [r for r in done.values() if r.get("kind") == "orders"]
        if len(orders_done) == 2 and not added:
            added.extend(RunSpec("s1_five_pieces", "F", s, tag="order_0-1") for s in (0, 1))
            return list(added)
        return []

    added = []
    monkeypatch.setattr(sweep, "perform", fake)
    out = sweep.Sweep(tmp_path / "runs", tmp_path / "r.jsonl", jobs=2).run(first, more)
    assert [r.get("tag") for r in out] == ["orders"] * 2 + [""] * 3 + ["order_0-1"] * 2
    last_first_batch = max(started[s.name] for s in first)
    assert started[added[0].name] < last_first_batch + 0.15  # before s2 F seed 2 ended
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 7


def test_progress_counts_failures_and_estimates_what_is_left():
    stream = io.StringIO()
    bar = sweep.Progress(4, stream)
    bar.update(record("s1_five_pieces", "F", 0, exec_s=91.25))
    bar.update(failed_record(RunSpec("s2_ten_pieces", "A", 1), "timed out"))
    lines = stream.getvalue().splitlines()
    assert "1/4 runs" in lines[0] and "solved, exec 91.2 s" in lines[0]
    assert "2/4 runs, 1 failed" in lines[1] and "FAILED: timed out" in lines[1]
    assert "left" in lines[1]


def test_table_shows_failed_runs_and_ranges():
    runs = [
        record("s1_five_pieces", "F", 0, exec_s=90.0, replans=1),
        record("s1_five_pieces", "F", 1, exec_s=94.0, replans=3),
        record("s1_five_pieces", "F", 2, completed=False),
        record("s1_five_pieces", "F", 0, exec_s=80.0, tag="order_0-1-2-3-4"),  # not Table I
    ]
    summ = table.summary(runs)
    assert summ["s1"]["F"]["exec_s"] == 92.0
    assert summ["s1"]["F"]["solved"] == pytest.approx(2 / 3, abs=1e-3)
    md = table.markdown(runs, optimal_exec_s1=85.0)
    row = next(line for line in md.splitlines() if line.startswith("| F |"))
    assert "92.0 ± 2.8" in row and "91.6 ± 6.3" in row  # ours, the paper's
    assert "[1, 3]" in row and "2/3" in row and f"{92.0 / 85.0:.3f}" in row
    assert "- failed: F seed 2: htn_planner: no plan (2/5 inserted)" in md


def test_orders_rank_only_orders_planned_on_every_seed():
    tables = [
        {"costs": {"0-1": 10.0, "1-0": 12.0, "0-2": 5.0}, "shapes": {"0": "star", "1": "cross"}},
        {"costs": {"0-1": 11.0, "1-0": 11.0, "0-2": None}},
    ]
    assert orders.rank(tables) == [("0-1", 10.5), ("1-0", 11.5)]
    executed = [
        record("s1_five_pieces", "F", 0, exec_s=70.0, tag="order_0-1"),
        record("s1_five_pieces", "F", 1, exec_s=74.0, tag="order_0-1"),
        record("s1_five_pieces", "F", 0, exec_s=71.0, tag="order_1-0"),
        record("s1_five_pieces", "F", 1, completed=False, tag="order_1-0"),
    ]
    s = orders.summary(tables, executed)
    assert s["best"][0]["order"] == "0-1" and s["best"][0]["exec_s"] == 72.0
    assert s["best"][0]["shapes"] == ["star", "cross"]
    assert s["best"][1]["solved"] == 1 and s["best"][1]["runs"] == 2
    assert s["optimal_exec_s"] == 71.0  # the best executed, whichever computed order it was


def test_bench_runs_the_papers_experiment():
    specs = bench.table_specs(5, list(table.EXPERIMENT))
    cells = {(s.scenario, s.strategy) for s in specs}
    assert {("s1_five_pieces", s) for s in "ABCDEF"} <= cells
    assert {("s2_ten_pieces", s) for s in "ABCDF"} <= cells
    assert ("s2_ten_pieces", "E") not in cells
    assert {("s3_push_required", s) for s in "DF"} <= cells
    assert len(specs) == 5 * len(cells)
    assert [s.seed for s in specs if s.strategy == "F" and s.scenario == "s2_ten_pieces"] == [
        0,
        1,
        2,
        3,
        4,
    ]
    fixed = bench.executed_order_specs([("3-0-1-2-4", 80.0), ("0-1-2-3-4", 81.0)], 2)
    assert [dict(s.args)["order"] for s in fixed] == ["3,0,1,2,4"] * 2 + ["0,1,2,3,4"] * 2
    assert fixed[0].tag == "order_3-0-1-2-4"
    ordered = sweep.longest_first(specs + bench.order_specs(5), bench.expected_wall)
    # s3 E plans longest; the order computations come before the short runs of s1.
    assert (ordered[0].scenario, ordered[0].strategy) == ("s3_push_required", "E")
    assert ordered.index(bench.order_specs(5)[0]) < ordered.index(specs[0])  # s1 A seed 0


def test_a_run_is_told_its_kit_and_caches_its_bytecode(tmp_path, monkeypatch):
    # A simulated run's launch gets the scenario's kit as an argument (roslaunch need not start
    # scripts/scenario_kit for it) and its Python processes one bytecode cache beside the runs.
    from dual_arm_htn.benchmark import runs
    from dual_arm_htn.sim import scenarios

    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    seen = {}

    class Stop(Exception):
        pass

    def enter(self):
        seen["cmd"], seen["env"] = self.cmd, self.env
        raise Stop

    monkeypatch.setattr(runs.Launch, "__enter__", enter)
    with pytest.raises(Stop):
        runs.run_system("s2_ten_pieces", "F", 0, tmp_path / "run")
    kit = scenarios.kit_text(scenarios.load("s2_ten_pieces", 0))
    assert f"kit:={kit}" in seen["cmd"] and len(kit.split(",")) == 10
    assert "PYTHONDONTWRITEBYTECODE" not in seen["env"]
    assert seen["env"]["PYTHONPYCACHEPREFIX"] == str(tmp_path / ".pycache")
    # A kit the user gives, or a real cell, is left alone.
    with pytest.raises(Stop):
        runs.run_system("s1_five_pieces", "F", 0, tmp_path / "run", args=[("kit", "circle")])
    assert [a for a in seen["cmd"] if a.startswith("kit:=")] == ["kit:=circle"]
    with pytest.raises(Stop):
        runs.run_system("s1_five_pieces", "F", 0, tmp_path / "run", args=[("sim", "false")])
    assert not [a for a in seen["cmd"] if a.startswith("kit:=")]


def test_runs_added_by_more_go_to_the_cluster_too(tmp_path, monkeypatch):
    # The same on a Dask cluster (in this process: its worker threads run the fake runs).
    distributed = pytest.importorskip("distributed")

    def fake(spec, root, timeout):
        return dict(record(spec.scenario, spec.strategy, spec.seed, tag=spec.tag), kind=spec.kind)

    def more(done):
        if len(done) == 2 and not added:
            added.append(RunSpec("s1_five_pieces", "F", 0, tag="order_0-1"))
            return list(added)
        return []

    added = []
    monkeypatch.setattr(sweep, "perform", fake)
    specs = [RunSpec("s1_five_pieces", s, 0) for s in "DF"]
    in_process = {"processes": False, "protocol": "tcp://", "host": "127.0.0.1"}
    with distributed.LocalCluster(dashboard_address=None, **in_process) as cluster:
        out = sweep.Sweep(
            tmp_path / "runs", tmp_path / "r.jsonl", scheduler=cluster.scheduler_address
        ).run(specs, more)
    assert [(r["strategy"], r.get("tag")) for r in out] == [
        ("D", ""),
        ("F", ""),
        ("F", "order_0-1"),
    ]
    assert out[2]["run"] == added[0].as_dict()


def test_bench_runs_the_best_orders_even_when_an_order_computation_failed(tmp_path, monkeypatch):
    # The best orders join the sweep once every order computation has a record, a failed one too.
    ran = []

    def fake(spec, root, timeout):
        ran.append(spec)
        if spec.kind == "orders" and spec.seed == 1:
            raise RuntimeError("a bug in one order computation")
        if spec.kind == "orders":
            (root / spec.name).mkdir(parents=True, exist_ok=True)
            costs = {"0-1-2-3-4": 70.0, "1-0-2-3-4": 71.0, "2-0-1-3-4": 72.0, "3-0-1-2-4": 75.0}
            (root / spec.name / "orders.json").write_text(json.dumps({"costs": costs}))
            return dict(
                record(spec.scenario, spec.strategy, spec.seed), kind="orders", tag="orders"
            )
        return record(spec.scenario, spec.strategy, spec.seed, tag=spec.tag)

    monkeypatch.setattr(sweep, "perform", fake)
    monkeypatch.setattr(bench, "_chart", lambda *a: None)
    bench.main(["--out", str(tmp_path), "--seeds", "2", "--scenarios", "s1_five_pieces"])
    fixed = [s for s in ran if s.tag.startswith("order_")]
    assert {dict(s.args)["order"] for s in fixed} == {"0,1,2,3,4", "1,0,2,3,4", "2,0,1,3,4"}
    assert len(fixed) == 3 * 2 and ran[-len(fixed) :] == fixed
    best = json.loads((tmp_path / "orders.json").read_text())["best"]
    assert [b["order"] for b in best] == ["0-1-2-3-4", "1-0-2-3-4", "2-0-1-3-4"]


def test_a_run_whose_driver_died_keeps_the_executives_record(tmp_path, monkeypatch):
    # The driver finishes a simulated run's record (mistakes, safety); when it died, the launch
    # ends with the executive's record alone (mistakes null, naming the driver): the run is a
    # failure with that record and its reason, not "no record".
    from dual_arm_htn.benchmark import runs

    out = tmp_path / "run"
    record = dict(scenario="s1_five_pieces", strategy="F", seed=0, plan_s=0.3, exec_s=20.0)
    record.update(mistakes=None, inserted=2, pieces=5, completed=False, error="wam_driver died")

    def enter(self):
        (out / "metrics.json").write_text(json.dumps(record))
        return self

    monkeypatch.setattr(runs.Launch, "__enter__", enter)
    monkeypatch.setattr(runs.Launch, "lines", lambda self: iter([json.dumps(record)]))
    monkeypatch.setattr(runs.Launch, "__exit__", lambda self, *exc: None)
    got = runs.run_system("s1_five_pieces", "F", 0, out, timeout=30.0)
    assert got["completed"] is False and got["inserted"] == 2 and got["mistakes"] is None
    assert got["error"].startswith("wam_driver died; ") and runs.NO_SIMULATOR in got["error"]
    # Even an executive that believed it had finished is a failure without the simulator's count.
    record.update(completed=True, error="", inserted=5)
    got = runs.run_system("s1_five_pieces", "F", 0, out, timeout=30.0)
    assert got["completed"] is False and got["error"] == runs.NO_SIMULATOR
    assert not runs.solved(got)
