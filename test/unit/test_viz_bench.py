"""The markers benchmark's bookkeeping (dual_arm_htn.benchmark.markers), without running the system:
the executive's costs file read with a bounded wait, the runs summed up per step."""

import json
import time

import pytest

from dual_arm_htn.benchmark.markers import read_costs, summary
from dual_arm_htn.ros.markers import Costs


def test_the_costs_are_read_once_written_and_a_missing_file_times_out(tmp_path):
    path = tmp_path / "markers.json"
    t0 = time.monotonic()
    assert read_costs(path, timeout=0.3) is None
    assert time.monotonic() - t0 >= 0.3
    c = Costs(callbacks=4, callback_s=4e-5, callback_cpu_s=2e-5, publishes=2, worker_s=3e-3)
    c.steps = 2
    path.write_text(json.dumps(c.as_dict()))
    got = read_costs(path, timeout=0.0)
    assert got["cpu_ms_per_step"] == pytest.approx((3e-3 + 2e-5) / 2 * 1e3, abs=0.01)
    assert got["marker_thread_cpu_ms_per_step"] == pytest.approx(1.5)


def test_the_summary_gives_each_figures_mean_and_worst_run():
    runs = [
        Costs(callbacks=10, callback_s=1e-4, callback_cpu_s=1e-4, publishes=5, worker_s=w, steps=4)
        for w in (4e-3, 8e-3)
    ]
    s = summary("s1_five_pieces", [c.as_dict() for c in runs], [{"completed": True}, {}])
    assert (s["runs"], s["solved"], s["steps"]) == (2, 1, [4, 4])
    assert s["marker_thread_cpu_ms_per_step"] == {"mean": 1.5, "max": 2.0}
    # Both threads: (worker + executive thread) CPU / steps, in ms (rounded to 0.01).
    assert s["each_run_cpu_ms_per_step"] == pytest.approx([1.025, 2.025], abs=0.006)
    assert s["cpu_ms_per_step"]["max"] == max(s["each_run_cpu_ms_per_step"])
