"""Whether the ceiling camera sees a spot of the table, from its depth image (no ROS).

After a release at the sphere the executive learns whether the piece went in by looking: a piece
that did not go in falls back to the table. Its absence from a view is evidence only if the camera
could see the spot, and the arms often stand between the camera and the table (the catcher's sphere
presents its cavities right under the camera). The depth image says so directly: where the table
(or a piece on it) is in view, the depth along the optical axis is that of the spot; where an arm
is in the way it is much nearer.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from dual_arm_htn.perception.camera import Camera

#: Radius (m) of the disc around a spot that a piece lying there covers (the puzzle's footprints
#: are ~5 cm across).
SPOT_RADIUS = 0.03
#: Depths this much (m) nearer than the spot's come from something above the table (a piece is
#: 5 cm high, an arm passing over the table is 0.3 m and more above it).
NEARER = 0.15
#: Share of the disc that may be hidden: perception keeps a blob down to 35 % of its colour's
#: smallest footprint (config/perception.yaml min_area_ratio), so a piece 70 % in view is seen.
MAX_HIDDEN = 0.3


def spot_in_view(
    depth: np.ndarray,
    camera: Camera,
    spot: Sequence[float],
    radius: float = SPOT_RADIUS,
    nearer: float = NEARER,
    max_hidden: float = MAX_HIDDEN,
) -> bool:
    """True when ``depth`` (H x W, metres along the optical axis; NaN or 0 where unknown) shows the
    table around ``spot`` (world xyz, m): at most ``max_hidden`` of the disc of ``radius`` around it
    (in pixels at its depth) is more than ``nearer`` nearer than the spot, or unknown. False when
    the spot is outside the image."""
    spot = np.asarray(spot, dtype=float)
    z = float(camera.depth_of(spot)[0])
    if not z > 0:
        return False
    u, v = camera.project(spot)[0]
    r = max(1, int(round(radius * camera.K[0, 0] / z)))
    cu, cv = int(round(u)), int(round(v))
    h, w = depth.shape[:2]
    if cu - r < 0 or cv - r < 0 or cu + r + 1 > w or cv + r + 1 > h:
        return False
    patch = np.asarray(depth[cv - r : cv + r + 1, cu - r : cu + r + 1], dtype=float)
    dv, du = np.mgrid[-r : r + 1, -r : r + 1]
    disc = du * du + dv * dv <= r * r
    blocked = ~np.isfinite(patch) | (patch <= 0) | (patch < z - nearer)
    return float(blocked[disc].mean()) <= max_hidden
