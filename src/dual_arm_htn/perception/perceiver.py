"""The perception pipeline without ROS: colour segmentation of the ceiling Kinect's RGB-D image, one
blob per visible piece placed in the world frame, XOR similarity against the footprints of its colour,
the similarity matrix S and its Sinkhorn scaling P (paper §IV); and the close look at a held piece.

Typical use::

    perceiver = Perceiver(load_params(), load_puzzle(), load_world())
    obs = perceiver.observe(rgb, depth, camera)          # table view
    res = perceiver.examine(rgb, depth, camera, blob_id)  # piece held at the close-look pose
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import Puzzle, load_puzzle, load_world
from dual_arm_htn.perception.belief import Belief, floor_in_colour
from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.close_view import close_view_yaw
from dual_arm_htn.perception.orientation import fit_yaw
from dual_arm_htn.perception.params import PerceptionParams, load_params
from dual_arm_htn.perception.results import BlobObservation, ExamineResult, Observation
from dual_arm_htn.perception.segmentation import Component, PerceptionError, Segmenter
from dual_arm_htn.perception.split import looks_merged, split_by_depth
from dual_arm_htn.perception.tracker import BlobTracker
from dual_arm_htn.perception.xor import Match, best_alignment, symmetry_period


class Perceiver:
    """The perception library: stateless image processing plus the blob tracker and the last
    observation (needed by :meth:`examine`).

    :param params: checked parameters.
    :param puzzle: the puzzle (footprints, colours).
    :param world: config/world.yaml (table top, close-look point).
    """

    def __init__(
        self,
        params: PerceptionParams,
        puzzle: Optional[Puzzle] = None,
        world: Optional[dict] = None,
    ):
        self.params = params
        self.puzzle = puzzle or load_puzzle()
        self.world = world or load_world()
        self.table_z = float(self.world["table"]["top_z"])
        self.close_look_point = np.asarray(self.world["close_look"]["position"], dtype=float)
        self.height = self.puzzle.height
        self.segmenter = Segmenter(params)
        self.tracker = BlobTracker(params.track_gate)
        self.last: Optional[Observation] = None
        #: id -> the blob's last sighting on the table in this run (a held piece is out of view).
        self.seen: Dict[int, BlobObservation] = {}
        self._area_limits = {}
        self._largest = {}  # colour -> its largest footprint's area (m^2)
        for colour in self.puzzle.colours:
            areas = [self.puzzle.shapes[s].area for s in self.puzzle.shapes_of(colour)]
            self._area_limits[colour] = (
                params.min_area_ratio * min(areas),
                params.max_area_ratio * max(areas),
            )
            self._largest[colour] = max(areas)

    def _match(
        self, comp: Component, camera: Camera, shapes: Sequence[str], mirror: Tuple[bool, ...]
    ) -> Dict[str, Match]:
        a = camera.plane_to_image(comp.depth)
        return {
            s: best_alignment(
                comp.face,
                comp.origin,
                comp.centroid,
                self.puzzle.shapes[s].polygon,
                self.puzzle.shapes[s].symmetry,
                a,
                mirror,
                self.params.coarse_step_deg,
                self.params.fine_step_deg,
                self.segmenter.total_blur_px,
                comp.threshold,
            )
            for s in shapes
        }

    def _refine_yaws(
        self, comp: Component, camera: Camera, matches: Dict[str, Match]
    ) -> Dict[str, Match]:
        """Each match's yaw refitted on the sharp depth face (perception/orientation.py), with
        its standard error; without a depth face the XOR yaw stays, its std that of a yaw known
        only to lie in the period (std of the uniform law: no information claimed)."""
        out = {}
        face = comp.depth_face
        usable = face is not None and np.count_nonzero(face) >= 3
        if usable:
            top = camera.backproject(comp.centroid, comp.depth)[0]
            low = top - np.array([0.0, 0.0, self.params.side_depth_tol])
            wall = camera.project(low)[0] - camera.project(top)[0]
            a = camera.plane_to_image(comp.depth)
        for s, m in matches.items():
            shape = self.puzzle.shapes[s]
            if shape.symmetry == 0:
                out[s] = replace(m, yaw_std=0.0)
            elif usable:
                fit = fit_yaw(
                    face,
                    shape.polygon,
                    shape.symmetry,
                    a,
                    wall,
                    self.params.yaw_coarse_step_deg,
                    self.params.yaw_fine_step_deg,
                    self.params.yaw_misfit_scale,
                    self.params.yaw_std_scale,
                )
                out[s] = replace(m, yaw=fit.yaw, yaw_std=fit.std)
            else:
                out[s] = replace(m, yaw_std=symmetry_period(shape.symmetry) / math.sqrt(12.0))
        return out

    def similarity_row(
        self, matches: Dict[str, Match], shapes: Sequence[str], size_px: Optional[float] = None
    ) -> np.ndarray:
        """S entries from the XOR scores x, a likelihood of the footprint given the blob:
        exp(-max(0, x_ref - x) / T), floored so that the colour block stays positive (raw scores
        when the temperature is 0).

        x_ref (similarity_reference_score) is what a correct match scores on a real image (pixels,
        blur and noise keep it below 1): scores above it are no better evidence, so a correct match
        gets S near 1 at any distance. The temperature scales with the blob's size: the overlap lost
        to outline noise of about a pixel is about perimeter / area, i.e. inversely proportional
        to the blob's diameter, so T = similarity_temperature * similarity_reference_px / size_px. A
        5-point difference then means little from the ceiling (~20 px) and a lot at the close look
        (~65 px), which is what the two views can tell.

        :param size_px: the blob's equivalent diameter in pixels (None: the reference size).
        """
        score = np.array([matches[s].score for s in shapes])
        t = self.params.similarity_temperature
        if t > 0:
            if size_px is not None and size_px > 0:
                t = (
                    t
                    * (self.params.similarity_reference_px / float(size_px))
                    ** self.params.similarity_size_exponent
                )
            deficit = np.maximum(0.0, self.params.similarity_reference_score - score)
            sim = np.exp(-deficit / t)
        else:
            sim = score
        return floor_in_colour(sim, [True] * len(shapes), self.params.similarity_floor)

    # ---------------------------------------------------------------- table view
    def _table_roi(self, camera: Camera) -> Tuple[int, int, int, int]:
        """Bounding box of the table top's image (pieces lie on it), with a few pixels' margin."""
        (cx, cy), (sx, sy) = self.world["table"]["center"], self.world["table"]["size"]
        z = self.table_z + self.params.table_face_max_dz
        corners = np.array(
            [
                [cx + a * sx / 2, cy + b * sy / 2, zz]
                for a in (-1, 1)
                for b in (-1, 1)
                for zz in (self.table_z, z)
            ]
        )
        uv = camera.project(corners)
        return (
            int(uv[:, 0].min()) - 4,
            int(uv[:, 1].min()) - 4,
            int(uv[:, 0].max()) + 5,
            int(uv[:, 1].max()) + 5,
        )

    def observe(
        self, rgb: np.ndarray, depth: np.ndarray, camera: Camera, stamp: float = 0.0
    ) -> Observation:
        """Segment the table view: blobs (world position, yaw, area, isolation, similarity) and the
        belief over every shape of the colours seen.

        :param rgb: HxWx3 uint8 image.
        :param depth: HxW float depth along the optical axis (m).
        :param camera: intrinsics and pose.
        :param stamp: image time; a stamp earlier than the last one means a new run (ids restart).
        :raises PerceptionError: bad image.
        :raises ScalingError: S cannot be scaled (should not happen: in-colour entries are floored).
        """
        if self.last is not None and stamp < self.last.stamp:
            self.reset()
        depth = np.asarray(depth, dtype=np.float32)
        comps = []
        for whole in self.segmenter.components(rgb, depth, camera, self._table_roi(camera)):
            lo, hi = self._area_limits[whole.colour]
            # Same-colour pieces a few mm apart are one colour component (the colour is blurred)
            # but separate faces in the sharp depth image: one component per face.
            for comp in split_by_depth(whole, lo / camera.pixel_area(whole.depth)):
                top = camera.backproject(comp.centroid, comp.depth)[0]
                dz = top[2] - self.table_z
                if not self.params.table_face_min_dz <= dz <= self.params.table_face_max_dz:
                    continue
                area = comp.n_pixels * camera.pixel_area(comp.depth)
                if not lo <= area <= hi:
                    continue
                base = top - np.array([0.0, 0.0, self.height])
                comps.append((comp, base, area))
        ids = self.tracker.assign([c.colour for c, _, _ in comps], [b for _, b, _ in comps])
        # Outlines in the world (on the face plane) for the isolation distances.
        outlines = []
        for comp, _, _ in comps:
            px = Segmenter.contour(comp)
            outlines.append((px, camera.backproject(px, comp.depth)[:, :2]))
        blobs = []
        for k, ((comp, base, area), bid) in enumerate(zip(comps, ids)):
            shapes = self.puzzle.shapes_of(comp.colour)
            matches = self._refine_yaws(comp, camera, self._match(comp, camera, shapes, (False,)))
            sim = self.similarity_row(matches, shapes, Segmenter.size_px(comp))
            best = shapes[int(np.argmax(sim))]
            iso = self._isolation(k, outlines, [c.centroid for c, _, _ in comps], camera)
            blobs.append(
                BlobObservation(
                    bid,
                    comp.colour,
                    base,
                    matches[best].yaw,
                    area,
                    iso,
                    tuple(shapes),
                    sim,
                    matches,
                    comp.centroid,
                    outlines[k][0],
                    comp.depth,
                    looks_merged(
                        area,
                        self._largest[comp.colour],
                        max(m.score for m in matches.values()),
                        self.params.merged_area_ratio,
                        self.params.merged_min_score,
                    ),
                )
            )
        blobs.sort(key=lambda b: b.id)
        colours_seen = {b.colour for b in blobs}
        cols = [s for s in self.puzzle.shape_names if self.puzzle.shapes[s].colour in colours_seen]
        S = np.zeros((len(blobs), len(cols)))
        for i, b in enumerate(blobs):
            for s, v in zip(b.shapes, b.similarity):
                S[i, cols.index(s)] = v
        belief = Belief.from_similarity(
            [str(b.id) for b in blobs],
            cols,
            S,
            self.params.sinkhorn_tol,
            self.params.sinkhorn_max_iter,
        )
        self.last = Observation(blobs, belief, stamp)
        self.seen.update((b.id, b) for b in blobs)
        return self.last

    @staticmethod
    def _isolation(k: int, outlines, centroids, camera: Camera, nearest: int = 3) -> float:
        """Distance (m) from blob k's outline to the nearest other outline; only the few blobs with
        the nearest centroids can hold the minimum for pieces of similar size, so only they are
        compared point to point."""
        if len(outlines) < 2:
            return math.inf
        c = np.asarray(centroids)
        order = np.argsort(np.sum((c - c[k]) ** 2, axis=1))[1 : nearest + 1]
        a = outlines[k][1]
        best = math.inf
        for j in order:
            b = outlines[j][1]
            d2 = (a[:, None, 0] - b[None, :, 0]) ** 2 + (a[:, None, 1] - b[None, :, 1]) ** 2
            best = min(best, float(d2.min()))
        return math.sqrt(best)

    # ---------------------------------------------------------------- close look
    def close_look_similarity(
        self, rgb: np.ndarray, depth: np.ndarray, camera: Camera, colour: str
    ) -> Tuple[Tuple[str, ...], np.ndarray, Component, Dict[str, Match]]:
        """Similarity row of the piece held at the close-look pose, over its colour's shapes.

        The held piece is the largest blob of ``colour`` near the image of the close-look point; its
        base face is seen, so the mirrored footprints are compared (and the direct ones: the match
        may take either).

        :raises PerceptionError: no such blob (nothing held, or a piece of another colour).
        """
        if colour not in self.puzzle.colours:
            raise PerceptionError(f"unknown colour {colour!r}")
        depth = np.asarray(depth, dtype=np.float32)
        target_px = camera.project(self.close_look_point)[0]
        lo, _ = self._area_limits[colour]
        # Look only within close_look_radius (+ the largest piece) of the point, at the close range.
        d_near = float(camera.depth_of(self.close_look_point)[0]) - 0.1
        r_px = (self.params.close_look_radius + 0.06) * camera.K[0, 0] / max(d_near, 0.05)
        roi = (
            target_px[0] - r_px,
            target_px[1] - r_px,
            target_px[0] + r_px + 1,
            target_px[1] + r_px + 1,
        )
        best = None
        for comp in self.segmenter.components(rgb, depth, camera, roi):
            if comp.colour != colour:
                continue
            dist = np.linalg.norm(comp.centroid - target_px) * comp.depth / camera.K[0, 0]
            area = comp.n_pixels * camera.pixel_area(comp.depth)
            if dist > self.params.close_look_radius or area < lo:
                continue
            # Held pieces are far nearer the camera than the table: demand the face to be above it.
            top = camera.backproject(comp.centroid, comp.depth)[0]
            if top[2] < self.table_z + 2 * self.params.table_face_max_dz:
                continue
            if best is None or comp.n_pixels > best.n_pixels:
                best = comp
        if best is None:
            raise PerceptionError(
                f"no {colour} piece at the close-look pose: nothing held, or a piece of another "
                "colour"
            )
        shapes = self.puzzle.shapes_of(colour)
        matches = self._match(best, camera, shapes, (True, False))
        sim = self.similarity_row(matches, shapes, Segmenter.size_px(best))
        return tuple(shapes), sim, best, matches

    def examine(
        self, rgb: np.ndarray, depth: np.ndarray, camera: Camera, blob_id: int
    ) -> ExamineResult:
        """Close look at ``blob_id``, held at the close-look pose: its new similarity row, and the
        last belief with that row replaced and rescaled.

        The blob is the one of that id in the last observation or, when that view did not see it
        (it was already held), its last sighting in this run; its row (and its colour's columns,
        when no other piece of its colour was on the table) is then added to the belief.

        :raises PerceptionError: no observation yet, an id never seen, or nothing held.
        """
        if self.last is None:
            raise PerceptionError("examine needs an observation of the table first (observe)")
        blob = self._sighting(int(blob_id))
        shapes, sim, comp, matches = self.close_look_similarity(rgb, depth, camera, blob.colour)
        new_belief = self._with_row(self.last.belief, str(blob.id), dict(zip(shapes, sim)))
        row = {s: v for s, v in zip(shapes, sim) if s in new_belief.cols}
        shown = tuple(s for s in shapes if s in new_belief.cols)
        held = BlobObservation(
            blob.id,
            blob.colour,
            blob.position,
            0.0,
            comp.n_pixels * camera.pixel_area(comp.depth),
            blob.isolation,
            shown,
            np.array([row[s] for s in shown]),
            matches,
            comp.centroid,
            Segmenter.contour(comp),
            comp.depth,
        )
        best = shown[int(np.argmax(held.similarity))]
        held.yaw = matches[best].yaw
        self.last = Observation(self.last.blobs, new_belief, self.last.stamp)
        out = ExamineResult(held, shown, held.similarity, new_belief)
        out.view_yaw = close_view_yaw(out, self.puzzle)
        return out

    def restore(self, blobs: Sequence[Tuple[int, str, Sequence[float], float]]) -> None:
        """Take back the tracks of a run this perceiver did not see (its node was restarted): each
        blob's (id, colour, base position in the world (m), isolation (m)) as the last sighting on
        the table. The next views give blobs near one its id; :meth:`examine` finds a held one.

        :raises PerceptionError: an unknown colour, a position not finite or an id given twice
            (nothing is changed).
        """
        restored = {}
        for bid, colour, position, isolation in blobs:
            shapes = tuple(self.puzzle.shapes_of(colour)) if colour in self.puzzle.colours else ()
            if not shapes:
                raise PerceptionError(f"restore: unknown colour {colour[:40]!r} of blob {bid}")
            if int(bid) in restored:
                raise PerceptionError(f"restore: blob {bid} given twice")
            pos = np.asarray(position, dtype=float)
            if pos.shape != (3,) or not np.all(np.isfinite(pos)):
                raise PerceptionError(f"restore: blob {bid}: position {position} is not a point")
            flat = np.full(len(shapes), 1.0 / len(shapes))
            restored[int(bid)] = BlobObservation(
                int(bid),
                colour,
                pos,
                0.0,
                0.0,
                float(isolation),
                shapes,
                flat,
                {},
                np.zeros(2),
                np.zeros((0, 2)),
                0.0,
            )
        self.reset()
        self.last = None
        for bid, b in restored.items():
            self.tracker.tracks[bid] = (b.colour, b.position)
        self.seen.update(restored)

    def reset(self) -> None:
        """Forget the run: blob ids restart, no blob was seen (a new run: a reset world)."""
        self.tracker.reset()
        self.seen.clear()

    def _sighting(self, blob_id: int) -> BlobObservation:
        """The blob of the last observation with this id, else its last sighting in this run.

        :raises PerceptionError: an id never seen.
        """
        for b in self.last.blobs:
            if b.id == blob_id:
                return b
        if blob_id in self.seen:
            return self.seen[blob_id]
        return self.last.blob(blob_id)  # raises, naming the known ids

    def _with_row(self, belief: Belief, row: str, similarity: Dict[str, float]) -> Belief:
        """``belief`` with ``row``'s S replaced by ``similarity`` (added, with any missing column of
        its shapes, when the belief has no such row), rescaled."""
        if row in belief.rows:
            return belief.with_row(row, similarity)
        cols = [c for c in self.puzzle.shape_names if c in belief.cols or c in similarity]
        rows = list(belief.rows) + [row]
        S = np.zeros((len(rows), len(cols)))
        keep = [cols.index(c) for c in belief.cols]
        S[: len(belief.rows), keep] = belief.S
        S[-1] = [similarity.get(c, 0.0) for c in cols]
        return Belief.from_similarity(
            rows, cols, S, self.params.sinkhorn_tol, self.params.sinkhorn_max_iter
        )


#: The perceiver's API: its results and errors, and the parameters it is built from.
__all__ = [
    "Perceiver",
    "BlobObservation",
    "Observation",
    "ExamineResult",
    "PerceptionError",
    "PerceptionParams",
    "load_params",
]
