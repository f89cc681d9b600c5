"""In-hand yaw correction after a close look (no ROS).

The picker grasps a piece with the tool yaw chosen from the ceiling view's yaw of the believed shape.
From the ceiling a blurred 20-pixel piece's yaw can be 20-30 deg off, more than the 15 deg the
insertion tolerates; the close look sees the piece large and measures how it really sits in the hand.
The executive then turns the picker's wrist (joint 7, whose axis is the tool z axis through the TCP)
by the difference for the rest of the plan, so the piece arrives aligned with its cavity: during
the plan's next picker motion when the turn blended into it keeps joint 7 within its limits
(:mod:`~dual_arm_htn.executive.wrist_blend`), else as a motion of its own before it.

Derivation (rotations about world z are ``Rz``; ``F = diag(1, -1, -1)`` is a half turn about x):

- Top grasp (tool z down, tool yaw ``g``): ``R_tool = Rz(g) F``. A piece lying with yaw ``psi`` has
  ``R_piece = Rz(psi)``, so in the tool frame ``R_tool^T R_piece = F Rz(psi - g)``. The **in-hand
  yaw** ``e = psi - g`` is the angle from the tool x to the piece x (about the piece's z axis).
  The plan *assumed* ``e_plan = psi_ceiling(shape) - g`` (a multiple of the symmetry period, since
  ``g`` is a symmetric equivalent of the ceiling yaw; :func:`assumed_inhand_yaw`).
- Close look (tool z up, tool yaw ``c``): ``R_tool = Rz(c)``, ``R_piece = Rz(c) F Rz(e)``. A
  footprint point ``p`` (piece xy) appears at world xy ``Rz(c) M Rz(e) p = Rz(c - e) M p`` with
  ``M = diag(1, -1)``: the camera sees the footprint mirrored over its x axis and turned by
  ``c - e``. The perception's close view reports exactly that angle ``v`` (the yaw of the mirrored
  footprint, srv/Examine.srv ``yaw``), so the **measured** in-hand yaw is ``e = c - v``
  (:func:`measured_inhand_yaw`).
- Insertion (tool z down, tool yaw ``i`` chosen for ``e_plan``): ``R_piece = Rz(i) F F Rz(e) =
  Rz(i + e)``; the plan needs ``i + e_plan``. Turning joint 7 by ``d`` turns the tool about its own
  z: ``R_tool Rz(d) = Rz(i - d) F`` (tool z points down, so +d about the tool z is -d about world
  z), and the piece's yaw becomes ``i - d + e``. Aligned when ``d = e - e_plan``, taken modulo the
  shape's symmetry period (:func:`correction`).

The sign of joint 7 relative to the tool z and the mirror convention of the close view were checked
in the simulator (test/unit/test_inhand.py: a hexagon grasped 20 deg off does not fit without the
correction and is inserted with it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.executive import wrist_blend
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.perception.close_view import wrap_period
from dual_arm_htn.perception.xor import symmetry_period
from dual_arm_htn.profiles import trapezoidal_profile
from dual_arm_htn.transforms import yaw_of_quat
from dual_arm_htn.wam import WAM_LIMITS, joint_limits

#: The joint whose axis is the picker's tool z axis (the TCP lies on it).
WRIST_JOINT = "picker_joint_7"


@dataclass(frozen=True)
class InHandParams:
    """Limits of the correction.

    :param min_deg: smaller corrections are skipped (the insertion tolerates 15 deg; below this the
        view's own error dominates).
    :param max_deg: corrections are capped at this magnitude. None by default (180 deg): the close
        view sees the held piece large and its yaw agrees with the truth within a few degrees,
        while the ceiling's yaw of a shape of low symmetry (the trapezoid, the sector: one period
        is a whole turn) can be off by any angle, so a large measured error is a grasp to correct,
        not a view to distrust (a cap turned it into a misfit at every try). For shapes of
        symmetry 4 and more the wrapped error is at most 45 deg anyway.
    :param joint_limit: |picker_joint_7| limit (rad) every corrected point must respect.
    :param max_velocity: joint velocity limit (rad/s) of the wrist rotation.
    :param max_acceleration: joint acceleration limit (rad/s^2) of the wrist rotation.
    """

    min_deg: float = 2.0
    max_deg: float = 180.0
    # The WAM's own limits of picker_joint_7 (wam.py, config/joint_limits.yaml).
    joint_limit: float = field(default_factory=lambda: min(-WAM_LIMITS[6][0], WAM_LIMITS[6][1]))
    max_velocity: float = field(default_factory=lambda: joint_limits()["picker_joint_7"].velocity)
    max_acceleration: float = field(
        default_factory=lambda: joint_limits()["picker_joint_7"].acceleration
    )


@dataclass(frozen=True)
class Correction:
    """What the correction decided.

    :param delta: offset added to picker_joint_7 (rad); 0 when skipped.
    :param error: in-hand yaw error, measured - assumed, wrapped to the symmetry period (rad).
    :param applied: delta is non-zero.
    :param note: what was done and why (for the progress message).
    """

    delta: float
    error: float
    applied: bool
    note: str


def assumed_inhand_yaw(piece_yaw: float, grasp_tool_yaw: float) -> float:
    """In-hand yaw the plan assumed: ceiling yaw of the believed shape minus the grasp tool yaw."""
    return piece_yaw - grasp_tool_yaw


def measured_inhand_yaw(look_tool_yaw: float, view_yaw: float) -> float:
    """In-hand yaw from the close view: close-look tool yaw minus the mirrored footprint's yaw."""
    return look_tool_yaw - view_yaw


