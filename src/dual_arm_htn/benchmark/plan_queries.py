"""Where one plan's time goes: the geometric queries of a strategy's first plan of a scenario.

Brings the system up without the executive (``executive:=false``: the simulated cell, the motion
planner, perception), observes the table as the executive does at a run's start, and plans the
next piece with each strategy asked (:meth:`dual_arm_htn.htn.Planner.plan_next`, a fresh planner
each: nothing memoised from another strategy) under :mod:`cProfile`, counting every query the
memo (:class:`~dual_arm_htn.htn.memo.CachedGeometry`) answered or passed on to the motion planner:

- ``asked`` / ``hits`` / ``sent`` per kind (ik, plan, cart, check, scene);
- of the queries sent, how many repeat an earlier one but for the scene (``same_but_scene``) and
  how many are within 1e-3 rad of an earlier one in the same scene (``near``); the failures;
- ``ros_s`` wall seconds waiting for the motion planner's answers, ``server_s`` of it spent in the
  motion planner (its own ``planning_time``/``solve_time``), and the plan's wall time;
- the functions with most own time (cProfile's ``tottime``).

One JSON line last, also written to ``<out>/queries.json``::

    python3 -m dual_arm_htn.benchmark.plan_queries --out out/queries --strategies EDF
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Dict, List

import numpy as np

from dual_arm_htn.benchmark.runs import Launch
from dual_arm_htn.sim import scenarios

#: Joint tolerance (rad) under which two sent queries count as near repeats.
NEAR = 1e-3


class Recorder:
    """Wraps a RosGeometry's service clients: every call's kind, request, wall time and the
    server's own time (from its response), plus the scene version each was asked in."""

    def __init__(self, geo) -> None:
        self.calls: List[dict] = []
        self.scene = 0
        for attr, kind in (
            ("_ik", "ik"),
            ("_plan", "plan"),
            ("_cart", "cart"),
            ("_check", "check"),
            ("_scene", "scene"),
        ):
            setattr(geo, attr, self._wrap(getattr(geo, attr), kind))

    def _wrap(self, service, kind: str):
        def call(**req):
            t0 = time.perf_counter()
            r = service(**req)
            wall = time.perf_counter() - t0
            server = float(getattr(r, "planning_time", getattr(r, "solve_time", 0.0)) or 0.0)
            if kind == "scene":
                self.scene += 1
            traj = getattr(r, "trajectory", None)
            self.calls.append(
                dict(
                    kind=kind,
                    wall=wall,
                    server=server,
                    scene=self.scene,
                    success=bool(r.success),
                    duration=float(getattr(r, "duration", 0.0)),
                    points=len(traj.points) if traj is not None else 0,
                    cached=bool(getattr(r, "cached", False)),
                    req=_plain(kind, req),
                )
            )
            return r

        return call


def _plain(kind: str, req: dict) -> tuple:
    """The parts of a request that decide its answer besides the scene, as plain values."""

    def pose(p):
        return (p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
                p.orientation.z, p.orientation.w)  # fmt: skip

    if kind == "ik":
        return (req["arm"], pose(req["pose"]), tuple(req["seed"]), tuple(req["other_joints"]))
    if kind == "plan":
        return (
            req["arm"],
            tuple(req["start"]),
            tuple(req["goal"]),
            tuple(pose(p) for p in req["goal_poses"]),
            tuple(req["other_joints"]),
        )
    if kind == "cart":
        return (
            req["arm"],
            tuple(req["start"]),
            tuple(pose(p) for p in req["waypoints"]),
            tuple(req["other_joints"]),
            req["check_collisions"],
        )
    if kind == "check":
        return (tuple(req["picker_joints"]), tuple(req["catcher_joints"]))
    return (tuple((o.id, pose(o.pose)) for o in req["pieces"]), req["held"])


def _flat(key) -> np.ndarray:
    """Every number of a request key, in order (strings left out)."""
    out: List[float] = []

    def walk(x):
        if isinstance(x, (tuple, list)):
            for v in x:
                walk(v)
        elif isinstance(x, (int, float)) and not isinstance(x, bool):
            out.append(float(x))

    walk(key)
    return np.asarray(out)


def repeats(calls: List[dict]) -> Dict[str, Dict[str, int]]:
    """Per kind: sent, exact repeats in the same scene, repeats but for the scene, near repeats
    (within :data:`NEAR`) in the same scene."""
    out: Dict[str, Dict[str, int]] = {}
    by_kind = defaultdict(list)
    for c in calls:
        by_kind[c["kind"]].append(c)
    for kind, cs in by_kind.items():
        seen_scene = set()
        seen_any = set()
        shapes = defaultdict(list)  # (scene, strings, length) -> numbers of earlier queries
        exact = but_scene = near = 0
        for c in cs:
            k = repr(c["req"])
            if (c["scene"], k) in seen_scene:
                exact += 1
            elif k in seen_any:
                but_scene += 1
            else:
                v = _flat(c["req"])
                strings = tuple(x for x in repr(c["req"]).split("'")[1::2])
                group = shapes[(c["scene"], strings, len(v))]
                if any(float(np.abs(v - w).max(initial=0.0)) <= NEAR for w in group):
                    near += 1
                group.append(v)
            seen_scene.add((c["scene"], k))
            seen_any.add(k)
        out[kind] = dict(sent=len(cs), exact=exact, same_but_scene=but_scene, near=near)
    return out


