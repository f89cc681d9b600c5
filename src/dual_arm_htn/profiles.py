"""Time parameterisation of a straight move under velocity and acceleration limits (pure Python).

Shared by the simulation's reference joint moves (:func:`dual_arm_htn.sim.reference.joint_move`)
and the executive's wrist turn (:func:`dual_arm_htn.executive.inhand.wrist_turn`); kept apart from
both so that the executive does not import the simulation (PyBullet).
"""

from __future__ import annotations

import math
from typing import List, Tuple


def trapezoidal_profile(
    dist: float, vmax: float, amax: float, dt: float
) -> Tuple[float, List[Tuple[float, float, float]]]:
    """Samples of a trapezoidal (or, when full speed is never reached, triangular) velocity profile
    of a path parameter going from 0 to ``dist`` >= 0, starting and ending at rest.

    :param vmax: speed limit of the parameter (> 0).
    :param amax: acceleration limit of the parameter (> 0).
    :param dt: wanted sampling period (s); the duration is split into at least 2 equal steps.
    :returns: ``(total, samples)``: the duration and the samples ``(t, s, v)`` at
        ``t = total * i / n`` for ``i = 0..n``; the last is exactly ``s = dist, v = 0``.
    """
    t_acc = vmax / amax
    if dist < vmax * t_acc:  # never reaches full speed
        t_acc = math.sqrt(dist / amax)
        v_peak, total = amax * t_acc, 2 * t_acc
    else:
        v_peak, total = vmax, 2 * t_acc + (dist - vmax * t_acc) / vmax
    n = max(2, int(math.ceil(total / dt)))
    samples = []
    for i in range(n + 1):
        t = total * i / n
        if i == n:
            s, v = dist, 0.0
        elif t < t_acc:
            s, v = 0.5 * amax * t * t, amax * t
        elif t > total - t_acc:
            r = total - t
            s, v = dist - 0.5 * amax * r * r, amax * r
        else:
            s, v = 0.5 * amax * t_acc * t_acc + v_peak * (t - t_acc), v_peak
        samples.append((t, s, v))
    return total, samples
