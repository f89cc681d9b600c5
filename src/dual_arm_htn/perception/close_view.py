"""The close view's yaw of a held piece, in the convention of srv/Examine.srv ``yaw``: the yaw about
world z of the piece's *mirrored* footprint (the camera sees the base face of a piece held tool z up,
so the footprint appears mirrored over its x axis).

The executive turns this into the piece's in-hand yaw (executive/inhand.py); perception only says
what it saw.
"""

from __future__ import annotations

import math

import numpy as np

from dual_arm_htn.perception.xor import symmetry_period


def wrap_period(a: float, period: float) -> float:
    """The equivalent of ``a`` modulo ``period`` of smallest magnitude, in [-period/2, period/2)."""
    if period <= 0:
        return 0.0
    return (a + period / 2.0) % period - period / 2.0


def mirrored_view_yaw(yaw: float, mirrored: bool, polygon: np.ndarray, symmetry: int) -> float:
    """The close view's yaw in the mirrored convention of srv/Examine.srv.

    The close view's match may take the direct footprint for a mirror-symmetric shape (same outline):
    ``Rz(y) p`` then equals ``Rz(y - t) M p`` where ``M p = Rz(t) p`` (as sets) for the footprint's
    mirror image; ``t`` is found on the polygon's vertices. Returns ``yaw`` when ``mirrored``, NaN when
    the shape is not mirror-symmetric (a direct match cannot come from a base face).
    """
    if mirrored or symmetry == 0:
        return float(yaw)
    p = np.asarray(polygon, dtype=float)
    m = p * np.array([1.0, -1.0])
    scale = float(np.max(np.linalg.norm(p, axis=1)))
    best_t, best_d = 0.0, math.inf
    for t in np.radians(np.arange(0.0, 360.0, 0.25)):
        c, s = math.cos(t), math.sin(t)
        r = p @ np.array([[c, s], [-s, c]])
        d = float(np.max(np.min(np.linalg.norm(m[:, None, :] - r[None, :, :], axis=2), axis=1)))
        if d < best_d:
            best_t, best_d = float(t), d
    if best_d > 0.02 * scale:
        return float("nan")
    period = symmetry_period(symmetry)
    return float(wrap_period(yaw - best_t, period) % period)


def close_view_yaw(result, puzzle) -> float:
    """srv/Examine.srv ``yaw`` of a close look: the mirrored-footprint yaw of its best shape (NaN
    when unknown).

    :param result: :class:`~dual_arm_htn.perception.perceiver.ExamineResult` (its ``shapes``,
        ``similarity`` and the held blob's ``matches``).
    :param puzzle: the :class:`~dual_arm_htn.config.Puzzle` (footprints and symmetries).
    """
    if len(result.shapes) == 0:
        return float("nan")
    best = result.shapes[int(np.argmax(result.similarity))]
    m = result.blob.matches.get(best)
    if m is None:
        return float("nan")
    shape = puzzle.shapes[best]
    return mirrored_view_yaw(m.yaw, m.mirrored, shape.polygon, shape.symmetry)
