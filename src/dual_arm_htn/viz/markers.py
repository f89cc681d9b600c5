"""Markers as plain data, and the geometry they are drawn with.

A :class:`Marker` holds what ``visualization_msgs/Marker`` needs (namespace, id, type, frame, pose,
scale, colour, points, text) in numpy and tuples, so that the run's picture is built and tested
without ROS; :mod:`dual_arm_htn.ros.markers` converts it. Points are in the marker's own frame (its
pose applied by RViz), as for the message.

The builders draw the puzzle of ``config/puzzle.yaml``: a piece as its footprint extruded by the
piece height (a triangle list, with its top outline as a line strip so that the shape reads at a
glance in RViz's unlit colours), a cavity as its footprint draped over the sphere (outline and
fill), a tool path as a line strip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence, Tuple

import numpy as np

from dual_arm_htn.config import Cavity
from dual_arm_htn.sim.geometry import prism_mesh

#: The fixed frame of every marker that does not ride on a link.
WORLD = "world"
TEXT_RGBA = (1.0, 1.0, 1.0, 1.0)
#: Marker kinds, as visualization_msgs/Marker types.
KINDS = ("triangles", "line_strip", "line_list", "text", "sphere")

Vec3 = Tuple[float, float, float]
Quat = Tuple[float, float, float, float]
RGBA = Tuple[float, float, float, float]


@dataclass(frozen=True, eq=False)
class Marker:
    """One marker.

    :param ns: namespace (one per kind of thing, so that RViz can toggle each).
    :param id: id within the namespace (int32).
    :param kind: one of :data:`KINDS`.
    :param frame: frame of the pose and the points (``world``, or a link such as ``picker_tool``).
    :param position: pose position in ``frame`` (m).
    :param orientation: pose quaternion (x, y, z, w).
    :param scale: line width in x for lines, text height in z for text, size for a sphere (m).
    :param rgba: colour in [0, 1].
    :param points: (N, 3) points in the marker's pose frame (m); triangles come in threes.
    :param text: the text of a ``text`` marker.
    :param frame_locked: RViz re-transforms the marker every frame (it rides on a moving link).
    :param stamp: simulated seconds of the event the marker shows (0: latest TF).
    """

    ns: str
    id: int
    kind: str
    frame: str = WORLD
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Quat = (0.0, 0.0, 0.0, 1.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    rgba: RGBA = (1.0, 1.0, 1.0, 1.0)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    text: str = ""
    frame_locked: bool = False
    stamp: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"marker kind {self.kind!r}; known: {', '.join(KINDS)}")
        if self.text and self.kind != "text":
            # RViz flags the marker (its text is ignored): a display with a warning for nothing.
            raise ValueError(f"marker {self.ns}/{self.id}: only a text marker has a text")


def rgba(rgb: Sequence[float], alpha: float = 1.0) -> RGBA:
    """An RGB triple with an alpha."""
    r, g, b = (float(v) for v in rgb[:3])
    return (r, g, b, float(alpha))


def shade(rgb: Sequence[float], factor: float) -> Tuple[float, float, float]:
    """A darker (factor < 1) or lighter (factor > 1, towards white) version of a colour."""
    f = float(factor)
    out = (v * f if f <= 1.0 else v + (1.0 - v) * (f - 1.0) for v in map(float, rgb[:3]))
    return tuple(min(1.0, max(0.0, v)) for v in out)


# --------------------------------------------------------------------------------------------------
# Pieces
# --------------------------------------------------------------------------------------------------
def prism_triangles(polygon: np.ndarray, height: float) -> np.ndarray:
    """The footprint extruded from z = 0 to ``height`` as a triangle list ((3T, 3) points)."""
    verts, idx, _ = prism_mesh(np.asarray(polygon, dtype=float), 0.0, float(height))
    return np.asarray(verts, dtype=float)[np.asarray(idx, dtype=int)]


def outline(polygon: np.ndarray, z: float) -> np.ndarray:
    """The footprint's closed outline at height ``z`` as a line strip ((N + 1, 3) points)."""
    poly = np.asarray(polygon, dtype=float)
    ring = np.vstack([poly, poly[:1]])
    return np.column_stack([ring, np.full(len(ring), float(z))])


# --------------------------------------------------------------------------------------------------
# Cavities: the footprint draped over the sphere
# --------------------------------------------------------------------------------------------------
def drape(xy: np.ndarray, cavity: Cavity, radius: float, lift: float) -> np.ndarray:
    """Footprint points (cavity frame, (N, 2)) projected radially onto the sphere's surface lifted by
    ``lift``; returned in the cavity frame ((N, 3)), so that an outline or a fill follows the curved
    surface instead of floating on the tangent plane (up to 9 mm off for the largest footprint)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    local = np.column_stack([xy, np.zeros(len(xy))])
    in_sphere = cavity.position + local @ cavity.rotation.T
    on_surface = in_sphere / np.linalg.norm(in_sphere, axis=1, keepdims=True) * (radius + lift)
    return (on_surface - cavity.position) @ cavity.rotation


def fan_triangles(polygon: np.ndarray, subdivisions: int) -> np.ndarray:
    """The footprint as a triangle fan from its centroid (the origin; exact for the puzzle's
    star-shaped footprints), each fan triangle split into ``subdivisions``^2 smaller ones so that a
    draped fill stays on the sphere: (3T, 2) points."""
    poly = np.asarray(polygon, dtype=float)
    k = max(1, int(subdivisions))
    # Barycentric grid over (origin, a, b): point (r, s) lies r/k of the way towards the edge a-b
    # and s/r of the way along it.
    grid = [(r, s) for r in range(k + 1) for s in range(r + 1)]
    cells = []
    for r in range(k):
        for s in range(r + 1):
            cells.append(((r, s), (r + 1, s), (r + 1, s + 1)))
            if s < r:
                cells.append(((r, s), (r + 1, s + 1), (r, s + 1)))
    out = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        at = {(r, s): (r - s) / k * a + s / k * b for r, s in grid}
        out += [at[v] for cell in cells for v in cell]
    return np.asarray(out, dtype=float).reshape(-1, 2)


def cavity_subdivisions(polygon: np.ndarray, radius: float, tolerance: float = 0.0005) -> int:
    """How finely to split a fill so that its chords sink at most ``tolerance`` (m) below the
    surface: a chord of length c on a sphere of radius R sags by about c^2 / (8 R)."""
    reach = float(np.max(np.linalg.norm(np.asarray(polygon, dtype=float), axis=1)))
    chord_max = math.sqrt(8.0 * radius * tolerance)
    return max(1, int(math.ceil(reach / chord_max)))


# --------------------------------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------------------------------
def thin_indices(n: int, most: int) -> np.ndarray:
    """At most ``most`` indices of n points, evenly spread, the first and the last always kept."""
    if n <= most:
        return np.arange(n)
    # Sorted already: dropping repeats needs no np.unique (whose first call imports numpy.ma,
    # tens of milliseconds of the marker thread's CPU).
    idx = np.round(np.linspace(0, n - 1, max(2, most))).astype(int)
    return idx[np.concatenate(([True], np.diff(idx) > 0))]
