"""The sphere's cavities in the pictures (sim/scenery.py): every footprint lies on the sphere and a
camera looking down a cavity's normal sees it dark where the bare sphere is orange."""

import numpy as np
import pytest

from dual_arm_htn.config import load_puzzle, load_world
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.sim.scenery import CAVITY_LIFT, Scenery, cavity_mesh
from dual_arm_htn.sim.world import URDF_PATH
from dual_arm_htn.wam import joint_names

PUZZLE = load_puzzle()
HOME = load_world()["arms"]["catcher"]["home"]


def test_the_cavity_mesh_follows_the_sphere_and_reaches_into_it():
    verts, idx, _ = cavity_mesh(PUZZLE)
    v = np.asarray(verts)
    r = np.linalg.norm(v, axis=1)
    R = PUZZLE.sphere_radius
    assert max(idx) < len(v) and len(idx) % 3 == 0
    # The top faces ride on the surface, lifted; the walls end inside the sphere.
    assert r.max() == pytest.approx(R + CAVITY_LIFT, abs=1e-9)
    assert r.min() < R - 0.001
    # Every cavity's footprint is there: a top vertex near each cavity centre's direction.
    for cav in PUZZLE.cavities.values():
        top = v[np.isclose(r, R + CAVITY_LIFT)]
        cos = top @ cav.normal / np.linalg.norm(top, axis=1)
        assert cos.max() > 0.99


@pytest.fixture(scope="module")
def scenery():
    s = Scenery(URDF_PATH, {})
    s.sync(dict(zip(joint_names("catcher"), HOME)), {})
    yield s
    s.close()


def centre_pixel(scenery, target, normal):
    eye = target + 0.3 * normal
    up = (0.0, 0.0, 1.0) if abs(normal[2]) < 0.9 else (1.0, 0.0, 0.0)
    rgb, _ = scenery.render(eye, target, up, 32, 32, 4.0, 0.05, 2.0)
    return rgb[16, 16].astype(int)


def test_a_camera_down_a_cavity_sees_it_dark_and_the_bare_sphere_orange(scenery):
    T = WamKinematics().fk("catcher", HOME)  # the sphere frame is the catcher's tool frame
    for shape, cav in PUZZLE.cavities.items():
        at = T[:3, :3] @ cav.position + T[:3, 3]
        n = T[:3, :3] @ cav.normal
        assert centre_pixel(scenery, at, n).max() < 60, shape
    # The sphere frame's z (away from the holder) is far from every cavity.
    z = T[:3, 2]
    r, g, b = centre_pixel(scenery, T[:3, 3] + PUZZLE.sphere_radius * z, z)
    assert r > 150 and r > g > b
