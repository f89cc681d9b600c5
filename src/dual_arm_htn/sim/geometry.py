"""2-D footprint geometry of the simulation: prism meshes, placed polygons, outline distances
(rigid-body maths lives in :mod:`dual_arm_htn.transforms`).

Pure numpy; nothing here imports PyBullet or ROS.
"""

from __future__ import annotations

import math
from typing import List

import numpy as np


# --------------------------------------------------------------------------------------------------
# Footprints
# --------------------------------------------------------------------------------------------------
def prism_mesh(poly: np.ndarray, z0: float, z1: float):
    """A closed triangle mesh of the footprint extruded from z0 to z1, flat-shaded.

    Vertices are duplicated per face so that every face has its own normal (the renderer shades per
    vertex). The caps are fans from the centroid, which is exact for convex and star-shaped
    footprints (all of the puzzle's).

    :returns: (vertices (N, 3) list, indices list, normals list), counter-clockwise from outside.
    """
    n = len(poly)
    verts: List[List[float]] = []
    norms: List[List[float]] = []
    idx: List[int] = []

    def add(v, nrm):
        verts.append([float(v[0]), float(v[1]), float(v[2])])
        norms.append(list(nrm))
        return len(verts) - 1

    # Top cap (+z) and bottom cap (-z): fans from the centroid.
    ct = add((0, 0, z1), (0, 0, 1))
    top = [add((x, y, z1), (0, 0, 1)) for x, y in poly]
    cb = add((0, 0, z0), (0, 0, -1))
    bot = [add((x, y, z0), (0, 0, -1)) for x, y in poly]
    for i in range(n):
        j = (i + 1) % n
        idx += [ct, top[i], top[j]]
        idx += [cb, bot[j], bot[i]]
    # Sides: one quad per edge, outward normal (the polygon is counter-clockwise).
    for i in range(n):
        j = (i + 1) % n
        (x0, y0), (x1, y1) = poly[i], poly[j]
        e = np.array([x1 - x0, y1 - y0])
        ln = np.linalg.norm(e)
        if ln < 1e-12:
            continue
        nrm = (e[1] / ln, -e[0] / ln, 0.0)
        a = add((x0, y0, z0), nrm)
        b = add((x1, y1, z0), nrm)
        c = add((x1, y1, z1), nrm)
        d = add((x0, y0, z1), nrm)
        idx += [a, b, c, a, c, d]
    return verts, idx, norms


def place_polygon(poly: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """The footprint rotated by ``yaw`` and moved to (x, y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    r = np.array([[c, -s], [s, c]])
    return poly @ r.T + np.array([x, y])


def _seg_point_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points p (N, 2) to the segments a->b (M, 2): (N, M)."""
    ab = b - a  # (M, 2)
    ap = p[:, None, :] - a[None, :, :]  # (N, M, 2)
    t = np.clip((ap * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1)[None], 1e-18), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=-1)


def point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    """Even-odd test of one point in a polygon."""
    x, y = p
    inside = False
    n = len(poly)
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            xi = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if x < xi:
                inside = not inside
    return inside


def outline_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between the outlines of two placed polygons; 0 when they overlap."""
    if point_in_polygon(a[0], b) or point_in_polygon(b[0], a):
        return 0.0
    a1, b1 = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    d = min(_seg_point_dist(a, b, b1).min(), _seg_point_dist(b, a, a1).min())
    if d > 1e-9 and _segments_cross(a, a1, b, b1):
        return 0.0
    return float(d)


def _segments_cross(a0, a1, b0, b1) -> bool:
    """True when any segment a0->a1 crosses any segment b0->b1."""

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    A0, A1 = a0[:, None], a1[:, None]
    B0, B1 = b0[None], b1[None]
    d1 = orient(A0, A1, B0)
    d2 = orient(A0, A1, B1)
    d3 = orient(B0, B1, A0)
    d4 = orient(B0, B1, A1)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))
