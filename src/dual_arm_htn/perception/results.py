"""What perception returns: the blobs of a table view, the view with its belief, and a close
look's result (plain data, no image processing)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

from dual_arm_htn.perception.belief import Belief
from dual_arm_htn.perception.segmentation import PerceptionError
from dual_arm_htn.perception.xor import Match


@dataclass
class BlobObservation:
    """One segmented piece.

    :param id: stable id within a run (nearest-position tracking).
    :param colour: colour name.
    :param position: base centre of the piece in the world (m).
    :param yaw: yaw of the best matching footprint (rad, about world z).
    :param area: face area (m^2).
    :param isolation: distance to the nearest other blob's outline (m); inf when alone.
    :param shapes: the shapes of its colour (the columns of its block).
    :param similarity: its floored similarity over ``shapes``.
    :param matches: the best alignment per shape.
    :param centroid_px: face centroid in the image (u, v).
    :param contour_px: outline of the face in the image (N, 2) for drawing.
    :param depth: depth of the face (m).
    :param merged: the face cannot be one piece (larger than any footprint of its colour, or an
        outline that matches none): likely pieces that touch, which the depth image could not tell
        apart; ``position`` may lie in the gap between them, not on a piece.
    """

    id: int
    colour: str
    position: np.ndarray
    yaw: float
    area: float
    isolation: float
    shapes: Tuple[str, ...]
    similarity: np.ndarray
    matches: Dict[str, Match]
    centroid_px: np.ndarray
    contour_px: np.ndarray
    depth: float
    merged: bool = False

    @property
    def best_shape(self) -> str:
        """The shape with the highest similarity (before Sinkhorn)."""
        return self.shapes[int(np.argmax(self.similarity))]

    def yaw_std_as(self, shape: str) -> float:
        """Standard error (rad) of the yaw as ``shape`` (NaN when not estimated)."""
        m = self.matches.get(shape)
        return float(m.yaw_std) if m is not None else math.nan

    @property
    def yaw_std(self) -> float:
        """Standard error (rad) of ``yaw``, the best shape's (NaN when not estimated)."""
        return self.yaw_std_as(self.best_shape)


@dataclass
class Observation:
    """Result of a table view: blobs and the labelled belief (rows: blob ids as strings)."""

    blobs: List[BlobObservation]
    belief: Belief
    stamp: float = 0.0

    def blob(self, blob_id: int) -> BlobObservation:
        """The blob with this id.

        :raises PerceptionError: unknown id.
        """
        for b in self.blobs:
            if b.id == blob_id:
                return b
        raise PerceptionError(f"unknown blob id {blob_id}; known: {[b.id for b in self.blobs]}")


@dataclass
class ExamineResult:
    """Result of a close look: the held blob's new similarity row and the updated belief.

    :param view_yaw: the close view's yaw of the best shape, as srv/Examine.srv ``yaw`` reports it
        (:func:`~dual_arm_htn.perception.close_view.close_view_yaw`; NaN when unknown).
    """

    blob: BlobObservation
    shapes: Tuple[str, ...]
    similarity: np.ndarray
    belief: Belief
    view_yaw: float = math.nan