def correction(
    assumed: float,
    measured: float,
    symmetry: int,
    wrist: Sequence[float] = (),
    params: InHandParams = InHandParams(),
) -> Correction:
    """The joint-7 offset that turns the held piece from ``measured`` to ``assumed`` in-hand yaw.

    :param assumed: in-hand yaw the plan assumed (rad, :func:`assumed_inhand_yaw`).
    :param measured: in-hand yaw the close view measured (rad, :func:`measured_inhand_yaw`).
    :param symmetry: the shape's symmetry order (0: a circle, nothing to correct).
    :param wrist: the picker_joint_7 values the offset will be added to (current and remaining
        points): the chosen symmetric equivalent keeps them all within ``joint_limit``.
    """
    period = symmetry_period(symmetry)
    if period == 0.0:
        return Correction(0.0, 0.0, False, "round piece: no yaw to correct")
    err = wrap_period(measured - assumed, period)
    deg = math.degrees(err)
    if abs(deg) < params.min_deg:
        return Correction(0.0, err, False, f"in-hand yaw off by {deg:.1f} deg: no correction")
    d = err
    note = ""
    cap = math.radians(params.max_deg)
    if abs(d) > cap:
        d = math.copysign(cap, d)
        note = f" (capped at {params.max_deg:.0f} deg)"
    q = np.asarray(list(wrist), dtype=float)
    # Equivalents d + k period, smallest first: the first that keeps joint 7 within its limits.
    for k in sorted(range(-symmetry, symmetry + 1), key=lambda k: abs(d + k * period)):
        cand = d + k * period
        if q.size == 0 or np.all(np.abs(q + cand) <= params.joint_limit):
            if k:
                note += f" (+{k} x {math.degrees(period):.0f} deg for the joint limits)"
            return Correction(
                cand,
                err,
                True,
                f"in-hand yaw off by {deg:.1f} deg: wrist turned by "
                f"{math.degrees(cand):.1f} deg{note}",
            )
    return Correction(
        0.0,
        err,
        False,
        f"in-hand yaw off by {deg:.1f} deg: no wrist turn keeps "
        f"picker_joint_7 within +-{params.joint_limit} rad",
    )


