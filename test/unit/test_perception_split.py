"""Pieces of one colour a few millimetres apart, from the ceiling: one blob per piece, each at its
own piece (the sharp depth image splits the blurred colour component), and a blob marked
``merged`` when pieces touch so closely that the depth image shows no gap either."""

import numpy as np
import pytest

from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.perceiver import Perceiver, load_params
from dual_arm_htn.perception.segmentation import Component
from dual_arm_htn.perception.split import looks_merged, split_by_depth

pytest.importorskip("dual_arm_htn.sim.world")  # the conftest world needs PyBullet
scenarios = pytest.importorskip("dual_arm_htn.sim.scenarios")

GRASP_TOLERANCE = 0.005  # 5 mm: the fingers open 9 cm apart around a ~5 cm piece
# Cluttered 10-piece layouts (scenario random-10-clutter) with one pair of a colour 5-11 mm apart
# that the colour image alone sees as one blob: hexagon + octagram 4.9 mm, square + cross 10.7 mm,
# ellipse + circle 6.1 mm, sector + pentagon 5.1 mm.
MERGING_SEEDS = (1031, 1044, 1017, 1032)


def _observe(world, scenario):
    world.reset(scenario, 0)
    rgb, depth, K, T = world.render_camera()
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    return perceiver.observe(rgb, depth, Camera(K, T, rgb.shape[1], rgb.shape[0]))


def _nearest(blobs, xy):
    return min(blobs, key=lambda b: np.linalg.norm(b.position[:2] - np.asarray(xy)))


@pytest.mark.parametrize("seed", MERGING_SEEDS)
def test_close_pieces_of_one_colour_get_a_blob_each(world, seed):
    layout = scenarios.generate(seed, pieces=10, clutter=True, puzzle=world.puzzle)
    obs = _observe(world, layout)
    assert len(obs.blobs) == len(layout.pieces)
    ids = set()
    for p in layout.pieces:
        b = _nearest(obs.blobs, (p.x, p.y))
        assert np.linalg.norm(b.position[:2] - (p.x, p.y)) < GRASP_TOLERANCE, (seed, p.shape)
        assert b.colour == world.puzzle.shapes[p.shape].colour
        ids.add(b.id)
    assert len(ids) == len(layout.pieces)
    assert not any(b.merged for b in obs.blobs)


def _pair(a, b):
    return scenarios.Scenario("pair", [scenarios.Placement("0", *a), scenarios.Placement("1", *b)])


@pytest.mark.parametrize(
    "a, b",
    [
        # 0.5 mm apart: the depth image shows the gap only as the lower part of a wall
        (("square", 0.4033, 0.2927, -1.446), ("cross", 0.4339, 0.3283, -2.884)),
        (("pentagon", 0.4599, 0.2145, 2.282), ("sector", 0.4375, 0.1701, 0.261)),
        # 0.5 and 2 mm apart, with no gap at the face's depth: seen as one blob
        (("circle", 0.4067, 0.2759, -3.124), ("ellipse", 0.3852, 0.325, 2.246)),
        (("square", 0.5443, 0.2351, -0.698), ("cross", 0.5629, 0.2808, -2.293)),
        (("trapezoid", 0.4461, 0.1404, -0.312), ("square", 0.419, 0.103, 1.862)),
    ],
)
def test_touching_pieces_are_split_or_marked_merged(world, a, b):
    """Never a plain blob in the gap: each piece has its own blob, or the one blob says merged."""
    obs = _observe(world, _pair(a, b))
    if len(obs.blobs) == 2:
        for x, y in (a[1:3], b[1:3]):
            assert np.linalg.norm(_nearest(obs.blobs, (x, y)).position[:2] - (x, y)) < 0.005
        assert not any(bl.merged for bl in obs.blobs)
    else:
        assert len(obs.blobs) == 1 and obs.blobs[0].merged


def test_single_pieces_are_not_merged(world):
    obs = _observe(world, scenarios.generate(0, pieces=10, puzzle=world.puzzle))
    assert len(obs.blobs) == 10
    assert not any(b.merged for b in obs.blobs)


def _component(face, depth_face):
    vs, us = np.nonzero(face)
    return Component(
        "red",
        face,
        (100, 50),
        np.array([us.mean() + 100, vs.mean() + 50]),
        1.5,
        len(us),
        0.5,
        depth_face,
    )


def test_split_by_depth_follows_the_depth_gap():
    # A blurred colour face over two 10x10 squares whose depth faces are 2 px apart.
    depth = np.zeros((14, 26), bool)
    depth[2:12, 2:12] = True
    depth[2:12, 14:24] = True
    face = np.zeros_like(depth)
    face[1:13, 1:25] = True  # the colour bridges the gap
    parts = split_by_depth(_component(face, depth), min_part_px=40)
    assert len(parts) == 2
    centres = sorted(p.centroid[0] for p in parts)
    assert centres[0] == pytest.approx(100 + 6.5, abs=0.6)
    assert centres[1] == pytest.approx(100 + 18.5, abs=0.6)
    assert sum(p.n_pixels for p in parts) == face.sum()
    for p in parts:
        assert p.depth_face.sum() == 100 and p.centroid[1] == pytest.approx(50 + 6.5)


def test_split_by_depth_keeps_a_piece_whole_despite_small_fragments():
    # One piece whose star point the depth noise cut off (8 px): no piece, no split.
    depth = np.zeros((14, 26), bool)
    depth[2:12, 2:14] = True
    depth[5:7, 16:20] = True
    face = np.zeros_like(depth)
    face[1:13, 1:21] = True
    comp = _component(face, depth)
    assert split_by_depth(comp, min_part_px=40) == [comp]
    assert split_by_depth(_component(face, None), min_part_px=40)[0].n_pixels == face.sum()


def test_looks_merged():
    assert not looks_merged(1.1e-3, 1.0e-3, 0.7, 1.25, 0.45)
    assert looks_merged(1.3e-3, 1.0e-3, 0.7, 1.25, 0.45)  # too large for one footprint
    assert looks_merged(1.0e-3, 1.0e-3, 0.3, 1.25, 0.45)  # an outline no footprint explains
