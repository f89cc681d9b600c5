"""Colour segmentation of an RGB-D image into per-piece components: HSV boxes per colour, the face
of each connected component separated from its side walls by depth, and the coverage threshold at
which the camera's blurred colour enters the mask (estimated from the sharp depth image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np

from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.params import PerceptionParams


class PerceptionError(RuntimeError):
    """The image cannot answer the request (no such blob, nothing held at close-look, bad image)."""


@dataclass
class Component:
    """One connected component of a colour mask, cut to its face.

    :param colour: colour name.
    :param face: bool crop of the face pixels.
    :param origin: (u0, v0) of the crop in the image.
    :param centroid: (u, v) of the face in the image.
    :param depth: median depth of the face (m).
    :param n_pixels: face pixels.
    :param threshold: coverage fraction at which the camera's blurred colour enters the mask.
    :param depth_face: bool crop (like ``face``) of the pixels whose depth is the face's, near the
        colour component: the face's sharp outline (the depth image is not blurred); None when not
        computed.
    """

    colour: str
    face: np.ndarray
    origin: Tuple[int, int]
    centroid: np.ndarray
    depth: float
    n_pixels: int
    threshold: float = 0.5
    depth_face: Optional[np.ndarray] = None


class Segmenter:
    """The segmentation of one parameter set (stateless between images).

    :param params: checked perception parameters (HSV boxes, kernel, depth tolerances, blurs).
    """

    def __init__(self, params: PerceptionParams):
        self.params = params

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

    def components(
        self,
        rgb: np.ndarray,
        depth: np.ndarray,
        camera: Camera,
        roi: Optional[Tuple[int, int, int, int]] = None,
        min_pixels: int = 12,
    ) -> List[Component]:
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
                th = self.coverage_threshold(depth, labels == lab, (x, y, w, h), d_face)
                sharp = self.depth_face(comp, d, d_face)
                centroid += (ru0, rv0)
                origin = (u0 + ru0, v0 + rv0)
                out.append(Component(colour, face, origin, centroid, d_face, len(us), th, sharp))
        return out

    def depth_face(self, comp: np.ndarray, d: np.ndarray, d_face: float) -> np.ndarray:
        """The face as the depth image sees it: the pixels within side_depth_tol of the face's
        depth, connected to the colour component's face and within a few pixels of the component
        (the blurred colour's outline is off the true one by about a pixel; a neighbouring piece
        of the same height stays out)."""
        tol = self.params.side_depth_tol
        near = (np.abs(d - d_face) <= tol).astype(np.uint8)
        reach = cv2.dilate(comp.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        near &= reach
        n, lab = cv2.connectedComponents(near, connectivity=4)
        ids = np.unique(lab[(near > 0) & comp])
        return np.isin(lab, ids[ids > 0])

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

    def coverage_threshold(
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

    @staticmethod
    def size_px(comp: Component) -> float:
        """Equivalent diameter (px) of a component's face: that of the disc of its area."""
        return math.sqrt(4.0 * comp.n_pixels / math.pi)

    @staticmethod
    def contour(comp: Component) -> np.ndarray:
        """Outline of a component's face in the image (N, 2), for drawing and isolation."""
        cs, _ = cv2.findContours(
            comp.face.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
        )
        c = max(cs, key=len).reshape(-1, 2).astype(float)
        return c + np.asarray(comp.origin, dtype=float)
