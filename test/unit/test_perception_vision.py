"""Unit tests of the perception pipeline on synthetic RGB-D images (known truth, no simulator)."""

import math

import cv2
import numpy as np
import pytest

from dual_arm_htn.config import ConfigError, load_puzzle, load_world
from dual_arm_htn.perception.camera import camera_from_world_yaml
from dual_arm_htn.perception.close_view import mirrored_view_yaw, wrap_period
from dual_arm_htn.perception.debug import draw_debug
from dual_arm_htn.perception.perceiver import (
    Perceiver,
    PerceptionError,
    PerceptionParams,
    load_params,
)
from dual_arm_htn.perception.synthetic import SyntheticPiece, render
from dual_arm_htn.perception.tracker import BlobTracker
from dual_arm_htn.perception.xor import best_alignment, footprint_pixels, iou, rasterize

POSITION_TOLERANCE = 0.003  # 3 mm on noise-free synthetic images (the sim target is 5 mm)
ORANGE = (0.95, 0.55, 0.15)  # the catcher's sphere


@pytest.fixture(scope="module")
def puzzle():
    return load_puzzle()


@pytest.fixture(scope="module")
def camera():
    return camera_from_world_yaml()


@pytest.fixture()
def perceiver(puzzle):
    return Perceiver(load_params(), puzzle)


