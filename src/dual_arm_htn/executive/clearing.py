"""How to clear the ceiling camera's view of the pieces the arms hide: which arm moves and how far
(no ROS).

Sending both arms home shows the whole table, but an arm that hides no piece need not move, and
one that does need only go as far as uncovers it. :func:`clearing_goal` asks a prediction of which
spots each arm hides (:meth:`~dual_arm_htn.executive.robot.Perception.hidden_by`, from the robot
description and the camera model) along each hiding arm's straight way home in joint space, and
stops each arm at the first point of that way where it hides none of them.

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

#: Points of an arm's way home tried in turn (fractions of the way): a tenth apart at first, as a
#: move's time grows with the square root of its length, the first tenths cost the most per metre.
FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 1.0)

HiddenBy = Callable[[Mapping[str, Sequence[float]], Sequence[Sequence[float]]], Optional[dict]]


def clearing_goal(
    joints: Mapping[str, Sequence[float]],
    home: Mapping[str, Sequence[float]],
    spots: Sequence[Sequence[float]],
    hidden_by: HiddenBy,
    fractions: Sequence[float] = FRACTIONS,
) -> Optional[Dict[str, Tuple[float, ...]]]:
    """The configuration (arm -> 7 joints) to move to so that no arm hides any of ``spots``: an
    arm that hides none stays where it is, one that hides some goes the first of ``fractions`` of
    its straight joint-space way home at which it hides none (with the other arm at its own goal).

    :param spots: where the pieces not seen now were last seen (world xyz, m).
    :param hidden_by: (joints, spots) -> arm -> indices of the spots it hides, or None.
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
        q0 = np.asarray(joints[arm], dtype=float)
        q1 = np.asarray(home[arm], dtype=float)
        for f in fractions:
            q = tuple(float(v) for v in q0 + f * (q1 - q0))
            seen = hidden_by({**goal, arm: q}, spots)
            if seen is not None and not seen.get(arm):
                break
        goal[arm] = q
    return goal


__all__ = ["clearing_goal", "FRACTIONS"]
