"""What the RViz markers cost the executive, without ROS: a run's observer calls replayed through
:class:`~dual_arm_htn.ros.markers.MarkerPublisher` (every MarkerArray built, converted and
serialised as for the wire), on strategy F's plans for a scenario's pieces made with the in-process
geometry.

The executive's thread pays only for queueing each call; the marker thread builds, converts and
serialises. Both are measured per plan step (a step is ``step_started`` ... ``step_finished`` with
its piece events). One JSON line last::

    python3 -m dual_arm_htn.benchmark.markers --scenario s1_five_pieces
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
from typing import List

import numpy as np

from dual_arm_htn.config import load_puzzle
from dual_arm_htn.htn import HtnConfig, Planner, State
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.perception.book import Observation
from dual_arm_htn.ros.markers import MarkerPublisher
from dual_arm_htn.sim import scenarios


def _observation(scenario: str, seed: int, gone: List[str]) -> Observation:
    """The scenario's pieces as blobs at their true poses, S sure of each (the cost does not
    depend on how good the view is), without the ``gone`` ones."""
    puzzle = load_puzzle()
    pieces = [p for p in scenarios.load(scenario, seed).pieces if p.id not in gone]
    cols = puzzle.shape_names
    blobs, S = [], np.zeros((len(pieces), len(cols)))
    for i, p in enumerate(pieces):
        colour = puzzle.shapes[p.shape].colour
        shapes = list(puzzle.shapes_of(colour))
        blobs.append(
            dict(
                id=int(p.id),
                colour=colour,
                position=(p.x, p.y, 0.70),
                yaw=p.yaw,
                shapes=shapes,
                yaws=[p.yaw] * len(shapes),
            )
        )
        for s in shapes:
            S[i, cols.index(s)] = 0.9 if s == p.shape else 0.2
    return Observation(blobs, [p.id for p in pieces], cols, S)


def main(argv=None) -> int:
    """Replay the run, print the costs as one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="s1_five_pieces")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    geometry = LocalGeometry()
    planner = Planner(HtnConfig.load(), geometry)
    sizes = []

    def publish(arr) -> None:
        buf = io.BytesIO()
        arr.serialize(buf)
        sizes.append(buf.tell())

    markers = MarkerPublisher(now=lambda: 0.0, publish=publish)
    per_step: List[float] = []
    gone: List[str] = []
    joints = {a: geometry.home[a] for a in ("picker", "catcher")}
    while True:
        obs = _observation(args.scenario, args.seed, gone)
        if not obs.rows:
            break
        S = {"rows": obs.rows, "cols": obs.cols, "data": obs.S.ravel().tolist()}
        markers.observed(obs, (obs.rows, obs.cols, obs.S))
        state = State.from_observation(obs.blobs, S, joints)
        plan = planner.plan_next(state, "F")
        if not plan.success:
            raise SystemExit(f"markers benchmark: no plan: {plan.error}")
        markers.planned(plan)
        markers.flush(10.0)
        for i, step in enumerate(plan.steps):
            before = markers.costs.callback_s
            markers.step_started(plan, i)
            if step.op == "pick":
                markers.piece(step.piece, "picked")
            if step.op == "examine":
                markers.piece(step.piece, "examined")
            if step.op == "insert":
                markers.piece(step.piece, "inserted")
            markers.step_finished(plan, i, True)
            per_step.append(markers.costs.callback_s - before)
            markers.flush(10.0)  # one step's picture at a time, as the robot's pace allows
        joints = {a: plan.final_state.joints[a] for a in joints}
        gone += plan.order
    markers.finished({"completed": True})
    markers.close()
    c = markers.costs
    result = {
        "scenario": args.scenario,
        "steps": len(per_step),
        "executive_us_per_step_mean": round(statistics.mean(per_step) * 1e6, 1),
        "executive_us_per_step_max": round(max(per_step) * 1e6, 1),
        "marker_thread_cpu_ms_per_publish_mean": round(c.worker_s / max(1, c.publishes) * 1e3, 2),
        "marker_thread_cpu_ms_per_publish_max": round(c.worker_max_s * 1e3, 2),
        "marker_thread_cpu_ms_per_step": round(c.worker_s / max(1, len(per_step)) * 1e3, 2),
        "publishes": c.publishes,
        "array_kib_max": round(max(sizes) / 1024, 1),
    }
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
