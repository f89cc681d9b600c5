"""The concrete motions of a step: used by the operators while planning (strategies D-F) and by the
executive at execution time for symbolic steps (strategies A-C).

A step's ``spec`` is plain data:

- ``{"kind": "move", "targets": {arm: ("joints", q) | ("pose", Pose)}}`` (one arm, or both at once);
- ``{"kind": "sequence", "arm": "picker", "items": [...]}`` with items ``("cart", [Pose...], check)``,
  ``("gripper", "open"|"close")``, ``("dwell", seconds)``, ``("examine", blob, shape)``;
- ``{"kind": "none"}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from dual_arm_htn.htn.geometry import Geometry
from dual_arm_htn.htn.plan import Segment, Step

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
    """One motion to the targets: the geometry answers the fastest way it finds (the motion
    planner's straight line, or out of the way and back through a rounded corner, or a sampled
    path with rounded corners)."""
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
        q = dict(q)
        q[arm] = tuple(r.end)
        return Outcome(True, "", _segments(arm, [r]), q, r.duration)
    # Both arms: joint goals; a pose goal is solved by IK next to the other arm's goal (or, for the
    # first of two pose goals, next to where the other arm is).
    goals = _goal_joints(targets, q, geometry, arms)
    if isinstance(goals, str) and len(arms) == 2 and all(targets[a][0] == "pose" for a in arms):
        # Where the other arm is can be in the way of the first arm's goal (the catcher part of the
        # way to a cavity, under the picker's insertion pose): solve the other arm's goal first,
        # checked against the first arm's home (neither is where it is now at the end; the plan
        # checks the goals together).
        again = _goal_joints(targets, q, geometry, arms[::-1], first_free=True)
        goals = goals if isinstance(again, str) else again
    if isinstance(goals, str):
        return Outcome(False, goals)
    r = geometry.plan("both", q["picker"] + q["catcher"], goal=goals["picker"] + goals["catcher"])
    if not r.success:
        return Outcome(False, r.error)
    end = tuple(r.end)
    return Outcome(
        True, "", _segments("both", [r]), {"picker": end[:7], "catcher": end[7:]}, r.duration
    )


def _goal_joints(
    targets: Mapping,
    q: Dict[str, Joints],
    geometry: Geometry,
    order: Sequence[str],
    first_free: bool = False,
):
    """Each arm's goal joints (IK for a pose goal, in ``order``, next to the other's goal or else
    where it is, or its home with ``first_free``), or the failing IK's error."""
    goals: Dict[str, Optional[Joints]] = {}
    for arm in order:
        kind, value = targets[arm]
        goals[arm] = tuple(value) if kind == "joints" else None
    for arm in order:
        if goals[arm] is None:
            other = "catcher" if arm == "picker" else "picker"
            near = goals[other] or (None if first_free else q[other])
            ik = geometry.ik(arm, targets[arm][1], q[arm], near)
            if not ik.success:
                return ik.error
            goals[arm] = tuple(ik.joints)
    return goals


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
