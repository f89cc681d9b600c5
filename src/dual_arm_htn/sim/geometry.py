"""Small geometry helpers of the simulation: rigid transforms, quaternions (x, y, z, w) and 2-D
footprint polygons (prism meshes, convex parts, outline distances).

Pure numpy; nothing here imports PyBullet or ROS.
"""

from __future__ import annotations

import math
from typing import List, Sequence, Tuple

import numpy as np


# --------------------------------------------------------------------------------------------------
# Rotations and transforms
# --------------------------------------------------------------------------------------------------
def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    if n < 1e-12:
        raise ValueError("zero quaternion")
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a 3x3 rotation matrix (w >= 0)."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion of a rotation by ``yaw`` about world z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def transform(position: Sequence[float], quat: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from a position and a quaternion (x, y, z, w)."""
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix(quat)
    t[:3, 3] = position
    return t


def pose_of(t: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(position, quaternion) of a 4x4 transform."""
    return t[:3, 3].copy(), matrix_to_quat(t[:3, :3])


def angle_between(a: Sequence[float], b: Sequence[float]) -> float:
    """Angle between two vectors (rad)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(math.acos(max(-1.0, min(1.0, c))))


def wrap_symmetric(angle: float, symmetry: int) -> float:
    """Distance of ``angle`` to the nearest multiple of the symmetry period 2*pi/symmetry (rad).

    :param symmetry: order of rotational symmetry; 0 means any rotation (always 0), 1 means 2*pi.
    """
    if symmetry == 0:
        return 0.0
    period = 2 * math.pi / max(1, symmetry)
    a = math.fmod(angle, period)
    if a < 0:
        a += period
    return min(a, period - a)


# --------------------------------------------------------------------------------------------------
# Footprints
# --------------------------------------------------------------------------------------------------
def is_convex(poly: np.ndarray) -> bool:
    """True when a counter-clockwise polygon is convex."""
    d = np.roll(poly, -1, axis=0) - poly
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    return bool(np.all(cross >= -1e-12))


def convex_parts(poly: np.ndarray) -> List[np.ndarray]:
    """Convex pieces covering a footprint: the polygon itself when convex, else the fan of triangles
    from the centroid (the origin).

    The puzzle's non-convex footprints (cross, octagram) are star-shaped about their centroid, so the
    fan is an exact decomposition; the collision shape is then their union, not the convex hull,
    which would fill the cross's corners and change how pieces touch.
    """
    if is_convex(poly):
        return [poly]
    parts = []
    for i in range(len(poly)):
        tri = np.array([[0.0, 0.0], poly[i], poly[(i + 1) % len(poly)]])
        parts.append(tri)
    return parts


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
