"""Unit tests of the yaw from the depth image (perception/orientation.py): the fit on sharp masks
whose truth is known, its standard error, and the perceiver's yaws on synthetic RGB-D images."""

import math

import numpy as np
import pytest

from dual_arm_htn.config import load_puzzle
from dual_arm_htn.perception.camera import camera_from_world_yaml
from dual_arm_htn.perception.orientation import fit_yaw
from dual_arm_htn.perception.perceiver import Perceiver, load_params
from dual_arm_htn.perception.synthetic import SyntheticPiece, render
from dual_arm_htn.perception.xor import footprint_pixels, rasterize
from dual_arm_htn.transforms import wrap_symmetric

CEILING_PX_PER_M = 388.0  # the ceiling Kinect at the table's face depth (f ~609 px at ~1.57 m)
A = np.array([[0.0, -1.0], [-1.0, 0.0]]) * CEILING_PX_PER_M  # the ceiling camera's axes
YAW_TOLERANCE_DEG = 3.0  # on noise-free masks; the cavities tolerate 15 deg
SHAPES = ["triangle", "octagram", "hexagon", "square", "cross", "trapezoid", "ellipse", "sector"]


@pytest.fixture(scope="module")
def puzzle():
    return load_puzzle()


def _fit(face, shape, wall=(0.0, 0.0)):
    """fit_yaw with config/perception.yaml's steps and std parameters."""
    p = load_params()
    return fit_yaw(
        face,
        shape.polygon,
        shape.symmetry,
        A,
        wall,
        p.yaw_coarse_step_deg,
        p.yaw_fine_step_deg,
        p.yaw_misfit_scale,
        p.yaw_std_scale,
    )


def _face(polygon, yaw, centre, wall, size=40):
    """The face as the depth image sees it: pixels whose centre is inside the footprint, swept
    along ``wall`` (the side wall's upper part seen in perspective)."""
    mask = np.zeros((size, size), bool)
    for k in range(5):
        shifted = np.asarray(centre) + np.asarray(wall) * k / 4
        mask |= rasterize(footprint_pixels(polygon, yaw, False, A, shifted), mask.shape)
    return mask


@pytest.mark.parametrize("shape", SHAPES + ["pentagon"])
def test_fit_recovers_the_yaw_of_a_20_pixel_face(puzzle, shape):
    """The ceiling's ~20-pixel faces, high symmetries included (a hexagon's corners stand 1.4 px
    beyond its edges): the yaw comes back within a few degrees, its std says it is good."""
    s = puzzle.shapes[shape]
    rng = np.random.default_rng(sum(map(ord, shape)))
    for _ in range(6):
        yaw = rng.uniform(0, 2 * math.pi)
        centre = np.array([20.0, 20.0]) + rng.uniform(-0.5, 0.5, 2)
        wall = rng.uniform(-1.0, 1.0, 2)
        fit = _fit(_face(s.polygon, yaw, centre, wall), s, wall)
        err = math.degrees(wrap_symmetric(fit.yaw - yaw, s.symmetry))
        assert err < YAW_TOLERANCE_DEG, (shape, math.degrees(yaw), err)
        assert 0.0 < fit.std < math.radians(10.0)
        assert 0.0 <= fit.yaw < 2 * math.pi / s.symmetry


@pytest.mark.parametrize("shape", ["hexagon", "octagram", "square", "triangle", "pentagon"])
def test_a_round_face_has_no_yaw(puzzle, shape):
    """A disc fitted as a polygon fits about as well at many yaws: its std is large (the
    planner's cue to look closer), unlike a true face's."""
    s = puzzle.shapes[shape]
    disc = puzzle.shapes["circle"]
    for centre in ([20.3, 19.8], [20.0, 20.0], [19.6, 20.1]):
        face = _face(disc.polygon, 0.0, centre, (0.0, 0.0))
        fit = _fit(face, s)
        assert fit.std > math.radians(4.0), (shape, centre, math.degrees(fit.std))
        assert fit.std <= 2 * math.pi / s.symmetry / math.sqrt(12.0) + 1e-12


def test_any_rotation_has_yaw_zero_and_no_error(puzzle):
    disc = puzzle.shapes["circle"]
    fit = _fit(_face(disc.polygon, 0.0, (20, 20), (0, 0)), disc)
    assert (fit.yaw, fit.std) == (0.0, 0.0)


def test_observe_reports_depth_yaws_and_their_std(puzzle):
    """On a synthetic RGB-D view (colour blurred as the Kinect's, sharp noisy depth), every
    blob's yaw as its true shape is within the tolerance, with a small std; a circle has std 0."""
    camera = camera_from_world_yaml()
    perceiver = Perceiver(load_params(), puzzle)
    rng = np.random.default_rng(7)
    pieces = [
        SyntheticPiece(s, (0.38 + 0.12 * (k % 3), 0.08 + 0.09 * (k // 3), 0.70), rng.uniform(0, 6))
        for k, s in enumerate(puzzle.shape_names)
    ]
    rgb, depth = render(
        camera, puzzle, pieces, noise_sigma=4.0, blur_sigma=3.8, depth_sigma=0.003, seed=7
    )
    obs = perceiver.observe(rgb, depth, camera)
    assert len(obs.blobs) == len(pieces)
    for p in pieces:
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p.position[:2]))
        symmetry = puzzle.shapes[p.shape].symmetry
        m = b.matches[p.shape]
        if symmetry == 0:
            assert m.yaw_std == 0.0
            continue
        err = math.degrees(wrap_symmetric(m.yaw - p.yaw, symmetry))
        assert err < YAW_TOLERANCE_DEG + 2.0, (p.shape, err)
        assert 0.0 < b.yaw_std_as(p.shape) < math.radians(5.0)
        assert math.isfinite(b.yaw_std)
