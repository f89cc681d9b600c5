"""The shared configuration: puzzle and URDF."""

from pathlib import Path

import numpy as np
import pytest

from dual_arm_htn.config import ConfigError, _centre, load_puzzle
from dual_arm_htn.sim.urdf_model import generate

ROOT = Path(__file__).resolve().parents[2]


def test_ten_shapes_disjoint_colours_green_as_in_paper():
    pz = load_puzzle()
    assert len(pz.shapes) == 10
    assert set(pz.shapes_of("green")) == {"triangle", "octagram", "hexagon"}
    seen = [s for c in pz.colours for s in pz.shapes_of(c)]
    assert len(seen) == len(set(seen)) == 10


def test_footprints_centred_and_sized():
    pz = load_puzzle()
    for s in pz.shapes.values():
        assert 2e-4 < s.area < 3e-3, s.name
        # Centroid at the origin: centring it again moves nothing.
        assert np.allclose(_centre(s.polygon), s.polygon, atol=1e-12), s.name


def test_one_cavity_per_shape_on_the_sphere():
    pz = load_puzzle()
    assert sorted(pz.cavities) == sorted(pz.shapes)
    for c in pz.cavities.values():
        assert np.isclose(np.linalg.norm(c.position), pz.sphere_radius)
        assert np.allclose(c.rotation.T @ c.rotation, np.eye(3), atol=1e-9)
        assert np.allclose(c.normal * pz.sphere_radius, c.position)


def test_unknown_colour_is_a_clear_error():
    with pytest.raises(ConfigError, match="unknown colour"):
        load_puzzle().shapes_of("purple")


def test_committed_urdf_is_what_the_generator_writes():
    committed = (ROOT / "urdf" / "dual_arm_setup.urdf").read_text()
    assert committed == generate(), "run `make urdf` and commit urdf/dual_arm_setup.urdf"
