"""A piece's yaw from the sharp depth image: the footprint's top face, drawn with the camera's
perspective at sub-pixel precision as area coverage, fitted to the blob's face in the depth image.

Why the depth image: the colour image is blurred (the Kinect's soft colour stream) and a 20-pixel
hexagon's corners, 1.4 px beyond its edges, vanish in it; the depth image is not blurred, its face
pixels are exactly those whose centre sees the top face (plus the upper part of the side walls seen
in perspective, which the model draws too). Its noise (~5 mm) is small against the piece's height
(30 mm), so the face's outline is sharp to the pixel.

The fit: at each yaw the footprint's coverage of every pixel is rendered (super-sampled), and the
sum of squared differences to the binary face mask is the misfit; a coarse grid over one symmetry
period finds the basin, a parabola through three finer yaws its bottom. The misfit's curvature
there, and how well other yaws of the period fit too, give the yaw's standard error (``yaw_std``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from dual_arm_htn.perception.xor import inset, symmetry_period

# Super-sampling of the coverage raster: each pixel's coverage in steps of 1/_SUPER^2.
_SUPER = 4
# ... and of the coarse search over the whole period (the misfit's basin, not its bottom).
_COARSE_SUPER = 2
# Sub-pixel precision of cv2.fillPoly on the super-sampled raster (1/16 of a fine pixel).
_SHIFT = 4


@dataclass(frozen=True)
class YawFit:
    """The yaw of one footprint fitted to one face mask.

    :param yaw: rotation about world z (rad), in [0, 2 pi / symmetry).
    :param std: standard error of ``yaw`` (rad): from the misfit's curvature and residual, mixed
        with the uniform law over the period (std period / sqrt(12), its most) for the weight of
        other yaws that fit nearly as well; 0 for a shape of any rotation.
    :param misfit: mean squared pixel misfit at ``yaw`` (0 = the model explains every pixel).
    """

    yaw: float
    std: float
    misfit: float


def fit_yaw(
    face: np.ndarray,
    polygon: np.ndarray,
    symmetry: int,
    plane_to_image: np.ndarray,
    wall_px,
    coarse_deg: float,
    fine_deg: float,
    misfit_scale: float,
    std_scale: float,
) -> YawFit:
    """Fit the footprint's yaw to a sharp face mask.

    Coarse to fine: a grid of ``coarse_deg`` (six yaws at least) over one symmetry period at a lower
    super-sampling, its best refined by the parabola through its neighbours, then the parabola
    through three yaws ``fine_deg`` apart around that (moved once if its vertex lies outside).

    The footprint is centred where the face's centroid says, less the centroid's pull towards
    the visible wall (from the model at yaw 0: the pull hardly depends on the yaw).

    :param face: bool mask (a crop of the image), True where the depth sees the top face; it must
        hold at least one pixel.
    :param polygon: footprint vertices (m), piece frame, centred on its centroid.
    :param symmetry: rotational symmetry order (0 = any rotation: yaw 0, std 0).
    :param plane_to_image: 2x2 world-xy-offset -> pixel-offset map at the face's depth.
    :param wall_px: (du, dv) image shift of the face's outline at the deepest wall depth that still
        counts as the face: the side wall seen in perspective is the sweep of the outline along it
        (0, 0: no wall visible, e.g. straight below the camera).
    :param coarse_deg: yaw grid step of the search over the period.
    :param fine_deg: yaw grid step of the refinement (then a parabola).
    :param misfit_scale: misfit (squared coverage residual, in pixels) that makes a yaw e times
        less likely than the best: how much the std reports a second yaw that nearly fits.
    :param std_scale: factor on the local std (the residuals along an edge are correlated, not
        independent as the curvature's formula assumes).
    """
    if symmetry == 0:
        return YawFit(0.0, 0.0, 0.0)
    period = symmetry_period(symmetry)
    obs = {}  # sup -> the face mask in coverage units of that super-sampling (int32)
    vs, us = np.nonzero(face)
    centroid = np.array([us.mean(), vs.mean()])
    fine = _Coverage(polygon, plane_to_image, centroid, face.shape, _SUPER)
    probe = fine(0.0, wall_px).astype(float)
    total = max(float(probe.sum()), 1e-9)
    pull = np.array(
        [probe.sum(0) @ np.arange(face.shape[1]), probe.sum(1) @ np.arange(face.shape[0])]
    )
    centre = 2.0 * centroid - pull / total
    fine.centre = centre
    coarse = _Coverage(polygon, plane_to_image, centre, face.shape, _COARSE_SUPER)

    def misfits(render, yaws):
        """Sum of squared coverage residuals (pixel units) at each yaw."""
        o = obs.setdefault(render.sup, face.astype(np.int32) * render.full)
        out = []
        for y in yaws:
            r = (render(y, wall_px).astype(np.int32) - o).ravel()
            out.append(float(np.dot(r, r)) / (render.full * render.full))
        return np.array(out)

    # At least six yaws per period, so that the std can tell a second basin from the first.
    n = max(6, int(math.ceil(math.degrees(period) / coarse_deg)))
    grid = period * np.arange(n) / n
    m_coarse = misfits(coarse, grid)
    k = int(np.argmin(m_coarse))
    y = grid[k] + (period / n) * _vertex(m_coarse[k - 1], m_coarse[k], m_coarse[(k + 1) % n])
    # Refine: three misfits a fine step apart around the estimate and their parabola's vertex;
    # once more from the best of the three when the vertex falls outside them.
    h = min(math.radians(fine_deg), period / n)
    for _ in range(2):
        mm, m0, mp = misfits(fine, [y - h, y, y + h])
        t = _vertex(mm, m0, mp)
        if abs(t) < 1.0:
            break
        y += h * float(np.sign(t))
    y += h * t
    yaw = y % period
    curv = (mm + mp - 2.0 * m0) / (h * h)
    # Standard error: a peak at the fitted yaw, and a chance that the yaw is elsewhere. Locally,
    # the misfit is a sum of squared residuals over the face's pixels, so near the minimum
    # m(y) ~ m0 + curv/2 (y - y0)^2, and a residual variance sigma^2 per pixel (m0 / N) moves the
    # minimum by about sqrt(2 sigma^2 / curv) (the fine step when the bottom is flat). Globally, an
    # outline that is nearly the same at other yaws (a round or worn blob) may have its yaw there:
    # the coarse misfits as a likelihood exp(-(m - m_min) / misfit_scale) give the weight p of the
    # yaws more than a coarse step and a half away, taken as uniform over the period (std
    # period / sqrt(12)); the mixture's std is sqrt((1 - p) local^2 + p uniform^2).
    n_px = max(1.0, float(np.count_nonzero(face)))
    uniform = period / math.sqrt(12.0)
    local = math.sqrt(2.0 * max(float(m0), 1.0) / n_px / curv) if curv > 0 else h
    local *= std_scale
    w = np.exp(-(m_coarse - m_coarse.min()) / misfit_scale)
    d = np.abs((grid - yaw + period / 2.0) % period - period / 2.0)
    p_far = float(np.sum(w[d > 1.5 * period / n]) / np.sum(w))
    std = min(uniform, math.sqrt((1.0 - p_far) * local**2 + p_far * uniform**2))
    return YawFit(float(yaw), float(std), float(m0 / n_px))


def _vertex(mm: float, m0: float, mp: float) -> float:
    """Offset (in steps, within [-1, 1]) of the vertex of the parabola through three misfits one
    step apart; 0 when they are not convex (a flat or noisy bottom)."""
    den = mm + mp - 2.0 * m0
    if den <= 0:
        return 0.0
    return float(np.clip(0.5 * (mm - mp) / den, -1.0, 1.0))


class _Coverage:
    """Area coverage of the footprint (and its wall sweep) on a crop, at any yaw, as integers:
    ``sup**2`` times the covered fraction of each pixel (exact: the super-sampled raster's
    fine pixels are summed by INTER_AREA's mean of values ``sup**2``)."""

    def __init__(self, polygon, plane_to_image, centre_crop, shape, sup: int = _SUPER):
        self.A = np.asarray(plane_to_image, dtype=float)
        self.sup = int(sup)
        self.full = self.sup * self.sup
        px_per_m = math.sqrt(abs(np.linalg.det(self.A)))
        # cv2.fillPoly fills every fine pixel its outline touches: inset by half a fine pixel so
        # that the filled fine pixels are those whose centre is inside (see xor.inset).
        self.poly = _inset(np.asarray(polygon, dtype=float), 0.5 / (self.sup * px_per_m))
        self.convex = _convex(self.poly)
        self.centre = np.asarray(centre_crop, dtype=float)
        self.shape = shape
        self.buf = np.zeros((shape[0] * self.sup, shape[1] * self.sup), np.uint8)

    def vertices(self, yaw: float, shift=(0.0, 0.0)) -> np.ndarray:
        """The footprint's image vertices (crop pixels) at ``yaw``, moved by ``shift``."""
        c, s = math.cos(yaw), math.sin(yaw)
        world = self.poly @ np.array([[c, s], [-s, c]])
        return world @ self.A.T + self.centre + np.asarray(shift, dtype=float)

    def __call__(self, yaw: float, wall_px=(0.0, 0.0)) -> np.ndarray:
        self.buf[:] = 0
        top = self.vertices(yaw)
        wall = np.asarray(wall_px, dtype=float)
        # Pixel u spans [u - 1/2, u + 1/2]: its fine pixels u*S .. u*S + S - 1 have their centres
        # at fine coordinate u*S + (S - 1)/2 for the coarse coordinate u.
        off = (self.sup - 1) / 2.0
        scale = float(self.sup * (1 << _SHIFT))

        def fine(p):
            return np.rint(p * scale + off * (1 << _SHIFT)).astype(np.int32)

        if self.convex:
            # The sweep of a convex outline along the wall is the hull of its two ends.
            pts = fine(np.vstack([top, top + wall])) if wall.any() else fine(top)
            cv2.fillConvexPoly(self.buf, cv2.convexHull(pts), self.full, cv2.LINE_8, _SHIFT)
        else:
            # Otherwise copies of the outline moved along the wall, at most half a pixel apart.
            n = int(math.ceil(math.hypot(wall[0], wall[1]) / 0.5))
            for k in range(n + 1):
                p = fine(top + (k / n) * wall if n else top)
                # One call per copy: the union (one call with several fills by the even-odd rule).
                cv2.fillPoly(self.buf, [p.reshape(-1, 1, 2)], self.full, cv2.LINE_8, _SHIFT)
        return cv2.resize(self.buf, (self.shape[1], self.shape[0]), interpolation=cv2.INTER_AREA)


def _convex(polygon: np.ndarray) -> bool:
    """Every turn of the outline in the same sense."""
    e = np.roll(polygon, -1, axis=0) - polygon
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool(np.all(cross >= -1e-12) or np.all(cross <= 1e-12))


@functools.lru_cache(maxsize=256)
def _inset_cached(key: bytes, n: int, d_nm: int) -> np.ndarray:
    poly = np.frombuffer(key, dtype=float).reshape(n, 2)
    return inset(poly, d_nm * 1e-9)


def _inset(polygon: np.ndarray, d: float) -> np.ndarray:
    """:func:`xor.inset` of a footprint, cached (the same few footprints at nearly one scale; the
    distance, a fraction of a pixel, rounded to 10 um: ~0.004 px from the ceiling)."""
    p = np.ascontiguousarray(polygon, dtype=float)
    return _inset_cached(p.tobytes(), len(p), int(round(d * 1e5)) * 10000)
