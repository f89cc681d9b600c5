"""The perception library on the PyBullet world's Kinect renders (no ROS): positions and colours on
s1_five_pieces, and a decisive close look at a held piece."""

import math

import numpy as np
import pytest

from dual_arm_htn.htn import HtnConfig
from dual_arm_htn.htn.state import examination_passes
from dual_arm_htn.perception.belief import Belief
from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.perceiver import Perceiver, load_params
from dual_arm_htn.transforms import wrap_symmetric, yaw_of_quat

pytest.importorskip("dual_arm_htn.sim.world")  # the conftest world needs PyBullet
hold_at_close_look = pytest.importorskip("dual_arm_htn.sim.reference").hold_at_close_look

POSITION_TOLERANCE = 0.005  # 5 mm: a grasp tolerates it (the fingers open 9 cm apart)
YAW_TOLERANCE_DEG = 6.0  # the cavities tolerate 15 deg (config/sim.yaml insertion); ~4 seen


def _observe(world, perceiver):
    rgb, depth, K, T = world.render_camera()
    cam = Camera(K, T, rgb.shape[1], rgb.shape[0])
    return perceiver.observe(rgb, depth, cam), cam


def test_table_view_positions_and_colours(world):
    world.reset("s1_five_pieces", 0)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    obs, _ = _observe(world, perceiver)
    truth = world.world_state()["pieces"]
    assert len(obs.blobs) == len(truth)
    for p in truth:
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p["position"][:2]))
        assert np.linalg.norm(b.position - np.asarray(p["position"])) < POSITION_TOLERANCE
        assert b.colour == p["colour"]
    np.testing.assert_allclose(obs.belief.P.sum(axis=1), 1.0, atol=1e-9)


@pytest.mark.parametrize("scenario", ["s1_five_pieces", "s2_ten_pieces"])
def test_table_view_yaw_fits_the_cavity(world, scenario):
    """The Kinect's table view gives every piece's yaw as its true shape well within the cavity's
    tolerance (the hexagon's and octagram's too), with a std that says so."""
    world.reset(scenario, 1)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    obs, _ = _observe(world, perceiver)
    for p in world.world_state()["pieces"]:
        symmetry = world.puzzle.shapes[p["shape"]].symmetry
        if symmetry == 0:
            continue
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p["position"][:2]))
        err = wrap_symmetric(b.matches[p["shape"]].yaw - yaw_of_quat(p["quaternion"]), symmetry)
        assert math.degrees(err) < YAW_TOLERANCE_DEG, (p["shape"], math.degrees(err))
        assert 0.0 < b.yaw_std_as(p["shape"]) < math.radians(YAW_TOLERANCE_DEG)


def test_close_look_identifies_held_piece(world):
    world.reset("s1_five_pieces", 0)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    obs, cam = _observe(world, perceiver)
    truth = world.world_state()["pieces"]
    for p in truth[:3]:
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p["position"][:2]))
        hold_at_close_look(world, p["id"], use_arm=False)
        rgb, depth, _, _ = world.render_camera()
        perceiver.last = obs
        res = perceiver.examine(rgb, depth, cam, b.id)
        assert res.belief.best(str(b.id)) == p["shape"]
        world.reset("s1_five_pieces", 0)


def _htn_thresholds():
    cfg = HtnConfig.load()
    return cfg.min_sim, cfg.max_ent


def _kit_belief(belief, kit, replace=None):
    """The belief restricted to the scenario's kit of shapes (what the executive plans with), with
    optionally one row replaced by a close look's similarity."""
    cols = [c for c in belief.cols if c in kit]
    S = np.array(belief.S)[:, [belief.cols.index(c) for c in cols]]
    if replace is not None:
        row, sim = replace
        i = belief.rows.index(row)
        S[i] = [sim.get(c, 0.0) for c in cols]
    return Belief.from_similarity(belief.rows, cols, S)


@pytest.mark.parametrize("seed", [0, 1])
def test_examine_test_from_ceiling_and_close_look(world, seed):
    """Paper §V-B with config/htn.yaml's thresholds on s1_five_pieces: from the ceiling the triangle
    and the lone red and blue pieces pass, octagram and hexagon do not (ambiguous); the close look
    of every piece passes for its own shape and fails for the other shapes of its colour."""
    min_sim, max_ent = _htn_thresholds()
    world.reset("s1_five_pieces", seed)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    obs, cam = _observe(world, perceiver)
    truth = world.world_state()["pieces"]
    kit = {p["shape"] for p in truth}
    belief = _kit_belief(obs.belief, kit)
    for p in truth:
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p["position"][:2]))
        row = str(b.id)
        ok, why = examination_passes(belief, row, p["shape"], min_sim, max_ent)
        if p["shape"] in ("triangle", "square", "circle"):
            assert ok, (p["shape"], why)
        else:
            assert not ok and belief.entropy(row) >= max_ent, (p["shape"], belief.entropy(row))
        hold_at_close_look(world, p["id"], use_arm=False)
        rgb, depth, _, _ = world.render_camera()
        perceiver.last = obs
        res = perceiver.examine(rgb, depth, cam, b.id)
        world.reset("s1_five_pieces", seed)
        close = _kit_belief(obs.belief, kit, (row, dict(zip(res.shapes, res.similarity))))
        ok, why = examination_passes(close, row, p["shape"], min_sim, max_ent)
        assert ok, (p["shape"], why)
        for other in close.cols:
            if other != p["shape"] and world.puzzle.shapes[other].colour == p["colour"]:
                assert not examination_passes(close, row, other, min_sim, max_ent)[0]
