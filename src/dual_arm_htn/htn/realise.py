"""The concrete motions of a step: used by the operators while planning (strategies D-F) and by the
executive at execution time for symbolic steps (strategies A-C).

A step's ``spec`` is plain data:

- ``{"kind": "move", "targets": {arm: ("joints", q) | ("pose", Pose)}}`` (one arm, or both at once);
- ``{"kind": "sequence", "arm": "picker", "items": [...]}`` with items ``("cart", [Pose...], check)``,
  ``("gripper", "open"|"close")``, ``("dwell", seconds)``, ``("examine", blob, shape)``;
- ``{"kind": "none"}``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import load_world
from dual_arm_htn.htn.geometry import Geometry
from dual_arm_htn.htn.plan import Segment, Step, Trajectory
from dual_arm_htn.profiles import joint_move_time
from dual_arm_htn.wam import joint_limits

Joints = Tuple[float, ...]


@dataclass
class Outcome:
    """The motions of one step: ``segments``, the joints after them and their duration (cost)."""

    success: bool
    error: str = ""
    segments: List[Segment] = field(default_factory=list)
    joints: Dict[str, Joints] = field(default_factory=dict)
    cost: float = 0.0


def run_spec(
    spec: Mapping, joints: Mapping[str, Sequence[float]], geometry: Geometry, gripper_s: float = 1.0
) -> Outcome:
    """Compute the motions of a spec from ``joints`` (arm -> 7 values).

    :param gripper_s: expected seconds of one gripper command.
    :returns: an :class:`Outcome`; ``error`` names the failing geometry call.
    """
    q = {a: tuple(float(v) for v in j) for a, j in joints.items()}
    gripper_s = float(spec.get("gripper_s", gripper_s))
    kind = spec.get("kind", "none")
    if kind == "none":
        return Outcome(True, joints=q)
    if kind == "move":
        return _move(spec["targets"], q, geometry)
    if kind == "sequence":
        arm = spec.get("arm", "picker")
        other = "catcher" if arm == "picker" else "picker"
        segs: List[Segment] = []
        cost = 0.0
        for item in spec["items"]:
            if item[0] == "cart":
                r = geometry.plan_cartesian(arm, q[arm], item[1], q[other], bool(item[2]))
                if not r.success:
                    return Outcome(False, r.error)
                segs.append(
                    Segment("trajectory", arm, trajectory=r.trajectory, duration=r.duration)
                )
                q[arm] = tuple(r.end)
                cost += r.duration
            elif item[0] == "gripper":
                segs.append(Segment("gripper", "", command=item[1], duration=gripper_s))
                cost += gripper_s
            elif item[0] == "dwell":
                segs.append(Segment("dwell", "", seconds=float(item[1]), duration=float(item[1])))
                cost += float(item[1])
            elif item[0] == "examine":
                segs.append(Segment("examine", "", blob=str(item[1]), shape=str(item[2])))
            else:
                return Outcome(False, f"unknown spec item {item[0]!r}")
        return Outcome(True, "", segs, q, cost)
    return Outcome(False, f"unknown spec kind {kind!r}")


def _move(targets: Mapping, q: Dict[str, Joints], geometry: Geometry) -> Outcome:
    arms = [a for a in ("picker", "catcher") if a in targets]
    if len(arms) == 1:
        arm = arms[0]
        other = "catcher" if arm == "picker" else "picker"
        kind, value = targets[arm]
        if kind == "joints":
            r = geometry.plan(arm, q[arm], goal=value, other_joints=q[other])
        else:
            r = geometry.plan(arm, q[arm], goal_poses=[value], other_joints=q[other])
        if not r.success:
            return Outcome(False, r.error)
        moves = _fastest_way(
            lambda a, b: geometry.plan(arm, a, goal=b, other_joints=q[other]), r, _home(arm)
        )
        q = dict(q)
        q[arm] = tuple(r.end)
        return Outcome(True, "", _segments(arm, moves), q, sum(m.duration for m in moves))
    # Both arms: joint goals; a pose goal is solved by IK next to the other arm's goal.
    goals: Dict[str, Optional[Joints]] = {}
    for arm in arms:
        kind, value = targets[arm]
        goals[arm] = tuple(value) if kind == "joints" else None
    for arm in arms:
        if goals[arm] is None:
            other = "catcher" if arm == "picker" else "picker"
            ik = geometry.ik(arm, targets[arm][1], q[arm], goals[other] or q[other])
            if not ik.success:
                return Outcome(False, ik.error)
            goals[arm] = tuple(ik.joints)
    r = geometry.plan("both", q["picker"] + q["catcher"], goal=goals["picker"] + goals["catcher"])
    if not r.success:
        return Outcome(False, r.error)
    moves = _fastest_way(
        lambda a, b: geometry.plan("both", a, goal=b), r, _home("picker") + _home("catcher")
    )
    end = tuple(r.end)
    return Outcome(
        True,
        "",
        _segments("both", moves),
        {"picker": end[:7], "catcher": end[7:]},
        sum(m.duration for m in moves),
    )


#: Points of the straight way from a move's start (or its goal) towards home tried as a stop on the
#: way (fractions of the way).
VIA_FRACTIONS = (0.3,)


@functools.lru_cache(maxsize=2)
def _home(arm: str) -> Joints:
    """The arm's home joints (config/world.yaml)."""
    return tuple(float(v) for v in load_world()["arms"][arm]["home"])


