"""A sweep sent to a Dask distributed cluster (``make bench SCHEDULER=tcp://host:port``): a
``LocalCluster`` on loopback (one worker process, two runs at once, as ``make bench-worker`` starts
one), two short runs of the system and one that cannot start. Each record comes back into the one
results file, the run's small files into its folder here, and the failed run is recorded, not
dropped. Brings the whole system up twice: run it under the system lock, as the rostests.
"""

from __future__ import annotations

import json

import pytest

from dual_arm_htn.benchmark.runs import RunSpec, solved
from dual_arm_htn.benchmark.sweep import Sweep

distributed = pytest.importorskip("distributed")

#: Wall seconds per run (about 20 s each on an idle 2-core machine, two at once).
RUN_TIMEOUT = 300.0
SPECS = [
    RunSpec("s1_five_pieces", "F", 0),
    RunSpec("s1_five_pieces", "C", 0),
    RunSpec("no_such_scenario", "F", 0),
]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """(root, records) of the sweep, run through the cluster."""
    root = tmp_path_factory.mktemp("dask")
    with distributed.LocalCluster(
        host="127.0.0.1",
        n_workers=1,
        threads_per_worker=2,
        processes=True,
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        records = Sweep(
            root / "runs", root / "results.jsonl", scheduler=address, timeout=RUN_TIMEOUT
        ).run(SPECS)
    return root, records


def test_the_runs_come_back_in_order_and_solved(swept):
    _, records = swept
    assert [(r["scenario"], r["strategy"]) for r in records] == [
        (s.scenario, s.strategy) for s in SPECS
    ]
    for r in records[:2]:
        assert solved(r), r.get("error")
        assert r["exec_s"] > 0 and r["mistakes"] == 0


def test_a_run_that_cannot_start_is_recorded_as_failed(swept):
    root, records = swept
    bad = records[2]
    assert not solved(bad) and bad["error"]
    # Its log is named where it is now: in the run's folder here (the worker's is gone).
    assert str(root / "runs" / SPECS[2].name) in bad["error"]
    assert (root / "runs" / SPECS[2].name / "roslaunch.log").exists()
    assert bad["run"] == SPECS[2].as_dict()


def test_every_record_is_streamed_into_the_one_file(swept):
    root, records = swept
    lines = [json.loads(x) for x in (root / "results.jsonl").read_text().splitlines()]
    assert sorted(json.dumps(r, sort_keys=True) for r in lines) == sorted(
        json.dumps(r, sort_keys=True) for r in records
    )


def test_the_runs_files_are_written_here(swept):
    root, records = swept
    for spec, r in zip(SPECS[:2], records):
        folder = root / "runs" / spec.name
        assert json.loads((folder / "metrics.json").read_text())["exec_s"] == r["exec_s"]
        assert "=== plan 1 ===" in (folder / "plan.txt").read_text()
        assert (folder / "scene_after.png").stat().st_size > 0
        # The worker's own folder (and its ROS_HOME) stayed on the worker.
        assert not (folder / "ros_home").exists()