def compute(out: Path, strategies: str, scenario: str, seed: int) -> dict:
    """In a running system: observe, then plan the next piece with each strategy (profiled)."""
    # rospy and the ROS clients only in the computing process (inside the system).
    import rospy
    from sensor_msgs.msg import JointState

    from dual_arm_htn.htn import HtnConfig, Planner, State
    from dual_arm_htn.htn.memo import CachedGeometry
    from dual_arm_htn.perception.book import BeliefBook
    from dual_arm_htn.ros.calls import Service
    from dual_arm_htn.ros.geometry_client import RosGeometry
    from dual_arm_htn.ros.htn_planner_node import arm_joints, observation
    from dual_arm_htn.srv import Observe

    rospy.init_node("plan_queries", anonymous=True, disable_signals=True)
    observe = Service("perception/observe", Observe, 30.0)
    observe.wait(60.0)
    msg = rospy.wait_for_message("joint_states", JointState, timeout=60.0)
    joints = arm_joints(msg.name, msg.position)
    obs = observe()
    if not obs.success:
        raise RuntimeError(f"perception/observe: {obs.error}")
    kit = scenarios.kit(scenarios.load(scenario, seed))
    blobs, S = BeliefBook(in_play=list(kit)).similarity(observation(obs))
    result: Dict[str, object] = {"scenario": scenario, "seed": seed}
    for strategy in strategies:
        state = State.from_observation(blobs, S, joints)
        ros = RosGeometry(timeout=30.0, wait=60.0)
        rec = Recorder(ros)
        memo = CachedGeometry(ros)
        asked: Counter = Counter()
        for name in ("ik", "plan", "plan_cartesian", "check", "update_scene"):
            _count(memo, name, asked)
        planner = Planner(HtnConfig.load(), memo)
        prof = cProfile.Profile()
        t0 = time.perf_counter()
        prof.enable()
        plan = planner.plan_next(state, strategy)
        prof.disable()
        wall = time.perf_counter() - t0
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(12)
        (out / f"profile_{strategy}.txt").write_text(text.getvalue())
        prof.dump_stats(str(out / f"profile_{strategy}.prof"))
        with open(out / f"calls_{strategy}.jsonl", "w") as f:
            for c in rec.calls:
                f.write(json.dumps(c) + "\n")
        sent = Counter(c["kind"] for c in rec.calls)
        result[strategy] = dict(
            success=plan.success,
            order=plan.order,
            cost=round(plan.total_cost, 3),
            wall_s=round(wall, 3),
            ros_s=round(sum(c["wall"] for c in rec.calls), 3),
            server_s=round(sum(c["server"] for c in rec.calls), 3),
            ros_s_by_kind={
                k: round(sum(c["wall"] for c in rec.calls if c["kind"] == k), 3) for k in sent
            },
            asked=dict(asked),
            hits=memo.hits,
            sent=dict(sent),
            repeats=repeats(rec.calls),
            failed=dict(Counter(c["kind"] for c in rec.calls if not c["success"])),
            failed_server_s=round(sum(c["server"] for c in rec.calls if not c["success"]), 3),
        )
        print(json.dumps({strategy: result[strategy]}), flush=True)
    (out / "queries.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def _count(memo, name: str, asked: Counter) -> None:
    """Count the calls of one of the memo's methods (asked of the memo, hit or not)."""
    fn = getattr(memo, name)

    def counted(*a, **k):
        asked[name] += 1
        return fn(*a, **k)

    setattr(memo, name, counted)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out/queries")
    ap.add_argument("--strategies", default="EDF")
    ap.add_argument("--scenario", default="s1_five_pieces")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compute", action="store_true", help="inside a running system")
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if args.compute:
        print(json.dumps(compute(out, args.strategies, args.scenario, args.seed)))
        return 0
    kit = scenarios.kit_text(scenarios.load(args.scenario, args.seed))
    launch_args = [
        ("scenario", args.scenario),
        ("strategy", args.strategies[0]),
        ("seed", str(args.seed)),
        ("out", str(out)),
        ("executive", "false"),
        ("kit", kit),
    ]
    (out / "queries.json").unlink(missing_ok=True)
    with Launch(out, "system.launch", launch_args) as system:
        system.drain()
        with open(out / "compute.log", "w") as log:
            subprocess.run(
                [sys.executable, "-m", "dual_arm_htn.benchmark.plan_queries", "--compute"]
                + ["--out", str(out), "--strategies", args.strategies]
                + ["--scenario", args.scenario, "--seed", str(args.seed)],
                env=system.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                timeout=600,
                check=False,
            )
    path = out / "queries.json"
    if not path.exists():
        print(f"no result: see {out / 'compute.log'}")
        return 1
    print(json.dumps(json.loads(path.read_text())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
