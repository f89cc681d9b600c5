"""The shared configuration: puzzle and URDF."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dual_arm_htn.config import CONFIG_DIR, ConfigError, _centre, load_puzzle, share_dir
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


def test_share_dir_is_the_package_found_on_the_ros_package_path():
    """The sourced workspace's package (here the devel space's: the source folder), found as
    ``rospack find`` finds it, and the config folder in it."""
    share = share_dir()
    assert (share / "package.xml").is_file()
    assert "<name>dual_arm_htn</name>" in (share / "package.xml").read_text()
    assert share.resolve() == ROOT
    assert CONFIG_DIR == share / "config"
    found = subprocess.run(["rospack", "find", "dual_arm_htn"], capture_output=True, text=True)
    assert found.stdout.strip() == str(share)


def test_share_dir_without_a_workspace_is_a_clear_error():
    """No workspace sourced: importing the configuration says what to do."""
    env = {k: v for k, v in os.environ.items() if k not in ("DUAL_ARM_HTN_CONFIG",)}
    env["ROS_PACKAGE_PATH"] = str(ROOT / "test")  # a folder with no package in it
    proc = subprocess.run(
        [sys.executable, "-c", "import dual_arm_htn.config"],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT / "test",
    )
    assert proc.returncode != 0
    assert "ConfigError" in proc.stderr and "source the setup.bash" in proc.stderr, proc.stderr


def test_committed_urdf_is_what_the_generator_writes():
    committed = (ROOT / "urdf" / "dual_arm_setup.urdf").read_text()
    assert committed == generate(), "run `make urdf` and commit urdf/dual_arm_setup.urdf"