@functools.lru_cache(maxsize=1)
def _fastest_limits() -> Tuple[float, float]:
    """The highest velocity and acceleration limits of any joint (config/joint_limits.yaml)."""
    limits = joint_limits().values()
    return max(j.velocity for j in limits), max(j.acceleration for j in limits)


def _least_time(a, b) -> float:
    """A lower bound (s) on any rest-to-rest motion from joints ``a`` to ``b`` within the joint
    limits: the straight line with every joint at the fastest limits (a path around something only
    takes longer)."""
    vmax, amax = _fastest_limits()
    return joint_move_time(a, b, vmax, amax)


#: Seconds a planned motion may come out shorter than :func:`_least_time` by rounding alone.
LEAST_TIME_SLACK = 1e-6


def _straight(traj: Trajectory) -> bool:
    """Whether a trajectory runs along the straight joint line from its start to its end."""
    a, b = np.asarray(traj.start, dtype=float), np.asarray(traj.end, dtype=float)
    d = b - a
    n = float(d @ d)
    for p in traj.points:
        x = np.asarray(p.positions, dtype=float) - a
        off = x - (float(x @ d) / n if n > 0 else 0.0) * d
        if float(np.abs(off).max(initial=0.0)) > 1e-6:
            return False
    return True


def _fastest_way(plan: Callable, direct, home: Joints) -> List:
    """The motions of the fastest way found from ``direct``'s start to its end: ``direct`` itself
    when it is the straight joint line; otherwise also two moves through a stop on the straight way
    from the start, or from the end, towards ``home`` (:data:`VIA_FRACTIONS`). A path that must go
    around something is planned by sampling and slows down at each of its corners; two straight
    moves out of the way and back are often faster.

    :param plan: (start joints, goal joints) -> a :class:`~dual_arm_htn.htn.geometry.MotionResult`.
    """
    if direct.trajectory is None or _straight(direct.trajectory):
        return [direct]
    start = np.asarray(direct.trajectory.start, dtype=float)
    end = np.asarray(direct.trajectory.end, dtype=float)
    h = np.asarray(home, dtype=float)
    best, best_s = [direct], direct.duration
    for base in (start, end):
        for f in VIA_FRACTIONS:
            via = tuple(float(v) for v in base + f * (h - base))
            # A stop whose two straight lines alone take as long as the best way cannot beat it:
            # not worth two motion queries.
            rest = max(0.0, _least_time(via, end) - LEAST_TIME_SLACK)
            if _least_time(start, via) - LEAST_TIME_SLACK + rest >= best_s:
                continue
            first = plan(tuple(start.tolist()), via)
            if not first.success or first.duration + rest >= best_s:
                continue
            second = plan(via, tuple(end.tolist()))
            if second.success and first.duration + second.duration < best_s:
                best, best_s = [first, second], first.duration + second.duration
    return best


def _segments(arms: str, moves: Sequence) -> List[Segment]:
    """The trajectory segments of ``moves`` (MotionResults) in order."""
    return [
        Segment("trajectory", arms, trajectory=m.trajectory, duration=m.duration) for m in moves
    ]


def realise(
    step: Step, joints: Mapping[str, Sequence[float]], geometry: Geometry, gripper_s: float = 1.0
) -> Step:
    """A symbolic step made concrete from the current joints (the executive times this into plan_s).

    :param step: a step of a plan (symbolic or not: a concrete step is returned unchanged).
    :param joints: arm -> current 7 joint values.
    :param geometry: the geometry to plan with (the ROS one at execution time).
    :returns: a copy with ``segments`` and ``cost`` filled and ``symbolic`` False.
    :raises RuntimeError: the motion cannot be computed (message: the failing geometry call).
    """
    if not step.symbolic:
        return step
    out = run_spec(step.spec, joints, geometry, gripper_s)
    if not out.success:
        raise RuntimeError(f"{step.text()}: {out.error}")
    return replace(step, segments=out.segments, cost=out.cost, symbolic=False)
