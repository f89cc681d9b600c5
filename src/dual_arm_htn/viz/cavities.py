"""The sphere's cavities as RViz shows them (namespaces ``cavities``, ``cavity_fill``,
``cavity_labels``): each at its pose from config/puzzle.yaml in the sphere's frame, its outline
draped over the sphere, dark while open, filled with its piece's colour once inserted, labelled with
its shape.
"""

from __future__ import annotations

from typing import AbstractSet, Dict, List, Tuple

import numpy as np

from dual_arm_htn.config import Puzzle
from dual_arm_htn.transforms import quat_tuple
from dual_arm_htn.viz import markers as mk
from dual_arm_htn.viz.markers import TEXT_RGBA, Marker

#: The frame the sphere rides in (the catcher's tool frame, the URDF's link name).
SPHERE_FRAME = "catcher_tool"
CAVITY_OPEN_RGBA = (0.08, 0.08, 0.08, 0.9)
#: How far outlines and fills stand off the sphere (m), so that RViz draws them over its surface.
CAVITY_LIFT = 0.0015
CAVITY_LABEL_HEIGHT = 0.022


class CavityMarkers:
    """Every cavity's fill, outline and label, each cavity's made once per state (open, filled) and
    handed back as the same objects afterwards (a converter caches what it made of them)."""

    def __init__(self, puzzle: Puzzle):
        self.puzzle = puzzle
        self._made: Dict[Tuple[str, bool], List[Marker]] = {}
        # shape -> (fill, outline) draped points, shared by the open and the filled markers (a
        # converter writes the same points once).
        self._draped: Dict[str, Tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, inserted: AbstractSet[str]) -> List[Marker]:
        """The markers of every cavity; ``inserted``: the shapes whose piece went in."""
        out: List[Marker] = []
        for i, shape in enumerate(self.puzzle.cavities):
            key = (shape, shape in inserted)
            if key not in self._made:
                self._made[key] = self._cavity(i, shape, key[1])
            out += self._made[key]
        return out

    def _cavity(self, i: int, shape: str, filled: bool) -> List[Marker]:
        puzzle, cav, r = self.puzzle, self.puzzle.cavities[shape], self.puzzle.sphere_radius
        poly = puzzle.shapes[shape].polygon
        rgb = puzzle.rgb(puzzle.shapes[shape].colour)
        pose = dict(
            frame=SPHERE_FRAME,
            position=tuple(float(v) for v in cav.position),
            orientation=quat_tuple(cav.rotation),
            frame_locked=True,
        )
        if shape not in self._draped:
            fill = mk.fan_triangles(poly, mk.cavity_subdivisions(poly, r))
            ring = np.vstack([poly, poly[:1]])
            self._draped[shape] = (
                mk.drape(fill, cav, r, CAVITY_LIFT),
                mk.drape(ring, cav, r, 2 * CAVITY_LIFT),
            )
        fill, ring = self._draped[shape]
        label = cav.position + cav.normal * 0.05
        return [
            Marker(
                "cavity_fill",
                i,
                "triangles",
                points=fill,
                rgba=mk.rgba(rgb) if filled else CAVITY_OPEN_RGBA,
                **pose,
            ),
            Marker(
                "cavities",
                i,
                "line_strip",
                points=ring,
                scale=(0.003, 0.0, 0.0),
                rgba=mk.rgba(mk.shade(rgb, 1.3)),
                **pose,
            ),
            Marker(
                "cavity_labels",
                i,
                "text",
                frame=SPHERE_FRAME,
                position=tuple(float(v) for v in label),
                scale=(0.0, 0.0, CAVITY_LABEL_HEIGHT),
                rgba=TEXT_RGBA,
                text=shape + (" (in)" if filled else ""),
                frame_locked=True,
            ),
        ]
