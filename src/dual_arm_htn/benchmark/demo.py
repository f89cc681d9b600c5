"""``make demo``: the whole system on ``s1_five_pieces`` with strategy F, headless.

Prints one progress line per event (one per piece at least) and the metrics JSON as its last line;
leaves in the output folder ``perception.png``, ``plan.txt`` (the decomposition trees),
``metrics.json``, the launch log and the simulator referee's ``scene_before.png`` and
``scene_after.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dual_arm_htn.benchmark.runs import RunFailed, run_system


def main(argv=None) -> int:
    """Run the demo; 0 when the puzzle was solved."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/demo", help="output folder")
    ap.add_argument("--scenario", default="s1_five_pieces")
    ap.add_argument("--strategy", default="F")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=600.0, help="wall seconds")
    ap.add_argument(
        "--rviz",
        action="store_true",
        help="with RViz and screenshots of its window in the output folder (launch/demo_rviz.launch)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    print(
        f"demo: {args.scenario}, strategy {args.strategy}, seed {args.seed}; output in {out}",
        flush=True,
    )

    def show(line: str) -> None:
        if line.startswith("[progress]"):
            print(line[len("[progress] ") :], flush=True)

    try:
        launch = "demo_rviz.launch" if args.rviz else "system.launch"
        metrics = run_system(
            args.scenario, args.strategy, args.seed, out, args.timeout, show, launch
        )
    except RunFailed as e:
        print(f"demo: {e}", file=sys.stderr)
        return 1
    print(json.dumps(metrics), flush=True)
    return 0 if metrics.get("completed") else 1
