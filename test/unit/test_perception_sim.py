"""The perception library on the PyBullet world's Kinect renders (no ROS): positions and colours on
s1_five_pieces, and a decisive close look at a held piece."""

import numpy as np
import pytest

from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.perceiver import Perceiver, load_params

World = pytest.importorskip("dual_arm_htn.sim.world").World

POSITION_TOLERANCE = 0.005  # 5 mm, the acceptance figure


@pytest.fixture(scope="module")
def world():
    w = World("s1_five_pieces", 0)
    yield w
    w.close()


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


def test_close_look_identifies_held_piece(world):
    world.reset("s1_five_pieces", 0)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    obs, cam = _observe(world, perceiver)
    truth = world.world_state()["pieces"]
    for p in truth[:3]:
        b = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - p["position"][:2]))
        world.hold_at_close_look(p["id"], use_arm=False)
        rgb, depth, _, _ = world.render_camera()
        perceiver.last = obs
        res = perceiver.examine(rgb, depth, cam, b.id)
        assert res.belief.best(str(b.id)) == p["shape"]
        world.reset("s1_five_pieces", 0)
