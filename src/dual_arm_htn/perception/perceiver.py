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
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import yaml

from dual_arm_htn.config import CONFIG_DIR, ConfigError, Puzzle, load_puzzle, load_world
from dual_arm_htn.perception.belief import Belief, floor_in_colour
from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.xor import Match, best_alignment


class PerceptionError(RuntimeError):
    """The image cannot answer the request (no such blob, nothing held at close-look, bad image)."""


@dataclass(frozen=True)
class PerceptionParams:
    """Checked parameters of config/perception.yaml (see the comments there for meanings/units)."""

    hsv_ranges: Dict[str, Tuple[Tuple[Tuple[int, int, int], Tuple[int, int, int]], ...]]
    open_kernel_px: int
    min_area_ratio: float
    max_area_ratio: float
    table_face_min_dz: float
    table_face_max_dz: float
    side_depth_tol: float
    coarse_step_deg: float
    fine_step_deg: float
    template_blur_px: float
    denoise_blur_px: float
    default_coverage_threshold: float
    similarity_floor: float
    similarity_temperature: float
    similarity_reference_px: float
    similarity_reference_score: float
    similarity_size_exponent: float
    sinkhorn_tol: float
    sinkhorn_max_iter: int
    track_gate: float
    close_look_radius: float
    image_timeout: float
    tf_timeout: float
    use_tf: bool

    @classmethod
    def from_dict(cls, d: dict, puzzle: Optional[Puzzle] = None) -> "PerceptionParams":
        """Check and convert a parameter dict (the YAML file or the node's private params).

        :raises ConfigError: naming the missing or invalid parameter.
        """
        puzzle = puzzle or load_puzzle()
        values = {}
        for f in cls.__dataclass_fields__.values():
            if f.name not in d:
                raise ConfigError(f"perception parameter {f.name!r} is missing")
            values[f.name] = d[f.name]
        ranges = {}
        raw = values["hsv_ranges"]
        if not isinstance(raw, dict):
            raise ConfigError("perception parameter 'hsv_ranges' must map colour -> list of boxes")
        for colour in puzzle.colours:
            if colour not in raw:
                raise ConfigError(f"perception parameter 'hsv_ranges' lacks colour {colour!r}")
            boxes = []
            for box in raw[colour]:
                try:
                    lo, hi = (tuple(int(v) for v in b) for b in box)
                except (TypeError, ValueError):
                    raise ConfigError(
                        f"hsv_ranges.{colour}: box {box!r} is not [[h,s,v],[h,s,v]]"
                    ) from None
                if len(lo) != 3 or len(hi) != 3 or any(a > b for a, b in zip(lo, hi)):
                    raise ConfigError(f"hsv_ranges.{colour}: box {box!r} needs 3 values, lo <= hi")
                if not (0 <= lo[0] and hi[0] <= 180 and 0 <= min(lo[1:]) and max(hi[1:]) <= 255):
                    raise ConfigError(
                        f"hsv_ranges.{colour}: box {box!r} outside H 0-180, S/V 0-255"
                    )
                boxes.append((lo, hi))
            if not boxes:
                raise ConfigError(f"hsv_ranges.{colour}: needs at least one box")
            ranges[colour] = tuple(boxes)
        values["hsv_ranges"] = ranges
        try:
            for k in ("open_kernel_px", "sinkhorn_max_iter"):
                values[k] = int(values[k])
            values["use_tf"] = bool(values["use_tf"])
            for k in cls.__dataclass_fields__:
                if k not in ("hsv_ranges", "open_kernel_px", "sinkhorn_max_iter", "use_tf"):
                    values[k] = float(values[k])
        except (TypeError, ValueError) as e:
            raise ConfigError(f"perception parameter has a wrong type: {e}") from None
        positive = (
            "min_area_ratio",
            "max_area_ratio",
            "side_depth_tol",
            "coarse_step_deg",
            "fine_step_deg",
            "sinkhorn_tol",
            "track_gate",
            "close_look_radius",
            "image_timeout",
            "tf_timeout",
            "sinkhorn_max_iter",
        )
        for k in positive:
            if not values[k] > 0:
                raise ConfigError(f"perception parameter {k!r} must be > 0, got {values[k]}")
        if values["denoise_blur_px"] < 0:
            raise ConfigError("perception parameter 'denoise_blur_px' must be >= 0")
        if values["template_blur_px"] < 0:
            raise ConfigError("perception parameter 'template_blur_px' must be >= 0")
        if not 0 < values["default_coverage_threshold"] < 1:
            raise ConfigError("perception parameter 'default_coverage_threshold' must be in (0, 1)")
        if not values["similarity_reference_px"] > 0:
            raise ConfigError("perception parameter 'similarity_reference_px' must be > 0")
        if not 0 < values["similarity_reference_score"] <= 1:
            raise ConfigError("perception parameter 'similarity_reference_score' must be in (0, 1]")
        if not 0 <= values["similarity_size_exponent"] <= 3:
            raise ConfigError("perception parameter 'similarity_size_exponent' must be in [0, 3]")
        if values["similarity_temperature"] < 0:
            raise ConfigError("perception parameter 'similarity_temperature' must be >= 0")
        if not 0 < values["similarity_floor"] < 1:
            raise ConfigError("perception parameter 'similarity_floor' must be in (0, 1)")
        if values["open_kernel_px"] < 0:
            raise ConfigError("perception parameter 'open_kernel_px' must be >= 0")
        if values["table_face_min_dz"] >= values["table_face_max_dz"]:
            raise ConfigError("need table_face_min_dz < table_face_max_dz")
        if values["min_area_ratio"] >= values["max_area_ratio"]:
            raise ConfigError("need min_area_ratio < max_area_ratio")
        return cls(**values)


