"""Pieces of one colour that lie a few millimetres apart, told apart in the sharp depth image.

Why: the Kinect's colour image is blurred by ~4 px (~1 cm on the table from the ceiling), so two
pieces of one colour less than about a centimetre apart make one connected colour component, whose
centre lies in the gap between them. The depth image is not blurred: the gap shows the table (or
the lower part of a side wall), 3 cm deeper than the faces, so the pixels at the face's depth fall
apart into one region per piece. Each region big enough to be a piece becomes a component of its
own; the component's colour pixels go to the nearest region (the blurred outline is shared
between them at the gap).

Pieces that touch leave no gap in the depth image either: such a component stays whole, and
:func:`looks_merged` tells the caller that its face is larger than any one footprint of its
colour can be, or matches none (a Blob with ``merged`` set: its centre may be a gap, not a piece).
"""

from __future__ import annotations

from dataclasses import replace
from typing import List

import cv2
import numpy as np

from dual_arm_htn.perception.segmentation import Component


def split_by_depth(comp: Component, min_part_px: float) -> List[Component]:
    """``comp`` as one component per region of its sharp depth face (4-connected) of at least
    ``min_part_px`` pixels; ``[comp]`` when there are fewer than two such regions.

    A region smaller than that (a star point cut off by depth noise, a sliver of wall at the gap)
    is no piece: its colour pixels join the nearest big region like the rest.

    :param comp: a component of the table view, with its ``depth_face``.
    :param min_part_px: the fewest face pixels a piece of its colour shows (the smallest
        footprint's area in pixels, times the accepted shortfall).
    """
    sharp = comp.depth_face
    if sharp is None or not sharp.any():
        return [comp]
    n, lab, stats, _ = cv2.connectedComponentsWithStats(sharp.astype(np.uint8), connectivity=4)
    big = [k for k in range(1, n) if stats[k, cv2.CC_STAT_AREA] >= min_part_px]
    if len(big) < 2:
        return [comp]
    # Every pixel of the crop labelled with its nearest big region (distance transform's labels:
    # 0 on the regions, one label per zero pixel).
    seeds = np.isin(lab, big)
    _, nearest = cv2.distanceTransformWithLabels(
        (~seeds).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL
    )
    # Map each seed pixel's label to its region, then every pixel through its nearest seed pixel.
    seed_label = np.zeros(int(nearest.max()) + 1, dtype=np.int32)
    seed_label[nearest[seeds]] = lab[seeds]
    owner = seed_label[nearest]
    out = []
    u0, v0 = comp.origin
    for k in big:
        face = comp.face & (owner == k)
        vs, us = np.nonzero(face)
        if len(us) == 0:
            continue
        out.append(
            replace(
                comp,
                face=face,
                centroid=np.array([us.mean() + u0, vs.mean() + v0]),
                n_pixels=int(len(us)),
                depth_face=lab == k,
            )
        )
    return out if len(out) >= 2 else [comp]


def looks_merged(
    area: float, largest_footprint: float, best_score: float, area_ratio: float, min_score: float
) -> bool:
    """Whether a face cannot be one piece of its colour: its ``area`` (m^2) is more than
    ``area_ratio`` times the colour's largest footprint (one face measures within ~12 % of its
    footprint), or its outline matches no footprint: the best XOR score ``best_score`` is below
    ``min_score`` (one piece scores ~0.6 at worst from the ceiling, two touching ~0.3)."""
    return area > area_ratio * largest_footprint or best_score < min_score
