"""An in-hand wrist turn folded into the picker's next motion (no ROS).

After a close look the executive turns picker_joint_7 by the in-hand correction
(:mod:`dual_arm_htn.executive.inhand`). Run on its own, that turn is a motion of a second or more in
which nothing else moves. :func:`blend_turn` instead adds the turn to the next picker trajectory of
the plan, growing from 0 at its start to the whole turn at its end, on picker_joint_7 only; the
trajectory's times, and so the step's duration, stay as planned.

What the driver follows between two points is the cubic Hermite of their positions and velocities
(as a joint_trajectory_controller does; the motion planner times its trajectories within the limits
as that cubic). A ramp that is one cubic over the whole trajectory (the smoothstep), a smoothstep
between two of its points, or a multiple of another joint's column is reproduced exactly by the
cubic of its point values and velocities, so
the turned joint's motion is the Hermite of the new points: :func:`hermite_bounds` measures that
motion exactly (positions, velocities and accelerations between the points, not only at them), and
a ramp is taken only when picker_joint_7 stays within its position, velocity and acceleration
limits all along. Otherwise the turn is run on its own, as before.

A turn of joint 7 spins the hand about the tool z axis only (the joint's axis passes through the
TCP): the tool point, its path and every other link keep what the motion planner checked; only the
fingers and the held piece are turned about that axis, by an amount between 0 and the correction at
every point, as the plan's later trajectories are turned by the whole correction.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.profiles import hermite_coeffs

#: Relative slack on the limits for the rounding of the planner's own points (a trajectory timed at
#: a limit has it to the last digits).
LIMIT_SLACK = 1e-6


@dataclass(frozen=True)
class ColumnBounds:
    """The extremes of one joint's motion along the Hermite cubic through its points.

    :param lowest: smallest position (rad); :param highest: largest position (rad).
    :param speed: largest |velocity| (rad/s); :param acceleration: largest |acceleration| (rad/s^2).
    """

    lowest: float
    highest: float
    speed: float
    acceleration: float


def hermite_bounds(times: Sequence[float], q: Sequence[float], v: Sequence[float]) -> ColumnBounds:
    """Extremes of the cubic Hermite through ``(times, q, v)`` (one joint, at least two points).

    On a segment of length h, q(s) = a + b s + c s^2 + d s^3 with s = (t - t0) / h; its velocity
    (b + 2 c s + 3 d s^2) / h is extreme at the ends or at s = -c / (3 d), its acceleration
    (2 c + 6 d s) / h^2 at the ends, and its position at the ends or where the velocity is 0.
    """
    t, q, v = (np.asarray(x, dtype=float) for x in (times, q, v))
    q0, b, c, d, _, h = hermite_coeffs(t[:-1], t[1:], q[:-1], q[1:], v[:-1], v[1:])
    acc = np.maximum(np.abs(2.0 * c), np.abs(2.0 * c + 6.0 * d)) / h**2
    speeds = [np.abs(v)]
    pos = [q]
    with np.errstate(divide="ignore", invalid="ignore"):
        s_v = np.where(d != 0.0, -c / (3.0 * d), -1.0)
        inside = (s_v > 0.0) & (s_v < 1.0)
        speeds.append(np.abs(b + 2.0 * c * s_v + 3.0 * d * s_v**2)[inside] / h[inside])
        # Zeros of the velocity: 3 d s^2 + 2 c s + b = 0 (or 2 c s + b = 0 when d = 0).
        disc = 4.0 * c * c - 12.0 * d * b
        root = np.sqrt(np.maximum(disc, 0.0))
        for s in ((-2.0 * c + root) / (6.0 * d), (-2.0 * c - root) / (6.0 * d), -b / (2.0 * c)):
            ok = np.isfinite(s) & (s > 0.0) & (s < 1.0) & (disc >= 0.0)
            s = np.where(ok, s, 0.0)
            pos.append((q0 + s * (b + s * (c + s * d)))[ok])
    pos_all, spd = np.concatenate(pos), np.concatenate(speeds)
    return ColumnBounds(
        float(pos_all.min()), float(pos_all.max()), float(spd.max()), float(acc.max())
    )


#: Where a ramp over part of a motion may start and end (fractions of its duration, taken at the
#: nearest point): the turn then runs where joint 7 has room, e.g. while the motion cruises.
WINDOW_STARTS = (0.0, 0.1, 0.2, 0.3, 0.4)
WINDOW_ENDS = (1.0, 0.9, 0.8, 0.7, 0.6)


def _smoothstep(t: np.ndarray, ta: float, tb: float) -> Tuple[np.ndarray, np.ndarray]:
    """3 u^2 - 2 u^3 of u = (t - ta) / (tb - ta) clipped to [0, 1], and its rate (1/s)."""
    u = np.clip((t - ta) / (tb - ta), 0.0, 1.0)
    return 3.0 * u**2 - 2.0 * u**3, 6.0 * u * (1.0 - u) / (tb - ta)


def _ramps(
    t: np.ndarray, cols: np.ndarray, vels: np.ndarray
) -> List[Tuple[str, np.ndarray, np.ndarray]]:
    """Candidate ramps (name, fraction at the points, its rate at the points), each from 0 at the
    start to 1 at the end and at rest at both ends: the smoothstep 3 u^2 - 2 u^3 over the whole
    trajectory (one cubic); the progress of each joint that moves, largest move first (the turn
    shares that joint's timing: on a straight joint line, joint 7 then runs the line to the
    turned end); the smoothstep over a part of it, longest first (its ends are points, so the
    cubic through the points is that piecewise cubic exactly)."""
    T = float(t[-1])
    out = [("smoothstep", *_smoothstep(t, 0.0, T))]
    moves = cols[-1] - cols[0]
    for j in np.argsort(-np.abs(moves)):
        if abs(moves[j]) < 1e-3:
            break
        out.append((f"joint {j}", (cols[:, j] - cols[0, j]) / moves[j], vels[:, j] / moves[j]))
    windows = {
        (int(np.argmin(np.abs(t - a * T))), int(np.argmin(np.abs(t - b * T))))
        for a in WINDOW_STARTS
        for b in WINDOW_ENDS
    }
    windows = sorted(
        ((i, k) for i, k in windows if k > i and (i, k) != (0, len(t) - 1)),
        key=lambda w: t[w[0]] - t[w[1]],
    )
    for i, k in windows:
        out.append((f"smoothstep {t[i]:.2f}-{t[k]:.2f} s", *_smoothstep(t, t[i], t[k])))
    return out


def blend_turn(
    trajectory: Trajectory,
    column: int,
    delta: float,
    joint_limit: float,
    max_velocity: float,
    max_acceleration: float,
) -> Tuple[Optional[Trajectory], str]:
    """``trajectory`` with ``delta`` (rad) added to its ``column`` (picker_joint_7) as a ramp from 0
    at its start to ``delta`` at its end (positions and velocities), or None when no ramp keeps
    that joint within ``|q| <= joint_limit``, ``|qd| <= max_velocity`` and ``|qdd| <=
    max_acceleration`` along the driver's cubic (and the ramp's turn between 0 and ``delta``).

    :returns: (the blended trajectory or None, a note saying which ramp or which limit stopped it).
    """
    pts = trajectory.points
    if len(pts) < 2 or pts[0].time_from_start != 0.0:
        return None, "the motion has no start point to blend from"
    if any(len(p.velocities) != len(p.positions) for p in pts):
        return None, "the motion has no velocities to blend with"
    t = np.array([p.time_from_start for p in pts])
    cols = np.array([p.positions for p in pts], dtype=float)
    vels = np.array([p.velocities for p in pts], dtype=float)
    slack = 1.0 + LIMIT_SLACK
    worst = ""
    for name, frac, rate in _ramps(t, cols, vels):
        share = hermite_bounds(t, frac, rate)
        if share.lowest < -1e-9 or share.highest > 1.0 + 1e-9:
            continue  # the turn would overshoot the correction or go back past the start
        q7 = cols[:, column] + delta * frac
        v7 = vels[:, column] + delta * rate
        got = hermite_bounds(t, q7, v7)
        over = [
            (got.acceleration / max_acceleration, f"{got.acceleration:.3f} rad/s^2"),
            (got.speed / max_velocity, f"{got.speed:.3f} rad/s"),
            (
                max(-got.lowest, got.highest) / joint_limit,
                f"{max(-got.lowest, got.highest):.3f} rad",
            ),
        ]
        bad = [text for ratio, text in over if ratio > slack]
        if not bad:
            new = []
            for p, q, v in zip(pts, q7, v7):
                pos, vel = list(p.positions), list(p.velocities)
                pos[column], vel[column] = float(q), float(v)
                new.append(replace(p, positions=tuple(pos), velocities=tuple(vel)))
            return Trajectory(trajectory.joint_names, tuple(new)), f"blended ({name} ramp)"
        worst = worst or f"picker_joint_7 would reach {', '.join(bad)}"
    return None, worst or "no ramp stays within the turn"
