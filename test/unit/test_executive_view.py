"""Whether the ceiling camera sees a spot of the table (executive/view.py), on depth images made
from the set-up's camera: the table alone, an arm between the camera and the spot, holes."""

import numpy as np
import pytest

from dual_arm_htn.config import load_world
from dual_arm_htn.executive.view import SPOT_RADIUS, spot_in_view
from dual_arm_htn.perception.camera import camera_from_world_yaml

WORLD = load_world()
TOP = WORLD["table"]["top_z"]


@pytest.fixture
def table():
    """The camera and the depth image of the bare table top (every pixel: its plane's depth)."""
    cam = camera_from_world_yaml(WORLD)
    v, u = np.mgrid[0 : cam.height, 0 : cam.width]
    uv = np.stack([u.ravel(), v.ravel()], axis=1).astype(float)
    # Rays through every pixel, cut with the table plane.
    rays = np.hstack([uv, np.ones((len(uv), 1))]) @ cam.K_inv.T @ cam.R_wo.T
    s = (TOP - cam.position[2]) / rays[:, 2]
    depth = (rays * s[:, None]) @ cam.R_wo[:, 2]
    return cam, depth.reshape(cam.height, cam.width).astype(np.float32)


def _pixel(cam, spot):
    u, v = cam.project(np.asarray(spot, float))[0]
    return int(round(u)), int(round(v))


def test_the_bare_table_is_in_view_and_a_piece_on_it_too(table):
    cam, depth = table
    spot = (0.5, 0.1, TOP)
    assert spot_in_view(depth, cam, spot)
    u, v = _pixel(cam, spot)
    depth[v - 8 : v + 9, u - 8 : u + 9] -= 0.05  # a 5 cm piece lies there
    assert spot_in_view(depth, cam, spot)


def test_an_arm_over_the_spot_hides_it(table):
    cam, bare = table
    spot = (0.45, 0.0, TOP)
    u, v = _pixel(cam, spot)
    r = int(SPOT_RADIUS * cam.K[0, 0] / cam.depth_of(np.asarray(spot))[0])
    depth = bare.copy()
    depth[v - r : v + r + 1, u - 5 : u + 6] = 1.0  # a forearm 0.6 m above the table
    assert not spot_in_view(depth, cam, spot)
    # The same arm a little aside hides nothing of the spot.
    fresh = bare.copy()
    fresh[v - r : v + r + 1, u + 2 * r : u + 2 * r + 11] = 1.0
    assert spot_in_view(fresh, cam, spot)


def test_unknown_depths_and_spots_outside_the_image_are_not_in_view(table):
    cam, depth = table
    spot = (0.55, 0.05, TOP)
    u, v = _pixel(cam, spot)
    holey = depth.copy()
    holey[v - 6 : v + 7, u - 6 : u + 7] = np.nan  # two fifths of the spot unknown
    assert not spot_in_view(holey, cam, spot)
    assert not spot_in_view(depth, cam, (5.0, 0.0, TOP))
