"""How to clear the ceiling camera's view of the pieces the arms hide: which arm moves and how far
(no ROS).

Sending both arms home shows the whole table, but an arm that hides no piece need not move, and
one that does need only go as far as uncovers it. :func:`clearing_goal` asks a prediction of which
spots each arm hides (:meth:`~dual_arm_htn.executive.robot.Perception.hidden_by`, from the robot
description and the camera model) at candidate points of each hiding arm, cheapest first, and
stops each arm at the first where it hides none of them: points of its straight way home in joint
space, and, with ``nudges``, turns of one of its joints alone (a turn of the base joint swings the
whole arm aside, often off a spot for less than the way home costs). Every joint has the same
limits (1 rad/s, 1 rad/s^2), so a rest-to-rest move takes as long as its largest joint change
needs, and that change orders the candidates.

Example (a stand-in prediction: the picker hides spot 0 until it is half way home)::

    >>> home = {"picker": (0.0,) * 7, "catcher": (0.0,) * 7}
    >>> now = {"picker": (1.0,) * 7, "catcher": (0.0,) * 7}
    >>> def hidden_by(joints, spots):
    ...     return {"picker": [0] if joints["picker"][0] > 0.5 else [], "catcher": []}
    >>> goal = clearing_goal(now, home, [(0.4, 0.2, 0.7)], hidden_by)
    >>> goal["picker"][0], goal["catcher"][0]
    (0.5, 0.0)
"""

from __future__ import annotations

from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS
from dual_arm_htn.wam import WAM_LIMITS

#: Points of an arm's way home tried in turn (fractions of the way): a tenth apart at first, as a
#: move's time grows with the square root of its length, the first tenths cost the most per metre.
FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 1.0)
#: Turns of one joint alone tried as well when asked (rad, either way): the base, shoulder and elbow
#: joints (0, 1, 3) carry the links whose image covers the table; the wrist's barely move it.
NUDGES = (0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
NUDGE_JOINTS = (0, 1, 3)
#: Kept from each joint's limit (rad).
LIMIT_MARGIN = 0.05

HiddenBy = Callable[[Mapping[str, Sequence[float]], Sequence[Sequence[float]]], Optional[dict]]


def candidates(
    q0: Sequence[float], q1: Sequence[float], fractions=FRACTIONS, nudges=()
) -> List[Tuple[float, Tuple[float, ...]]]:
    """(largest joint change, joints) of the points an arm at ``q0`` may clear the view from,
    cheapest first (ties: the way home to ``q1`` first): the ``fractions`` of its straight way home
    and each of ``nudges`` (rad) of one of :data:`NUDGE_JOINTS` either way, within the WAM's
    limits."""
    a, b = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    out = [(float(f * np.max(np.abs(b - a), initial=0.0)), 0, a + f * (b - a)) for f in fractions]
    for j in NUDGE_JOINTS:
        lo, hi = WAM_LIMITS[j]
        for d in nudges:
            for s in (1.0, -1.0):
                q = a.copy()
                q[j] += s * d
                if lo + LIMIT_MARGIN <= q[j] <= hi - LIMIT_MARGIN:
                    out.append((float(d), 1, q))
    out.sort(key=lambda c: (c[0], c[1]))
    return [(cost, tuple(float(v) for v in q)) for cost, _, q in out]


def clearing_goal(
    joints: Mapping[str, Sequence[float]],
    home: Mapping[str, Sequence[float]],
    spots: Sequence[Sequence[float]],
    hidden_by: HiddenBy,
    fractions: Sequence[float] = FRACTIONS,
    nudges: Sequence[float] = (),
    keep: Sequence[Sequence[float]] = (),
) -> Optional[Dict[str, Tuple[float, ...]]]:
    """The configuration (arm -> 7 joints) to move to so that no arm hides any of ``spots``: an
    arm that hides none stays where it is, one that hides some goes to the cheapest of its
    :func:`candidates` at which it hides none (with the other arm at its own goal), home if none.

    :param spots: where the pieces not seen now were last seen (world xyz, m).
    :param hidden_by: (joints, spots) -> arm -> indices of the spots it hides, or None.
    :param nudges: one-joint turns (rad) tried besides the way home (none: the way home only).
    :param keep: spots of pieces in view now (world xyz, m): a turn that would hide one of them
        is not taken (the way home is, as ever).
    :returns: None when nothing is predicted (no spots, no prediction) or no arm is predicted to
        hide a spot: the pieces are not where they were, and only a look from home can tell.
    """
    if not spots:
        return None
    now = hidden_by(joints, spots)
    if now is None:
        return None
    movers: List[str] = [a for a in ARMS if now.get(a)]
    if not movers:
        return None
    goal = {a: tuple(float(v) for v in joints[a]) for a in ARMS}
    for arm in movers:
        q = tuple(float(v) for v in home[arm])
        way = {tuple(float(v) for v in c) for _, c in candidates(joints[arm], home[arm], fractions)}
        everything = list(spots) + list(keep)
        for _, cand in candidates(joints[arm], home[arm], fractions, nudges):
            seen = hidden_by({**goal, arm: cand}, everything if cand not in way else spots)
            if seen is not None and not seen.get(arm):
                q = cand
                break
        goal[arm] = q
    return goal


__all__ = ["clearing_goal", "candidates", "FRACTIONS", "NUDGES"]
