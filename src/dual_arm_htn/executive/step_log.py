"""Where the robot's seconds go: a run observer that times every plan step on the robot's clock and
writes what it saw as JSON lines (no ROS: the clock is a callable).

Each record has ``event`` and ``t`` (the robot's clock, simulated s):

- ``{"event": "step", "op", "args", "arms", "piece", "plan", "expected", "executed", "t0", "ok"}``
  for every step run (``expected`` the planner's cost, ``executed`` the clock's advance while the
  step ran, both in s; ``plan`` the number of the plan it belongs to), with ``motions``: per joint
  trajectory of the step its ``arms``, ``points``, ``duration`` and ``bound`` (the time-optimal
  rest-to-rest time between its end points under the joint limits: how far the timing and the
  path's detours are from the fastest move between the same two configurations);
- ``{"event": "planned", "plan", "order", "expected"}`` for every plan;
- ``{"event": "observed"}``, ``{"event": "piece", "piece", "what"}`` and ``{"event": "finished"}``.

The time between two steps that no step accounts for (the arms clearing the camera's view, an
in-hand correction before a plan's first step) is what :func:`breakdown` calls ``between``.

Example::

    >>> clock = iter([0.0, 0.0, 2.5, 3.0]).__next__
    >>> log = StepLog(clock)
    >>> from dual_arm_htn.htn.plan import Plan, Step
    >>> plan = Plan(True, steps=[Step("pick", ("0",), "picker", 2.4, piece="0")], order=["0"])
    >>> log.planned(plan); log.step_started(plan, 0); log.step_finished(plan, 0, True)
    >>> round(log.records[-1]["executed"], 2), log.records[-1]["expected"]
    (2.5, 2.4)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional

from dual_arm_htn import wam
from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.profiles import joint_move_time


class StepLog(RunObserver):
    """Times every step of a run on ``now`` and keeps the records (:attr:`records`).

    :param now: the robot's clock (simulated s).
    :param path: where :meth:`finished` writes the records (JSON lines); None: kept in memory.
    """

    def __init__(self, now: Callable[[], float], path: Optional[Path] = None):
        self.now = now
        self.path = Path(path) if path is not None else None
        self.records: List[dict] = []
        self._plans = 0
        self._t0: Optional[float] = None

    def _add(self, event: str, **fields) -> None:
        self.records.append({"event": event, "t": round(float(self.now()), 4), **fields})

    def observed(self, observation, belief) -> None:
        """Note the time of the observation."""
        self._add("observed")

    def planned(self, plan) -> None:
        """Note a new plan: its pieces and its expected cost."""
        self._plans += 1
        self._add(
            "planned", plan=self._plans, order=list(plan.order), expected=float(plan.total_cost)
        )

    def step_started(self, plan, index: int) -> None:
        """Start the step's stopwatch."""
        self._t0 = float(self.now())

    def step_finished(self, plan, index: int, ok: bool) -> None:
        """Record the step with its expected and executed seconds."""
        step = plan.steps[index]
        t0 = self._t0 if self._t0 is not None else float(self.now())
        t1 = float(self.now())
        self._t0 = None
        trajs = [seg for seg in step.segments if seg.trajectory is not None]
        self.records.append(
            {
                "event": "step",
                "t": round(t1, 4),
                "t0": round(t0, 4),
                "plan": self._plans,
                "op": step.op,
                "args": _plain(step.args),
                "arms": step.arms,
                "piece": step.piece,
                "expected": round(float(step.cost), 4),
                "executed": round(t1 - t0, 4),
                "ok": bool(ok),
                "motions": [_motion(seg) for seg in trajs],
                # The bound of the step's motions as one move (first start to last end): what a
                # move through a stop costs beyond the direct move's least time.
                "bound": (
                    round(
                        rest_to_rest_bound(trajs[0].trajectory.start, trajs[-1].trajectory.end), 4
                    )
                    if trajs and trajs[0].trajectory.points
                    else 0.0
                ),
            }
        )

    def piece(self, blob: str, event: str) -> None:
        """Note what happened to a piece."""
        self._add("piece", piece=str(blob), what=event)

    def finished(self, metrics: dict) -> None:
        """Note the end and write the records (when a path was given)."""
        self._add("finished")
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text("".join(json.dumps(r) + "\n" for r in self.records))


def joint_limits() -> tuple:
    """The smallest velocity (rad/s) and acceleration (rad/s^2) limit over the WAM's joints
    (:func:`dual_arm_htn.wam.joint_limits`: every joint has the same two)."""
    limits = wam.joint_limits().values()
    return min(j.velocity for j in limits), min(j.acceleration for j in limits)


def rest_to_rest_bound(q0, q1) -> float:
    """The least time (s) in which every joint goes from ``q0`` to ``q1`` from rest to rest within
    the limits of :func:`joint_limits` (:func:`~dual_arm_htn.profiles.joint_move_time`)."""
    return joint_move_time(q0, q1, *joint_limits())


def _motion(seg) -> dict:
    """A joint trajectory segment in brief: its arms, points, duration and rest-to-rest bound."""
    traj = seg.trajectory
    return {
        "arms": seg.arms,
        "points": len(traj.points),
        "duration": round(float(traj.duration), 4),
        "bound": round(rest_to_rest_bound(traj.start, traj.end), 4) if traj.points else 0.0,
    }


def _plain(value):
    """Tuples (pose ids) as lists, as JSON reads them back."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def step_kind(record: dict) -> str:
    """The kind of a step record for a breakdown: the operator, and for moves which arms move
    (``move_j_one picker``, ``move_j_both``)."""
    if record["op"] == "move_j_one":
        return f"move_j_one {record['args'][0]}"
    return record["op"]


def breakdown(records: Iterable[dict]) -> Dict[str, Dict[str, float]]:
    """Seconds by step kind over one run's records: ``{kind: {"n", "executed", "expected"}}``,
    with ``between`` for the time no step accounts for (from the first record to the last)."""
    out: Dict[str, Dict[str, float]] = {}
    records = list(records)
    stepped = 0.0
    for r in records:
        if r["event"] != "step":
            continue
        k = out.setdefault(step_kind(r), {"n": 0, "executed": 0.0, "expected": 0.0})
        k["n"] += 1
        k["executed"] += r["executed"]
        k["expected"] += r["expected"]
        stepped += r["executed"]
    if records:
        span = records[-1]["t"] - records[0]["t"]
        out["between"] = {"n": 0, "executed": span - stepped, "expected": 0.0}
    return out


__all__ = ["StepLog", "breakdown", "step_kind"]
