"""Where the piece labels stand: each text above its piece, raised further where it would cover
another label in RViz's default view (the orbit camera of config/dual_arm_htn.rviz).

Pieces lie a few centimetres apart, and the default view looks along the table at a shallow
angle: labels at one height over pieces one behind the other run into each other. A label is
given the lowest of a few heights at which its text, seen from the default view, covers no label
placed before it. Another view may still show labels overlapping; the default one shows them apart.
"""

from __future__ import annotations

import math
from typing import List, Sequence, Tuple

#: The default view's orbit angles (rad): config/dual_arm_htn.rviz ``Views/Current`` Yaw and Pitch
#: (test/unit/test_viz_labels.py keeps them equal).
VIEW_YAW, VIEW_PITCH = 0.3, 0.45
#: Heights a label may stand at above its piece's top (m), lowest first.
LEVELS = tuple(round(0.04 + 0.055 * k, 3) for k in range(8))
#: A character's width and a line's height as fractions of RViz's text height (as RViz draws
#: them, measured on its screenshots: a little generous, so that texts that touch count as
#: covering each other).
CHAR_WIDTH, LINE_HEIGHT = 0.55, 1.25

Box = Tuple[float, float, float, float]  # (left, right, bottom, top) in the view plane, m


def farness(position: Sequence[float], yaw: float = VIEW_YAW) -> float:
    """How far a world point lies from the orbit camera along its horizontal view direction (m,
    up to a constant)."""
    return -(float(position[0]) * math.cos(yaw) + float(position[1]) * math.sin(yaw))


def view_xy(position: Sequence[float], yaw: float = VIEW_YAW, pitch: float = VIEW_PITCH):
    """(right, up) of a world point in the orbit camera's view plane (parallel projection: at the
    default view's 2 m, the table's depth changes the scale by a few tenths at most)."""
    x, y, z = (float(v) for v in position)
    right = -x * math.sin(yaw) + y * math.cos(yaw)
    return right, farness(position, yaw) * math.sin(pitch) + z * math.cos(pitch)


def text_box(position: Sequence[float], text: str, height: float) -> Box:
    """The view-plane box of a text marker centred at ``position`` (RViz centres its texts)."""
    right, up = view_xy(position)
    lines = text.split("\n")
    half_w = 0.5 * CHAR_WIDTH * height * max(len(s) for s in lines)
    half_h = 0.5 * LINE_HEIGHT * height * len(lines)
    return right - half_w, right + half_w, up - half_h, up + half_h


def _overlap(a: Box, b: Box) -> float:
    w = min(a[1], b[1]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[2], b[2])
    return w * h if w > 0 and h > 0 else 0.0


def label_levels(
    tops: Sequence[Sequence[float]], texts: Sequence[str], height: float
) -> List[float]:
    """The height above each piece top (x, y, z of the top's centre) at which its text stands.

    Nearest the camera first, each label takes the lowest of :data:`LEVELS` where its box covers no
    box placed before it, or the one where it covers the least.
    """
    order = sorted(range(len(tops)), key=lambda i: farness(tops[i]))
    placed: List[Box] = []
    levels = [LEVELS[0]] * len(tops)
    for i in order:
        x, y, z = (float(v) for v in tops[i])
        best, best_cover, best_box = LEVELS[0], math.inf, None
        for level in LEVELS:
            box = text_box((x, y, z + level), texts[i], height)
            cover = sum(_overlap(box, other) for other in placed)
            if cover < best_cover:
                best, best_cover, best_box = level, cover, box
            if cover == 0.0:
                break
        levels[i] = best
        placed.append(best_box)
    return levels