def wrist_column(trajectory: Trajectory) -> Optional[int]:
    """Index of picker_joint_7 in the trajectory's joints, or None when the picker does not move."""
    names = list(trajectory.joint_names)
    return names.index(WRIST_JOINT) if WRIST_JOINT in names else None


def offset_wrist(trajectory: Trajectory, delta: float) -> Trajectory:
    """The trajectory with ``delta`` added to every point's picker_joint_7 (unchanged when the picker
    is not in it). Velocities are unchanged: a constant offset does not alter them."""
    j = wrist_column(trajectory)
    if j is None or delta == 0.0:
        return trajectory
    pts = []
    for p in trajectory.points:
        q = list(p.positions)
        q[j] += delta
        pts.append(replace(p, positions=tuple(q)))
    return Trajectory(trajectory.joint_names, tuple(pts))


def wrist_turn(
    joint_names: Sequence[str],
    q: Sequence[float],
    delta: float,
    params: InHandParams = InHandParams(),
    dt: float = 0.05,
) -> Trajectory:
    """A trajectory that turns only picker_joint_7 of the current joints ``q`` by ``delta`` (trapezoidal
    or triangular velocity profile under the joint limits, sampled every ``dt`` s and where its
    acceleration changes).

    :param joint_names: the picker's 7 joint names, in the order of ``q``.
    """
    names = tuple(joint_names)
    j = names.index(WRIST_JOINT)
    q0 = np.asarray(q, dtype=float)
    # Sampled at the profile's knots too: the driver's cubic through the samples is the profile.
    _, samples = trapezoidal_profile(
        abs(delta), params.max_velocity, params.max_acceleration, dt, knots=True
    )
    sign = 1.0 if delta >= 0 else -1.0
    pts = []
    for t, s, v in samples:
        qi, vi = q0.copy(), np.zeros_like(q0)
        qi[j] += sign * s
        vi[j] = sign * v
        pts.append(TrajectoryPoint(tuple(qi.tolist()), tuple(vi.tolist()), float(t)))
    return Trajectory(names, tuple(pts))


def correct_plan(
    plan,
    step,
    segment,
    view_yaw: float,
    joints: Sequence[float],
    symmetry: int,
    params: InHandParams = InHandParams(),
) -> Tuple[Correction, Optional[Trajectory]]:
    """Plan the in-hand correction after a passed close look and apply it to the rest of ``plan``.

    The assumed in-hand yaw is the pick step's (``piece_yaw - grasp_yaw`` of its spec, when it grasped
    the piece as the examined shape); otherwise 0, which is what the insertion pose assumes (tool x
    along the piece x, modulo the symmetry). The close-look tool yaw is the examine step's
    ``look_pose``. When a correction is made, every picker trajectory of the plan after ``segment``
    gets ``delta`` on picker_joint_7 (in place: the plan's later segments are replaced), the next
    one blended from 0 to ``delta`` when it is the plan's next segment and the blend keeps the
    joint's limits (:func:`_offset_later`); otherwise the returned trajectory turns the wrist
    there from ``joints`` (run it first). Steps still symbolic (strategies A-C compute their
    motions later) are not corrected.

    :param plan: the :class:`~dual_arm_htn.htn.plan.Plan` being executed.
    :param step: its examine step (holds ``segment``); :param segment: the examine segment.
    :param view_yaw: the close view's yaw (srv/Examine.srv ``yaw``; NaN: no correction).
    :param joints: the picker's current 7 joints (picker_joint_1..7).
    :param symmetry: symmetry order of the examined shape.
    :returns: the decision and the wrist turn to run (None when nothing is to be done, or when
        the turn is blended into the next motion).
    """
    look = step.spec.get("look_pose") if isinstance(step.spec, dict) else None
    if look is None or not math.isfinite(view_yaw):
        return Correction(0.0, 0.0, False, "in-hand yaw unknown: no correction"), None
    assumed = 0.0
    steps = list(plan.steps)
    k = next((i for i, s in enumerate(steps) if s is step), len(steps))
    for s in steps[:k]:
        sp = s.spec if isinstance(s.spec, dict) else {}
        if (
            s.op == "pick"
            and s.piece in ("", segment.blob)
            and sp.get("shape") == segment.shape
            and "piece_yaw" in sp
            and "grasp_yaw" in sp
        ):
            assumed = assumed_inhand_yaw(float(sp["piece_yaw"]), float(sp["grasp_yaw"]))
    measured = measured_inhand_yaw(yaw_of_quat(look.orientation), view_yaw)
    # The remaining picker trajectories: after the examine segment in its step, then later steps.
    j = next((i for i, g in enumerate(step.segments) if g is segment), len(step.segments))
    later = [(step, i) for i in range(j + 1, len(step.segments))] + _slots(steps[k + 1 :])
    return _offset_later(later, assumed, measured, symmetry, joints, params)


