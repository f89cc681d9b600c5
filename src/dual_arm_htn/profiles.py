"""Time profiles of straight moves under velocity and acceleration limits (pure Python and numpy): the
one home of the rest-to-rest trapezoid on the Python side (on a straight joint line the C++ motion
planner's ``trajectory.cpp`` gives the same profile; a path with corners it rounds and times near
time-optimally along the rounded path).

- :func:`trapezoid_time`: the duration alone; :func:`joint_move_time` of a joint-space move (its
  slowest joint's);
- :func:`trapezoidal_profile`: samples ``(t, s, v)`` of the path parameter (the simulation's
  reference joint moves, the executive's wrist turn);
- :func:`time_path`: samples ``(t, q, qd)`` of a piecewise-linear joint path timed along its
  L-infinity arc length (the planner's in-process geometry).

Kept apart from the parts that use it so that none of them imports another for it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import List, Tuple

import numpy as np


def _shape(dist: float, vmax: float, amax: float) -> Tuple[float, float, float]:
    """(acceleration time, peak speed, duration) of the rest-to-rest profile over ``dist`` >= 0."""
    t_acc = vmax / amax
    if dist < vmax * t_acc:  # never reaches full speed: a triangle
        t_acc = math.sqrt(dist / amax)
        return t_acc, amax * t_acc, 2 * t_acc
    return t_acc, vmax, 2 * t_acc + (dist - vmax * t_acc) / vmax


def trapezoid_time(distance: float, vmax: float = 1.0, amax: float = 1.0) -> float:
    """Minimum time (s) to move ``|distance|`` from rest to rest under the speed and acceleration
    limits."""
    return _shape(abs(distance), vmax, amax)[2]


def joint_move_time(
    q0: Sequence[float], q1: Sequence[float], vmax: float = 1.0, amax: float = 1.0
) -> float:
    """Minimum time (s) of a rest-to-rest joint move from ``q0`` to ``q1``, each joint within the
    limits on its own: the slowest joint's :func:`trapezoid_time` (a straight joint line, every joint
    scaled to the slowest, takes exactly that).

    >>> round(joint_move_time((0.0, 0.0), (0.25, 3.0)), 3)
    4.0
    """
    return max((trapezoid_time(b - a, vmax, amax) for a, b in zip(q0, q1)), default=0.0)


def hermite_coeffs(t0, t1, q0, q1, v0, v1):
    """Polynomial coefficients in s = (t - t0) / h of the cubic Hermite segment between two points:
    (a, b, c, d, t0, h) with q(s) = a + b s + c s^2 + d s^3 (the motion a trajectory controller
    follows between two points of positions and velocities; numpy arrays give every segment at
    once)."""
    h = t1 - t0
    m0, m1 = v0 * h, v1 * h
    a = q0
    b = m0
    c = -3.0 * q0 - 2.0 * m0 + 3.0 * q1 - m1
    d = 2.0 * q0 + m0 - 2.0 * q1 + m1
    return a, b, c, d, t0, h


def _samples(
    dist: float, vmax: float, amax: float, dt: float, min_steps: int, knots: bool = False
) -> Tuple[float, List[Tuple[float, float, float]]]:
    t_acc, v_peak, total = _shape(dist, vmax, amax)
    n = max(min_steps, int(math.ceil(total / dt)))
    times = [total * i / n for i in range(n + 1)]
    if knots:  # the ends of the acceleration and deceleration phases too, instead of a sample
        # closer to them than a millisecond (a segment that short magnifies rounding)
        ks = sorted({t for t in (t_acc, total - t_acc) if 1e-3 < t < total - 1e-3})
        ks = [t for k, t in enumerate(ks) if k == 0 or t - ks[k - 1] > 1e-6]
        times = sorted([t for t in times if all(abs(t - k) > 1e-3 for k in ks)] + ks)
    samples = []
    for i, t in enumerate(times):
        if i == len(times) - 1:
            s, v = dist, 0.0
        elif t < t_acc:
            s, v = 0.5 * amax * t * t, amax * t
        elif t > total - t_acc:
            r = total - t
            s, v = dist - 0.5 * amax * r * r, amax * r
        else:
            s, v = 0.5 * amax * t_acc * t_acc + v_peak * (t - t_acc), v_peak
        samples.append((t, min(dist, max(0.0, s)), v))
    return total, samples


def trapezoidal_profile(
    dist: float, vmax: float, amax: float, dt: float, knots: bool = False
) -> Tuple[float, List[Tuple[float, float, float]]]:
    """Samples of a trapezoidal (or, when full speed is never reached, triangular) velocity profile
    of a path parameter going from 0 to ``dist`` >= 0, starting and ending at rest.

    :param vmax: speed limit of the parameter (> 0).
    :param amax: acceleration limit of the parameter (> 0).
    :param dt: wanted sampling period (s); the duration is split into at least 2 equal steps.
    :param knots: also sample where the acceleration changes (the ends of the speed-up and the
        start of the slow-down), so that the cubic Hermite through the samples, which a trajectory
        controller follows, is the profile itself; between two samples that straddle such a change
        that cubic reaches up to 1.5 times ``amax``.
    :returns: ``(total, samples)``: the duration and the samples ``(t, s, v)`` at
        ``t = total * i / n`` for ``i = 0..n`` (and the knots); the last is exactly
        ``s = dist, v = 0``.
    """
    return _samples(dist, vmax, amax, dt, 2, knots)


def time_path(
    path: Sequence[Sequence[float]], vmax: float = 1.0, amax: float = 1.0, dt: float = 0.1
) -> List[Tuple[float, np.ndarray, np.ndarray]]:
    """Time a piecewise-linear joint path with one trapezoid over its L-infinity arc length, so that
    no joint exceeds ``vmax``, nor ``amax`` along a segment (at a corner the direction turns at
    once: the in-process geometry's stand-in timing, not a controller's); sampled every ``dt`` s
    (at least once) and at the end.

    :param path: at least one configuration (rad); one configuration gives one sample at rest.
    :returns: samples ``(t, q, qd)``, the last exactly at the path's end.
    """
    p = np.asarray(path, dtype=float)
    if len(p) == 1:
        return [(0.0, p[0].copy(), np.zeros(p.shape[1]))]
    seg = np.max(np.abs(np.diff(p, axis=0)), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    _, samples = _samples(float(arc[-1]), vmax, amax, dt, 1)
    out = []
    for t, s, v in samples:
        i = int(np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(seg) - 1))
        f = 0.0 if seg[i] == 0 else (s - arc[i]) / seg[i]
        direction = (p[i + 1] - p[i]) / seg[i] if seg[i] > 0 else np.zeros(p.shape[1])
        out.append((float(t), p[i] + f * (p[i + 1] - p[i]), direction * v))
    return out
