"""``make bench-motion``: speed of the motion planner core on the puzzle scene (fixed seeds).

Runs the C++ benchmark binary ``bench_motion`` of the catkin workspace (no ROS master), which measures

- IK under TRAC-IK's own benchmark protocol on the picker's chain (random configurations within the
  joint limits -> forward kinematics -> IK seeded at mid-range, 5 ms budget, 1e-5 tolerance):
  ``ik_solve_rate``, ``ik_mean_ms``, ``ik_p95_ms``;
- random collision-free start/goal queries (single arm with the other at home, and both arms in
  14-D), time parameterisation included: ``plan_one_median_ms``, ``plan_both_median_ms``,
  ``plan_success_rate`` (over both kinds);
- ``state_checks_per_s``: dual-arm collision checks of random states at the planning clearance;

and runs TRAC-IK itself (PyPI ``pytracik``, a benchmark-only dependency) on the same chain with the
same protocol: ``tracik_solve_rate``, ``tracik_mean_ms`` (null if it is not installed). Its time is
taken around the Python binding's call, so it includes a few microseconds of binding overhead.

Prints one JSON line last and writes it to ``<out>/motion.json``. Targets: ik_solve_rate >=
tracik_solve_rate and ik_mean_ms < tracik_mean_ms; plan_one_median_ms <= 10; plan_both_median_ms
<= 30; plan_success_rate >= 0.99; state_checks_per_s >= 100000.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Optional

import numpy as np

from dual_arm_htn.config import share_dir

URDF = share_dir() / "urdf" / "dual_arm_setup.urdf"
TIMEOUT = 0.005  # s per IK, as TRAC-IK's benchmark
EPSILON = 1e-5


def run_core(ws: Path, ik_samples: int, plan_queries: int) -> dict:
    """Run the C++ benchmark binary and return its JSON line as a dict."""
    binary = ws / "devel" / "lib" / "dual_arm_htn" / "bench_motion"
    if not binary.exists():
        raise FileNotFoundError(f"{binary} is missing: build the workspace with the motion planner")
    out = subprocess.run(
        [str(binary), str(URDF), str(ik_samples), str(plan_queries)],
        check=True,
        capture_output=True,
        text=True,
        timeout=1800,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_tracik(samples: int, seed: int = 2024) -> Optional[dict]:
    """TRAC-IK on the picker chain with TRAC-IK's protocol; None if pytracik is not installed."""
    try:
        # Optional dependency: PyPI's pytracik, the benchmark's reference only (make bench-motion).
        from trac_ik import TracIK
    except ImportError:
        return None
    solver = TracIK(
        "world", "picker_tool", str(URDF), timeout=TIMEOUT, epsilon=EPSILON, solver_type="Speed"
    )
    lower, upper = solver.joint_limits
    mid = 0.5 * (lower + upper)
    rng = np.random.default_rng(seed)
    times, solved = [], 0
    for _ in range(samples):
        q = rng.uniform(lower, upper)
        pos, rot = solver.fk(q)
        t0 = time.perf_counter()
        sol = solver.ik(pos, rot, mid)
        times.append(time.perf_counter() - t0)
        solved += sol is not None
    return {"tracik_solve_rate": solved / samples, "tracik_mean_ms": 1e3 * float(np.mean(times))}


def main(argv=None) -> int:
    """Run the benchmark; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ws", required=True, help="catkin workspace with the built motion planner")
    ap.add_argument("--out", default="out/bench", help="folder for motion.json")
    ap.add_argument("--ik-samples", type=int, default=10000, help="IK queries for each solver")
    ap.add_argument(
        "--plan-queries",
        type=int,
        default=200,
        help="single-arm queries (half as many dual-arm ones follow)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = run_core(Path(args.ws), args.ik_samples, args.plan_queries)
    tracik = run_tracik(args.ik_samples)
    result.update(
        tracik
        or {
            "tracik_solve_rate": None,
            "tracik_mean_ms": None,
            "tracik_note": "pytracik not installed",
        }
    )
    result["load_average"] = round(os.getloadavg()[0], 2)
    result["cpus"] = os.cpu_count()
    line = json.dumps(result)
    (out / "motion.json").write_text(line + "\n")
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