def load_params(path: Optional[Path] = None, puzzle: Optional[Puzzle] = None) -> PerceptionParams:
    """Load and check config/perception.yaml (or another file)."""
    path = Path(path) if path else CONFIG_DIR / "perception.yaml"
    with open(path) as f:
        return PerceptionParams.from_dict(yaml.safe_load(f), puzzle)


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

    @property
    def best_shape(self) -> str:
        """The shape with the highest similarity (before Sinkhorn)."""
        return self.shapes[int(np.argmax(self.similarity))]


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
    """Result of a close look: the held blob's new similarity row and the updated belief."""

    blob: BlobObservation
    shapes: Tuple[str, ...]
    similarity: np.ndarray
    belief: Belief


@dataclass
class _Component:
    colour: str
    face: np.ndarray  # bool crop
    origin: Tuple[int, int]  # (u0, v0) of the crop
    centroid: np.ndarray  # (u, v)
    depth: float
    n_pixels: int
    threshold: float = 0.5  # coverage fraction at which the camera's blurred colour enters the mask


class BlobTracker:
    """Keeps blob ids stable between observations of one run: each new blob takes the id of the
    nearest previous blob of its colour within ``gate`` (closest pairs first); others get new ids.
    """

    def __init__(self, gate: float):
        self.gate = gate
        self.tracks: Dict[int, Tuple[str, np.ndarray]] = {}
        self._next = 0

    def reset(self) -> None:
        """Forget every track (a new run)."""
        self.tracks.clear()
        self._next = 0

    def assign(self, colours: Sequence[str], positions: Sequence[np.ndarray]) -> List[int]:
        """Ids for the blobs of one observation; updates the tracks."""
        pairs = []
        for i, (c, p) in enumerate(zip(colours, positions)):
            for tid, (tc, tp) in self.tracks.items():
                if tc == c:
                    d = float(np.linalg.norm(np.asarray(p)[:2] - tp[:2]))
                    if d <= self.gate:
                        pairs.append((d, i, tid))
        pairs.sort()
        ids: List[Optional[int]] = [None] * len(colours)
        used = set()
        for _d, i, tid in pairs:
            if ids[i] is None and tid not in used:
                ids[i] = tid
                used.add(tid)
        for i in range(len(ids)):
            if ids[i] is None:
                while self._next in self.tracks:
                    self._next += 1
                ids[i] = self._next
                self._next += 1
        for i, tid in enumerate(ids):
            self.tracks[tid] = (colours[i], np.asarray(positions[i], dtype=float))
        return ids  # type: ignore[return-value]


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
        self.tracker = BlobTracker(params.track_gate)
        self.last: Optional[Observation] = None
        self._area_limits = {}
        for colour in self.puzzle.colours:
            areas = [self.puzzle.shapes[s].area for s in self.puzzle.shapes_of(colour)]
            self._area_limits[colour] = (
                params.min_area_ratio * min(areas),
                params.max_area_ratio * max(areas),
            )

    # ---------------------------------------------------------------- segmentation
    def colour_masks(self, rgb: np.ndarray) -> Dict[str, np.ndarray]:
        """One uint8 mask (0/255) per colour from the HSV boxes."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise PerceptionError(f"expected an HxWx3 uint8 RGB image, got {rgb.shape} {rgb.dtype}")
        rgb = np.ascontiguousarray(rgb)
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        masks = {}
        k = self.params.open_kernel_px
        kernel = np.ones((k, k), np.uint8) if k > 1 else None
        for colour, boxes in self.params.hsv_ranges.items():
            m = None
            for lo, hi in boxes:
                part = cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
                m = part if m is None else cv2.bitwise_or(m, part)
            if kernel is not None:
                m = cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel)
            masks[colour] = m
        return masks

    def _components(
        self,
        rgb: np.ndarray,
        depth: np.ndarray,
        camera: Camera,
        roi: Optional[Tuple[int, int, int, int]] = None,
        min_pixels: int = 12,
    ) -> List[_Component]:
        """Connected components of every colour mask, with their face mask and depth.

        :param roi: (u0, v0, u1, v1) part of the image to look at (default: all of it).
        """
        if depth.shape != rgb.shape[:2]:
            raise PerceptionError(f"depth {depth.shape} and rgb {rgb.shape[:2]} sizes differ")
        H, W = depth.shape
        ru0, rv0, ru1, rv1 = roi if roi is not None else (0, 0, W, H)
        ru0, rv0 = max(0, int(ru0)), max(0, int(rv0))
        ru1, rv1 = min(W, int(ru1)), min(H, int(rv1))
        if ru1 - ru0 < 2 or rv1 - rv0 < 2:
            return []
        rgb = rgb[rv0:rv1, ru0:ru1]
        depth = depth[rv0:rv1, ru0:ru1]
        rgb = self.denoise(rgb)
        out = []
        for colour, mask in self.colour_masks(rgb).items():
            n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            for lab in range(1, n):
                x, y, w, h, area = stats[lab]
                if area < min_pixels:
                    continue
                # A margin so that a footprint slightly larger than the blob is not clipped.
                m = max(3, int(0.3 * max(w, h)))
                u0, v0 = max(0, x - m), max(0, y - m)
                u1, v1 = min(mask.shape[1], x + w + m), min(mask.shape[0], y + h + m)
                comp = labels[v0:v1, u0:u1] == lab
                d = depth[v0:v1, u0:u1]
                valid = comp & np.isfinite(d) & (d > 0)
                if np.count_nonzero(valid) < min_pixels:
                    continue
                d_face = float(np.median(d[valid]))
                # The face is the nearest surface; the side walls seen in perspective are deeper.
                face = valid & (d <= d_face + self.params.side_depth_tol)
                vs, us = np.nonzero(face)
                if len(us) < min_pixels:
                    continue
                d_face = float(np.median(d[face]))
                centroid = np.array([us.mean() + u0, vs.mean() + v0])
                th = self._coverage_threshold(depth, labels == lab, (x, y, w, h), d_face)
                centroid += (ru0, rv0)
                origin = (u0 + ru0, v0 + rv0)
                out.append(_Component(colour, face, origin, centroid, d_face, len(us), th))
        return out

    def denoise(self, rgb: np.ndarray) -> np.ndarray:
        """The colour image smoothed by denoise_blur_px before segmentation: the pixel noise would
        otherwise make a blob's outline ragged by a pixel or so, a large part of a 20-pixel blob."""
        s = self.params.denoise_blur_px
        if s <= 0:
            return rgb
        return cv2.GaussianBlur(np.ascontiguousarray(rgb), (0, 0), s)

    @property
    def total_blur_px(self) -> float:
        """Blur of the image the masks are taken from: the camera's and the denoising's."""
        return math.hypot(self.params.template_blur_px, self.params.denoise_blur_px)

    def _coverage_threshold(
        self, depth: np.ndarray, colour_mask: np.ndarray, box, d_face: float
    ) -> float:
        """The fraction of a pixel's area that the piece must cover for the camera's (blurred)
        colour there to enter the colour mask, estimated from the image itself.

        A blurred edge pixel is a mix of the piece's colour and the background's, and the HSV boxes
        accept it from some coverage on, which depends on the colours (red and yellow on the brown
        table enter early, green and blue late) and on the light. The depth image is not blurred: its
        pixels at the face's depth are the face itself, sharp. Blurring that face mask by the image's
        blur gives each pixel's coverage; the threshold is the coverage level at which as many face
        pixels are on as the colour mask has on the face.
        """
        default = self.params.default_coverage_threshold
        blur = self.total_blur_px
        if blur <= 0:
            return default
        x, y, w, h = box
        reach = int(math.ceil(3.0 * blur))
        H, W = depth.shape
        u0, v0 = max(0, x - reach), max(0, y - reach)
        u1, v1 = min(W, x + w + reach), min(H, y + h + reach)
        d = depth[v0:v1, u0:u1]
        near = (np.abs(d - d_face) <= self.params.side_depth_tol).astype(np.uint8)
        on = colour_mask[v0:v1, u0:u1] & (near > 0)
        k = int(np.count_nonzero(on))
        if k == 0:
            return default
        # Only the depth region connected to the blob (not a neighbouring piece of the same height).
        n, lab = cv2.connectedComponents(near, connectivity=8)
        ids = np.unique(lab[on])
        face = np.isin(lab, ids[ids > 0])
        cover = cv2.GaussianBlur(
            face.astype(np.float32), (0, 0), blur, borderType=cv2.BORDER_CONSTANT
        )
        vals = np.sort(cover[face])
        if k >= vals.size:
            return float(min(max(vals[0] - 1e-3, 0.05), 0.95))
        return float(min(max(0.5 * (vals[-k] + vals[-k - 1]), 0.05), 0.95))

    def _match(
        self, comp: _Component, camera: Camera, shapes: Sequence[str], mirror: Tuple[bool, ...]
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
                self.total_blur_px,
                comp.threshold,
            )
            for s in shapes
        }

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

    @staticmethod
    def size_px(comp: "_Component") -> float:
        """Equivalent diameter (px) of a component's face: that of the disc of its area."""
        return math.sqrt(4.0 * comp.n_pixels / math.pi)

    @staticmethod
    def _contour(comp: _Component) -> np.ndarray:
        cs, _ = cv2.findContours(
            comp.face.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
        )
        c = max(cs, key=len).reshape(-1, 2).astype(float)
        return c + np.asarray(comp.origin, dtype=float)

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
            self.tracker.reset()
        depth = np.asarray(depth, dtype=np.float32)
        comps = []
        for comp in self._components(rgb, depth, camera, self._table_roi(camera)):
            top = camera.backproject(comp.centroid, comp.depth)[0]
            dz = top[2] - self.table_z
            if not self.params.table_face_min_dz <= dz <= self.params.table_face_max_dz:
                continue
            area = comp.n_pixels * camera.pixel_area(comp.depth)
            lo, hi = self._area_limits[comp.colour]
            if not lo <= area <= hi:
                continue
            base = top - np.array([0.0, 0.0, self.height])
            comps.append((comp, base, area))
        ids = self.tracker.assign([c.colour for c, _, _ in comps], [b for _, b, _ in comps])
        # Outlines in the world (on the face plane) for the isolation distances.
        outlines = []
        for comp, _, _ in comps:
            px = self._contour(comp)
            outlines.append((px, camera.backproject(px, comp.depth)[:, :2]))
        blobs = []
        for k, ((comp, base, area), bid) in enumerate(zip(comps, ids)):
            shapes = self.puzzle.shapes_of(comp.colour)
            matches = self._match(comp, camera, shapes, (False,))
            sim = self.similarity_row(matches, shapes, self.size_px(comp))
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
    ) -> Tuple[Tuple[str, ...], np.ndarray, _Component, Dict[str, Match]]:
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
        for comp in self._components(rgb, depth, camera, roi):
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
        sim = self.similarity_row(matches, shapes, self.size_px(best))
        return tuple(shapes), sim, best, matches

    def examine(
        self, rgb: np.ndarray, depth: np.ndarray, camera: Camera, blob_id: int
    ) -> ExamineResult:
        """Close look at ``blob_id`` (of the last observation), held at the close-look pose: its new
        similarity row, and the last belief with that row replaced and rescaled.

        :raises PerceptionError: no observation yet, unknown blob, or nothing held.
        """
        if self.last is None:
            raise PerceptionError("examine needs an observation of the table first (observe)")
        blob = self.last.blob(int(blob_id))
        shapes, sim, comp, matches = self.close_look_similarity(rgb, depth, camera, blob.colour)
        belief = self.last.belief
        row = {s: v for s, v in zip(shapes, sim) if s in belief.cols}
        new_belief = belief.with_row(str(blob.id), row)
        shown = tuple(s for s in shapes if s in belief.cols)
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
            self._contour(comp),
            comp.depth,
        )
        best = shown[int(np.argmax(held.similarity))]
        held.yaw = matches[best].yaw
        self.last = Observation(self.last.blobs, new_belief, self.last.stamp)
        return ExamineResult(held, shown, held.similarity, new_belief)