def _layout(puzzle, seed):
    rng = np.random.default_rng(seed)
    pieces = []
    for k, s in enumerate(puzzle.shape_names):
        x = 0.38 + 0.12 * (k % 3) + rng.uniform(-0.015, 0.015)
        y = 0.08 + 0.09 * (k // 3) + rng.uniform(-0.01, 0.01)
        pieces.append(SyntheticPiece(s, (x, y, 0.70), rng.uniform(0, 2 * math.pi)))
    return pieces


def _nearest(blobs, p):
    return min(blobs, key=lambda b: np.linalg.norm(b.position[:2] - np.asarray(p.position[:2])))


def test_camera_round_trip(camera):
    pts = np.array([[0.4, 0.1, 0.73], [0.6, 0.35, 0.70], [0.5, 0.3, 1.85]])
    uv = camera.project(pts)
    back = camera.backproject(uv, camera.depth_of(pts))
    np.testing.assert_allclose(back, pts, atol=1e-9)
    # Looking straight down from 2.3 m: the principal point sees the point below the camera.
    np.testing.assert_allclose(camera.project(np.array([0.5, 0.2, 0.7]))[0], [319.5, 239.5])


def test_params_checked(puzzle):
    good = dict(load_params().__dict__)
    raw = {k: v for k, v in good.items()}
    raw["hsv_ranges"] = {
        c: [list(map(list, b)) for b in boxes] for c, boxes in good["hsv_ranges"].items()
    }
    PerceptionParams.from_dict(raw, puzzle)
    missing = dict(raw)
    del missing["track_gate"]
    with pytest.raises(ConfigError, match="track_gate"):
        PerceptionParams.from_dict(missing, puzzle)
    bad = dict(raw, similarity_floor=0.0)
    with pytest.raises(ConfigError, match="similarity_floor"):
        PerceptionParams.from_dict(bad, puzzle)
    no_colour = dict(raw, hsv_ranges={k: v for k, v in raw["hsv_ranges"].items() if k != "red"})
    with pytest.raises(ConfigError, match="red"):
        PerceptionParams.from_dict(no_colour, puzzle)


@pytest.mark.parametrize(
    "shape", ["octagram", "hexagon", "cross", "trapezoid", "ellipse", "sector"]
)
@pytest.mark.parametrize("scale_px_per_m", [400.0, 1400.0])
def test_xor_ranks_true_shape_first(puzzle, shape, scale_px_per_m):
    """A rotated, scaled, noisy mask of one footprint: its own footprint scores best."""
    rng = np.random.default_rng(hash(shape) % 1000)
    truth = puzzle.shapes[shape]
    yaw = rng.uniform(0, 2 * math.pi)
    A = np.array([[0.0, -1.0], [-1.0, 0.0]]) * scale_px_per_m  # the ceiling camera's axes
    size = int(0.12 * scale_px_per_m)
    centre = np.array([size / 2 + 0.3, size / 2 - 0.2])
    mask = rasterize(footprint_pixels(truth.polygon, yaw, False, A, centre), (size, size))
    flips = rng.random(mask.shape) < 0.02  # salt-and-pepper noise, 2 % of the pixels
    noisy = mask ^ flips
    colour_shapes = puzzle.shapes_of(truth.colour)
    scores = {
        s: best_alignment(
            noisy, (0, 0), centre, puzzle.shapes[s].polygon, puzzle.shapes[s].symmetry, A
        ).score
        for s in colour_shapes
    }
    assert max(scores, key=scores.get) == shape, scores
    assert 0.0 <= min(scores.values()) and max(scores.values()) <= 1.0


def test_xor_recovers_yaw(puzzle):
    tri = puzzle.shapes["trapezoid"]  # symmetry 1: the yaw is unique
    A = np.eye(2) * 1500.0
    centre = np.array([60.0, 60.0])
    mask = rasterize(footprint_pixels(tri.polygon, 1.0, False, A, centre), (120, 120))
    m = best_alignment(mask, (0, 0), centre, tri.polygon, tri.symmetry, A)
    assert m.score > 0.97
    assert abs(m.yaw - 1.0) < math.radians(2.0)


def test_iou_edge_cases():
    a = np.zeros((4, 4), bool)
    assert iou(a, a) == 0.0
    b = a.copy()
    b[1:3, 1:3] = True
    assert iou(b, b) == 1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_observe_synthetic_table(puzzle, camera, perceiver, seed):
    pieces = _layout(puzzle, seed)
    rgb, depth = render(
        camera,
        puzzle,
        pieces,
        noise_sigma=4.0,
        seed=seed,
        extra_disc=((0.5, -0.15, 1.0), 0.1, ORANGE),
    )
    obs = perceiver.observe(rgb, depth, camera)
    assert len(obs.blobs) == len(pieces)  # the orange sphere is not a piece
    correct = 0
    for p in pieces:
        b = _nearest(obs.blobs, p)
        assert b.colour == puzzle.shapes[p.shape].colour
        assert np.linalg.norm(b.position - np.asarray(p.position)) < POSITION_TOLERANCE
        assert b.area == pytest.approx(puzzle.shapes[p.shape].area, rel=0.2)
        assert 0.01 < b.isolation < 0.1
        correct += obs.belief.best(str(b.id)) == p.shape
    assert correct >= 8
    P = obs.belief.P
    np.testing.assert_allclose(P.sum(axis=0), 1, atol=1e-9)
    np.testing.assert_allclose(P.sum(axis=1), 1, atol=1e-9)
    img = draw_debug(rgb, obs.blobs, obs.belief.S, P, obs.belief.cols)
    assert img.shape == (960, 1280, 3)
    assert not np.array_equal(img[::2, ::2], rgb)  # something was drawn


def test_ids_are_stable_and_held_pieces_ignored(puzzle, camera, perceiver):
    pieces = _layout(puzzle, 3)
    rgb, depth = render(camera, puzzle, pieces)
    first = {b.id: b.position for b in perceiver.observe(rgb, depth, camera).blobs}
    # Move one piece by 4 cm and lift another one up (held by the picker): ids stay, the lifted
    # piece is not on the table.
    moved = list(pieces)
    p0 = moved[0]
    moved[0] = SyntheticPiece(p0.shape, (p0.position[0] + 0.04, p0.position[1], 0.70), p0.yaw)
    lifted = moved.pop(5)
    moved.append(SyntheticPiece(lifted.shape, (0.5, 0.3, 1.2), lifted.yaw))
    rgb, depth = render(camera, puzzle, moved)
    second = perceiver.observe(rgb, depth, camera, stamp=1.0)
    assert len(second.blobs) == len(pieces) - 1
    for b in second.blobs:
        assert np.linalg.norm(b.position[:2] - first[b.id][:2]) < 0.045


def test_examine_close_look_is_decisive(puzzle, camera, perceiver):
    pieces = _layout(puzzle, 5)
    rgb, depth = render(camera, puzzle, pieces, noise_sigma=4.0)
    obs = perceiver.observe(rgb, depth, camera)
    world = load_world()
    base = np.asarray(world["close_look"]["position"]) + [0, 0, puzzle.height / 2]
    for p in pieces[:6]:
        b = _nearest(obs.blobs, p)
        others = [q for q in pieces if q is not p]
        held = SyntheticPiece(p.shape, tuple(base), 0.7, flipped=True)
        rgb2, depth2 = render(camera, puzzle, others + [held], noise_sigma=4.0)
        res = perceiver.examine(rgb2, depth2, camera, b.id)
        assert res.shapes[int(np.argmax(res.similarity))] == p.shape
        assert res.belief.best(str(b.id)) == p.shape
        assert res.belief.entropy(str(b.id)) < 0.3


def test_examine_errors(puzzle, camera, perceiver):
    pieces = _layout(puzzle, 6)
    rgb, depth = render(camera, puzzle, pieces)
    with pytest.raises(PerceptionError, match="observe"):
        perceiver.examine(rgb, depth, camera, 0)
    obs = perceiver.observe(rgb, depth, camera)
    with pytest.raises(PerceptionError, match="unknown blob"):
        perceiver.examine(rgb, depth, camera, 99)
    with pytest.raises(PerceptionError, match="nothing held"):
        perceiver.examine(rgb, depth, camera, obs.blobs[0].id)
    with pytest.raises(PerceptionError):
        perceiver.observe(rgb[:, :, 0], depth, camera)


def test_blurred_template_matches_blurred_blob(puzzle):
    """A 20-pixel triangle seen through a 3.8 px blur and a high mask threshold (green on the table)
    loses its corners: the sharp footprint fits it poorly, the template put through the same blur
    and threshold (cut by the sharp face, as the depth does) fits it well."""
    tri = puzzle.shapes["triangle"]
    A = np.array([[0.0, -1.0], [-1.0, 0.0]]) * 388.0  # the ceiling's scale at the top faces
    centre = np.array([30.3, 29.8])
    sharp = rasterize(footprint_pixels(tri.polygon, 0.4, False, A, centre), (60, 60))
    blurred = cv2.GaussianBlur(sharp.astype(np.float32), (0, 0), 4.1)
    blob = (blurred > 0.55) & sharp
    plain = best_alignment(blob, (0, 0), centre, tri.polygon, tri.symmetry, A)
    like = best_alignment(
        blob, (0, 0), centre, tri.polygon, tri.symmetry, A, blur_px=4.1, threshold=0.55
    )
    assert like.score > 0.95
    assert like.score > plain.score + 0.1


def test_close_view_yaw_is_the_mirrored_footprints_yaw(puzzle, camera, perceiver):
    """The close look reports (srv/Examine.srv ``yaw``) the yaw of the footprint as the camera sees
    it, mirrored: a piece held base up with yaw 0.7 rad reads 0.7 modulo its symmetry."""
    pieces = _layout(puzzle, 5)
    obs = perceiver.observe(*render(camera, puzzle, pieces), camera)
    base = np.asarray(load_world()["close_look"]["position"]) + [0, 0, puzzle.height / 2]
    checked = 0
    for p in pieces:
        symmetry = puzzle.shapes[p.shape].symmetry
        b = _nearest(obs.blobs, p)
        held = SyntheticPiece(p.shape, tuple(base), 0.7, flipped=True)
        others = [q for q in pieces if q is not p]
        res = perceiver.examine(*render(camera, puzzle, others + [held]), camera, b.id)
        if res.shapes[int(np.argmax(res.similarity))] != p.shape:
            continue  # a wrong shape's yaw says nothing (this image is noise-free: never here)
        checked += 1
        if symmetry == 0:
            assert math.isfinite(res.view_yaw)
            continue
        err = wrap_period(res.view_yaw - 0.7, 2 * math.pi / symmetry)
        assert abs(math.degrees(err)) < 3.0, (p.shape, math.degrees(res.view_yaw))
    assert checked == len(pieces)


def test_mirror_symmetric_direct_match_is_converted_to_the_mirrored_yaw(puzzle):
    tri = puzzle.shapes["triangle"]  # vertex up: its mirror over x is itself turned 60 deg
    y = mirrored_view_yaw(math.radians(100), False, tri.polygon, tri.symmetry)
    assert math.degrees(y) == pytest.approx(40.0, abs=0.5)
    assert mirrored_view_yaw(0.3, True, tri.polygon, tri.symmetry) == 0.3
    trap = puzzle.shapes["trapezoid"]  # symmetric about y only, symmetry 1: same idea
    assert math.isfinite(mirrored_view_yaw(0.3, False, trap.polygon, trap.symmetry))


def test_wrap_period():
    p = math.radians(60)
    assert wrap_period(math.radians(50), p) == pytest.approx(math.radians(-10))
    assert wrap_period(math.radians(-70), p) == pytest.approx(math.radians(-10))
    assert wrap_period(math.radians(20), p) == pytest.approx(math.radians(20))
    assert wrap_period(1.0, 0.0) == 0.0


def test_tracker_keeps_the_id_of_a_blob_that_was_away():
    """A picked piece is not on the table while held; back near where it was last seen (a release
    that did not go in), it gets its old id, and no id is reused or made up meanwhile."""
    tr = BlobTracker(gate=0.12)
    first = tr.assign(
        ["green", "green", "blue"], [(0.40, 0.10, 0.7), (0.50, 0.10, 0.7), (0.60, 0.20, 0.7)]
    )
    assert first == [0, 1, 2]
    # Picked up: two observations without it; its neighbour of the same colour is pushed 3 cm
    # towards the empty spot meanwhile.
    assert tr.assign(["green", "blue"], [(0.50, 0.10, 0.7), (0.60, 0.20, 0.7)]) == [1, 2]
    assert tr.assign(["blue", "green"], [(0.60, 0.20, 0.7), (0.47, 0.10, 0.7)]) == [2, 1]
    # Put back 1 cm from where it was picked up.
    back = tr.assign(
        ["green", "green", "blue"], [(0.41, 0.11, 0.7), (0.47, 0.10, 0.7), (0.60, 0.20, 0.7)]
    )
    assert back == first
    # A piece that never comes back (inserted) keeps its id out of use: a new blob far from every
    # track is new.
    tr.assign(["green", "blue"], [(0.47, 0.10, 0.7), (0.60, 0.20, 0.7)])
    assert tr.assign(["green"], [(0.80, 0.40, 0.7)]) == [3]


def test_a_piece_put_back_where_it_was_picked_up_keeps_its_id(puzzle, camera, perceiver):
    """The same on images: a piece is lifted to the close-look pose (examined there, not on the
    table), then lies again 8 mm from where it was picked up, turned: its blob has its old id."""
    pieces = _layout(puzzle, 4)
    first = perceiver.observe(*render(camera, puzzle, pieces), camera, stamp=1.0)
    ids = sorted(b.id for b in first.blobs)
    k = 4
    picked = _nearest(first.blobs, pieces[k])
    close = np.asarray(load_world()["close_look"]["position"]) + [0, 0, puzzle.height / 2]
    p = pieces[k]
    held = SyntheticPiece(p.shape, tuple(close), 0.3, flipped=True)
    others = pieces[:k] + pieces[k + 1 :]
    away = perceiver.observe(*render(camera, puzzle, others + [held]), camera, stamp=2.0)
    assert picked.id not in [b.id for b in away.blobs]
    assert len(away.blobs) == len(pieces) - 1
    # Examined after a view that did not see it: its row comes back into the belief.
    res = perceiver.examine(*render(camera, puzzle, others + [held]), camera, picked.id)
    assert res.belief.best(str(picked.id)) == p.shape
    assert sorted(res.belief.rows, key=int) == [str(i) for i in ids]
    again = SyntheticPiece(p.shape, (p.position[0] + 0.008, p.position[1], 0.70), p.yaw + 0.4)
    back = perceiver.observe(*render(camera, puzzle, others + [again]), camera, stamp=3.0)
    assert sorted(b.id for b in back.blobs) == ids
    assert _nearest(back.blobs, again).id == picked.id


def test_examine_a_lone_colour_held_before_the_view(puzzle, camera, perceiver):
    """A piece whose colour no other piece on the table has, picked before the last view: the
    examination adds its colour's columns to the belief."""
    red = [s for s in puzzle.shape_names if puzzle.shapes[s].colour == "red"]
    lone = SyntheticPiece(red[0], (0.45, 0.15, 0.70), 0.2)
    rest = [p for p in _layout(puzzle, 7) if puzzle.shapes[p.shape].colour != "red"]
    first = perceiver.observe(*render(camera, puzzle, rest + [lone]), camera, stamp=1.0)
    blob = _nearest(first.blobs, lone)
    close = np.asarray(load_world()["close_look"]["position"]) + [0, 0, puzzle.height / 2]
    held = SyntheticPiece(lone.shape, tuple(close), 0.5, flipped=True)
    view = perceiver.observe(*render(camera, puzzle, rest + [held]), camera, stamp=2.0)
    assert not set(red) & set(view.belief.cols)
    res = perceiver.examine(*render(camera, puzzle, rest + [held]), camera, blob.id)
    assert set(red) <= set(res.belief.cols) and res.shapes == tuple(red)
    assert res.belief.best(str(blob.id)) == lone.shape
    with pytest.raises(PerceptionError, match="unknown blob"):
        perceiver.examine(*render(camera, puzzle, rest + [held]), camera, 99)