def correct_held_plan(
    plan,
    look,
    view_yaw: float,
    joints: Sequence[float],
    symmetry: int,
    params: InHandParams = InHandParams(),
) -> Tuple[Correction, Optional[Trajectory]]:
    """The in-hand correction of a plan made while the piece is held after a close look that did
    not confirm the shape it was examined as: the re-plan inserts it as the shape the close view
    saw, with no examination of its own, so :func:`correct_plan` never runs for it. The same close
    view measured how the piece sits in the hand; the plan's insertion assumes in-hand yaw 0 (tool
    x along the piece x) modulo ``symmetry``, the shape it now inserts. Every picker trajectory of
    the plan gets the correction, its first blended in when that is the plan's first motion and
    the blend keeps the joint's limits; otherwise the returned turn runs first.

    :param look: the close-look tool pose of that examination (its step's ``look_pose``).
    :param view_yaw: its close view's yaw for the shape it saw (NaN: no correction).
    """
    if look is None or not math.isfinite(view_yaw):
        return Correction(0.0, 0.0, False, "in-hand yaw unknown: no correction"), None
    measured = measured_inhand_yaw(yaw_of_quat(look.orientation), view_yaw)
    return _offset_later(_slots(plan.steps), 0.0, measured, symmetry, joints, params)


def realise_turned(
    realise: Callable,
    step,
    joints: Mapping[str, Sequence[float]],
    geometry,
    delta: float,
    params: InHandParams = InHandParams(),
) -> Tuple[object, str]:
    """A symbolic step (strategies A-C compute its motions at execution time) realised for a piece
    whose in-hand correction turned the wrist by ``delta`` earlier in the plan: the plan's poses
    are those of a piece sitting as the grasp assumed, so the motions are planned from the joints
    without the turn and the turn is added to every picker point. They then start where the wrist
    is and reach each target turned by ``delta``; planned from the turned joints, a joint-space
    target (home) or an IK solution would undo the correction. (A turn of the wrist spins the hand
    about the tool axis only: what the motion planner checked barely changes, as for the
    corrections of planned trajectories.)

    :param realise: ``realise(step, joints, geometry)`` (:func:`dual_arm_htn.htn.realise.realise`).
    :param joints: arm -> current 7 joints (the turn included).
    :returns: the concrete step and a note; when the turned points would leave picker_joint_7's
        limits, the step realised from the joints as they are (the correction is lost) and a note
        that says so.
    """
    if delta == 0.0:
        return realise(step, joints, geometry), ""
    untouched = {a: tuple(float(v) for v in q) for a, q in joints.items()}
    q = list(untouched["picker"])
    q[6] -= delta
    out = realise(step, {**untouched, "picker": tuple(q)}, geometry)
    segs = []
    for g in out.segments:
        if g.kind == "trajectory" and g.trajectory is not None:
            g = replace(g, trajectory=offset_wrist(g.trajectory, delta))
            j = wrist_column(g.trajectory)
            if j is not None and any(
                abs(p.positions[j]) > params.joint_limit for p in g.trajectory.points
            ):
                return realise(step, untouched, geometry), (
                    f"the in-hand turn of {math.degrees(delta):.1f} deg would take "
                    f"{WRIST_JOINT} past +-{params.joint_limit} rad: not kept"
                )
        segs.append(g)
    return replace(out, segments=segs), ""


