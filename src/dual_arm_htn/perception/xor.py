"""XOR shape similarity: align a blob's mask with a footprint drawn at the blob's centroid and metric
scale, search the rotation over the footprint's symmetry (and the mirror image, for a face seen from
the other side), and score 1 - |A xor B| / |A or B| in [0, 1] (the intersection over union).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import cv2
import numpy as np

# Sub-pixel precision of cv2.fillPoly (vertex coordinates in 1/16 pixel) so that a 20-pixel footprint
# is placed at the blob's fractional centroid, not rounded to the pixel grid.
_SHIFT = 4
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class Match:
    """Best alignment of one footprint with one blob.

    :param score: 1 - |A xor B| / |A or B| in [0, 1].
    :param yaw: rotation of the footprint about the world z axis (rad), in [0, 2 pi / symmetry).
    :param mirrored: the footprint was mirrored (its base face is seen: the close look).
    :param yaw_std: standard error of ``yaw`` (rad); NaN when not estimated (the XOR search alone).
    """

    score: float
    yaw: float
    mirrored: bool
    yaw_std: float = math.nan


def symmetry_period(symmetry: int) -> float:
    """Rotation period (rad) of a footprint with the given symmetry order; 0 = any rotation."""
    return 0.0 if symmetry == 0 else 2.0 * math.pi / symmetry


def footprint_pixels(
    polygon: np.ndarray, yaw: float, mirrored: bool, plane_to_image: np.ndarray, centre_px
) -> np.ndarray:
    """Footprint vertices (m, piece frame) -> image pixels for a piece at ``centre_px`` rotated by
    ``yaw`` about world z; ``mirrored`` flips the piece over its x axis (base face towards the camera).
    """
    p = np.asarray(polygon, dtype=float)
    if mirrored:
        p = p * np.array([1.0, -1.0])
    c, s = math.cos(yaw), math.sin(yaw)
    world = p @ np.array([[c, s], [-s, c]])  # rows: Rz(yaw) applied to each vertex
    return world @ plane_to_image.T + np.asarray(centre_px, dtype=float)


def inset(vertices_px: np.ndarray, d: float = 0.5) -> np.ndarray:
    """The polygon moved inwards by ``d`` pixels along each edge's normal (mitred vertices).

    cv2.fillPoly fills every pixel its outline touches, i.e. the polygon grown by about half a
    pixel; insetting by half a pixel first makes the filled pixels those whose centre is inside
    (what a renderer does), so a 20-pixel footprint is not 10 % too large.
    """
    v = np.asarray(vertices_px, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    signed = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    # Normal pointing inwards: left of the edge for a positive signed area in (u, v) coordinates.
    n = np.stack([-e[:, 1], e[:, 0]], axis=1) * (1.0 if signed > 0 else -1.0)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    n_prev = np.roll(n, 1, axis=0)
    m = n + n_prev
    denom = np.maximum(1.0 + np.sum(n * n_prev, axis=1, keepdims=True), 0.25)  # cap sharp mitres
    return v + d * m / denom


def rasterize(
    vertices_px: np.ndarray, shape: Tuple[int, int], origin=(0, 0), inset_px: float = 0.5
) -> np.ndarray:
    """Fill a polygon (pixel coordinates, pixel centres at integers) into a bool mask of ``shape``
    whose top-left pixel is ``origin`` (u0, v0): the pixels whose centre is inside, approximately.

    :param inset_px: see :func:`inset`; 0 when the caller has inset the polygon already.
    """
    mask = np.zeros(shape, np.uint8)
    fill_polygon(
        mask, np.asarray(vertices_px, dtype=float) - np.asarray(origin, dtype=float), 1, inset_px
    )
    return mask.view(bool)


def fill_polygon(img: np.ndarray, vertices_px: np.ndarray, value, inset_px: float = 0.5) -> None:
    """Fill the pixels of ``img`` whose centre lies inside the polygon (sub-pixel vertices)."""
    v = inset(vertices_px, inset_px) if inset_px else vertices_px
    pts = np.rint(v * _ONE).astype(np.int32)
    cv2.fillPoly(img, [pts.reshape(-1, 1, 2)], value, lineType=cv2.LINE_8, shift=_SHIFT)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """1 - |a xor b| / |a or b| (= |a and b| / |a or b|); 0 when both are empty."""
    union = np.count_nonzero(a | b)
    if union == 0:
        return 0.0
    return 1.0 - np.count_nonzero(a ^ b) / union


def best_alignment(
    mask: np.ndarray,
    origin,
    centroid_px,
    polygon: np.ndarray,
    symmetry: int,
    plane_to_image: np.ndarray,
    mirror: Tuple[bool, ...] = (False,),
    coarse_deg: float = 6.0,
    fine_deg: float = 1.0,
    blur_px: float = 0.0,
    threshold: float = 0.5,
) -> Match:
    """Search the footprint's rotation (and optionally its mirror image) for the best XOR score.

    Coarse-to-fine: every ``coarse_deg`` over one symmetry period, then around the best angle at a
    third of the step, repeatedly, down to ``fine_deg``. A shape with symmetry 0 (a circle) is
    scored at one angle.

    :param mask: bool blob mask (a crop of the image), True on the blob.
    :param origin: (u0, v0) of the crop's top-left pixel in the image.
    :param centroid_px: blob centroid (u, v) in image pixels; the footprint's centroid is put there.
    :param polygon: footprint vertices (m) in the piece frame, centred on its centroid.
    :param symmetry: rotational symmetry order (0 = any rotation).
    :param plane_to_image: 2x2 world-xy-offset -> pixel-offset map at the face's depth.
    :param mirror: which mirror states to try.
    :param blur_px: Gaussian blur (px) the camera applies to the image before the colour mask is
        taken; the footprint raster goes through the same blur and ``threshold`` (fraction of full
        coverage) so that it is compared with the blob like with like (0: the sharp raster).
    :param threshold: coverage fraction above which a blurred template pixel is on.
    """
    period = symmetry_period(symmetry)
    best = Match(-1.0, 0.0, False)
    # Inset once in the piece frame (half a pixel in metres): the map to the image is a similarity,
    # so this equals insetting every rotated copy in pixels, at a fraction of the cost.
    px_per_m = math.sqrt(abs(np.linalg.det(plane_to_image)))
    poly = inset(polygon, 0.5 / px_per_m)
    origin = np.asarray(origin, dtype=float)
    # The template is drawn into a buffer padded by the blur's reach (3 sigma) so that the blur sees
    # the whole footprint, then cropped to the mask.
    pad = int(math.ceil(3.0 * blur_px)) if blur_px > 0 else 0
    centre = (np.asarray(centroid_px, dtype=float) - origin + pad) * _ONE
    A = plane_to_image * _ONE
    H, W = mask.shape
    buf = np.zeros((H + 2 * pad, W + 2 * pad), np.uint8 if pad == 0 else np.float32)
    n_mask = int(np.count_nonzero(mask))
    level = float(threshold)

    def scores(yaws, mirrored: bool):
        """XOR scores of the footprint at several yaws (vertices computed in one go)."""
        p = poly * np.array([1.0, -1.0]) if mirrored else poly
        c, s = np.cos(yaws), np.sin(yaws)
        # (k, N, 2): vertex n of candidate k, rotated by yaw k, mapped to (1/16) pixels.
        rx = p[None, :, 0] * c[:, None] - p[None, :, 1] * s[:, None]
        ry = p[None, :, 0] * s[:, None] + p[None, :, 1] * c[:, None]
        pts = np.rint(np.stack([rx, ry], axis=2) @ A.T + centre).astype(np.int32)
        out = np.empty(len(yaws))
        for k in range(len(yaws)):
            buf[:] = 0
            cv2.fillPoly(buf, [pts[k].reshape(-1, 1, 2)], 1, lineType=cv2.LINE_8, shift=_SHIFT)
            if pad:
                blurred = cv2.GaussianBlur(buf, (0, 0), blur_px, borderType=cv2.BORDER_CONSTANT)
                # The blob is the colour mask (of the blurred image) cut by the depth (sharp): the
                # face's pixels, less those where the blurred colour has too little of the piece.
                inner = (slice(pad, pad + H), slice(pad, pad + W))
                tmpl = (blurred[inner] > level) & (buf[inner] > 0.5)
            else:
                tmpl = buf.view(bool)
            inter = int(np.count_nonzero(mask & tmpl))
            union = n_mask + int(np.count_nonzero(tmpl)) - inter
            out[k] = inter / union if union else 0.0
        return out

    for mirrored in mirror:
        if period == 0.0:
            s = float(scores(np.zeros(1), mirrored)[0])
            if s > best.score:
                best = Match(s, 0.0, mirrored)
            continue
        n_coarse = max(1, int(math.ceil(math.degrees(period) / coarse_deg)))
        step = period / n_coarse
        yaws = step * np.arange(n_coarse)
        sc = scores(yaws, mirrored)
        k = int(np.argmax(sc))
        s0, y0 = float(sc[k]), float(yaws[k])
        # Refine around the best coarse angle by thirds down to ``fine_deg``: 2 scores per level.
        fine = math.radians(fine_deg)
        while step > fine * 1.001:
            step = max(step / 3.0, fine)
            pair = np.array([y0 - step, y0 + step])
            sc = scores(pair, mirrored)
            k = int(np.argmax(sc))
            if sc[k] > s0:
                s0, y0 = float(sc[k]), float(pair[k])
        if s0 > best.score:
            best = Match(s0, y0 % period, mirrored)
    return Match(max(0.0, min(1.0, best.score)), best.yaw, best.mirrored)
