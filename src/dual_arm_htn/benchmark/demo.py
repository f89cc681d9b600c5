"""``make demo``: the whole system on ``s1_five_pieces`` with strategy F, headless.

Prints one progress line per event (one per piece at least) and the metrics JSON as its last line;
leaves in the output folder ``perception.png``, ``plan.txt`` (the decomposition trees),
``metrics.json``, the launch log and the simulator referee's ``scene_before.png`` and
``scene_after.png``; with ``--rviz`` (``make demo-rviz``) the four RViz pictures too.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dual_arm_htn.benchmark.runs import RunFailed, run_system
from dual_arm_htn.ros.screenshots import MOMENTS, picture_name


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

    launch = "demo_rviz.launch" if args.rviz else "system.launch"
    names = [picture_name(m) for m in MOMENTS] if args.rviz else []
    for name in names:
        (out / name).unlink(missing_ok=True)
    try:
        # With RViz the launch ends by itself after the last picture (rviz_screenshots).
        metrics = run_system(
            args.scenario,
            args.strategy,
            args.seed,
            out,
            args.timeout,
            show,
            launch,
            to_the_end=args.rviz,
        )
    except RunFailed as e:
        print(f"demo: {e}", file=sys.stderr)
        return 1
    print(json.dumps(metrics), flush=True)
    if names:
        missing = [n for n in names if not (out / n).is_file()]
        if missing:
            print(f"demo: no screenshot {', '.join(missing)} in {out}", file=sys.stderr)
            return 1
        print(f"demo: screenshots {', '.join(names)} in {out}", flush=True)
    return 0 if metrics.get("completed") else 1