def _equivalents(delta: float, symmetry: int, wrist: Sequence[float], params: InHandParams):
    """``delta``, then the turns a whole symmetry period away from it, smallest first, that stay
    within the cap and keep every ``wrist`` point within picker_joint_7's limits."""
    yield delta
    period = symmetry_period(symmetry)
    q = np.asarray(list(wrist), dtype=float)
    cap = math.radians(params.max_deg) + 1e-9
    others = (delta + k * period for k in range(-symmetry, symmetry + 1) if k)
    for d in sorted(others, key=abs):
        if abs(d) <= cap and np.all(np.abs(q + d) <= params.joint_limit):
            yield d


def _slots(steps) -> list:
    """(step, segment index) of every segment of ``steps`` in order; a symbolic step (its motions
    computed when it runs) is one slot (step, None)."""
    out = []
    for s in steps:
        out += [(s, None)] if s.symbolic else [(s, i) for i in range(len(s.segments))]
    return out


def _picker_trajectory(slot) -> bool:
    s, i = slot
    return (
        i is not None
        and s.segments[i].kind == "trajectory"
        and s.segments[i].trajectory is not None
        and wrist_column(s.segments[i].trajectory) is not None
    )


def _offset_later(
    later,
    assumed: float,
    measured: float,
    symmetry: int,
    joints: Sequence[float],
    params: InHandParams,
) -> Tuple[Correction, Optional[Trajectory]]:
    """Decide the correction over the picker wrist points of ``later`` (the plan's (step, segment
    index) slots still to run, :func:`_slots`) and apply it to them. When the first slot is a
    picker trajectory, the turn is blended into it (:func:`~dual_arm_htn.executive.wrist_blend.
    blend_turn`: picker_joint_7 turned from 0 at its start to the correction at its end, within
    the joint's limits along the driver's cubic) and there is no turn of its own to run;
    otherwise, or when no blend keeps those limits, the wrist turn to run first is returned."""
    first = later[0] if later and _picker_trajectory(later[0]) else None
    later = [slot for slot in later if _picker_trajectory(slot)]
    wrist = [float(joints[6])]
    for s, i in later:
        t = s.segments[i].trajectory
        wrist += [p.positions[wrist_column(t)] for p in t.points]
    corr = correction(assumed, measured, symmetry, wrist, params)
    if not corr.applied:
        return corr, None
    blended, how, delta = None, "no picker motion next", corr.delta
    if first is not None:
        g = first[0].segments[first[1]]
        # The turn the other way round (a symmetry period away) aligns the piece as well: it may
        # fit where the shortest goes with the motion's own joint 7 at its limits.
        for d in _equivalents(corr.delta, symmetry, wrist, params):
            blended, why = wrist_blend.blend_turn(
                g.trajectory,
                wrist_column(g.trajectory),
                d,
                params.joint_limit,
                params.max_velocity,
                params.max_acceleration,
            )
            how = why if blended is not None or d == corr.delta else how
            if blended is not None:
                delta = d
                break
    for s, i in later:
        g = s.segments[i]
        if blended is not None and s is first[0] and i == first[1]:
            s.segments[i] = replace(g, trajectory=blended)
        else:
            s.segments[i] = replace(g, trajectory=offset_wrist(g.trajectory, delta))
    if blended is not None:
        note = corr.note
        if delta != corr.delta:
            note += f", as {math.degrees(delta):.1f} deg (the same to the piece)"
        return replace(corr, delta=delta, note=f"{note} during {first[0].text()}, {how}"), None
    names = tuple(f"picker_joint_{n}" for n in range(1, 8))
    note = f"{corr.note} on its own ({how})"
    return replace(corr, note=note), wrist_turn(names, joints, corr.delta, params)
