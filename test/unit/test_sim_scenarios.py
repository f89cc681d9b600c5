"""Scenario files and the seeded layout generator."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dual_arm_htn.config import load_puzzle
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim import scenarios as sc
from dual_arm_htn.sim.world import World

ROOT = Path(__file__).resolve().parents[2]
NAMES = ("s1_five_pieces", "s2_ten_pieces", "s3_push_required")


@pytest.fixture(scope="module")
def puzzle():
    return load_puzzle()


@pytest.mark.parametrize("name", NAMES)
def test_scenario_files_are_valid(name, puzzle):
    s = sc.load(name, puzzle=puzzle)
    assert sc.validate(s, puzzle) == []
    assert len(s.pieces) == {"s1_five_pieces": 5, "s2_ten_pieces": 10, "s3_push_required": 7}[name]


def test_s1_and_s2_are_tidy_and_s3_needs_pushes(puzzle):
    for name in ("s1_five_pieces", "s2_ten_pieces"):
        s = sc.load(name, puzzle=puzzle)
        assert all(not sc.grasp_blockers(s, p.id, puzzle) for p in s.pieces), name
    s3 = sc.load("s3_push_required", puzzle=puzzle)
    blocked = [p.id for p in s3.pieces if sc.grasp_blockers(s3, p.id, puzzle)]
    assert len(blocked) >= 2
    assert len(blocked) < len(s3.pieces)  # and some are free to start with


def test_s1_holds_the_three_green_pieces(puzzle):
    shapes = {p.shape for p in sc.load("s1_five_pieces", puzzle=puzzle).pieces}
    assert set(puzzle.shapes_of("green")) <= shapes


def test_a_neighbour_at_the_fingers_blocks_the_grasp(puzzle):
    a = sc.Placement("0", "trapezoid", 0.45, 0.2, 0.0)  # symmetry 1: fingers only along its x
    far = sc.Scenario("t", [a, sc.Placement("1", "circle", 0.45 + 0.12, 0.2, 0.0)])
    near = sc.Scenario("t", [a, sc.Placement("1", "circle", 0.45 + 0.06, 0.2, 0.0)])
    assert sc.grasp_blockers(far, "0", puzzle) == []
    assert sc.grasp_blockers(near, "0", puzzle) == ["1"]


def test_validate_reports_overlap_and_region(puzzle):
    s = sc.Scenario(
        "t",
        [sc.Placement("0", "circle", 0.45, 0.2, 0.0), sc.Placement("1", "square", 0.46, 0.2, 0.0)],
    )
    assert any("gap" in p for p in sc.validate(s, puzzle))
    s = sc.Scenario("t", [sc.Placement("0", "circle", 0.9, 0.2, 0.0)])
    assert any("outside" in p for p in sc.validate(s, puzzle))


@pytest.mark.parametrize("seed", range(6))
def test_generator_is_seeded_and_valid(seed, puzzle):
    a = sc.generate(seed, 10, False, puzzle)
    b = sc.generate(seed, 10, False, puzzle)
    assert sc.to_yaml(a) == sc.to_yaml(b)
    assert sc.validate(a, puzzle, sc.TIDY_GAP) == []
    assert all(not sc.grasp_blockers(a, p.id, puzzle) for p in a.pieces)
    c = sc.generate(seed, 8, True, puzzle)
    assert sc.validate(c, puzzle, 0.003) == []
    assert len({p.shape for p in c.pieces}) == 8
    assert sc.generate(seed + 100, 10, False, puzzle).pieces != a.pieces


def test_clutter_makes_some_grasps_need_a_push(puzzle):
    blocked = 0
    for seed in range(5):
        c = sc.generate(seed, 10, True, puzzle)
        blocked += sum(bool(sc.grasp_blockers(c, p.id, puzzle)) for p in c.pieces)
    assert blocked >= 3


def test_yaml_round_trip(tmp_path, puzzle):
    s = sc.generate(3, 6, True, puzzle)
    f = tmp_path / "x.yaml"
    f.write_text(sc.to_yaml(s))
    t = sc.load(str(f), puzzle=puzzle)
    assert [(p.id, p.shape) for p in t.pieces] == [(p.id, p.shape) for p in s.pieces]
    assert np.allclose(
        [[p.x, p.y, p.yaw] for p in t.pieces], [[p.x, p.y, p.yaw] for p in s.pieces], atol=1e-4
    )


def test_bad_files_are_clear_errors(tmp_path, puzzle):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump({"pieces": [{"id": "0", "shape": "blob", "x": 0.5, "y": 0.2}]}))
    with pytest.raises(sc.ScenarioError, match="unknown shape"):
        sc.load(str(f), puzzle=puzzle)
    f.write_text("pieces: [{id: 0}]")
    with pytest.raises(sc.ScenarioError, match="needs id, shape"):
        sc.load(str(f), puzzle=puzzle)
    with pytest.raises(sc.ScenarioError):
        sc.generate(0, 11, False, puzzle)


def test_every_piece_of_the_scenarios_is_reachable_tool_down():
    """PyBullet IK finds a collision-free top grasp and pre-grasp for every piece."""
    w = World("s1_five_pieces")
    try:
        for name in NAMES:
            w.reset(name, 0)
            for pid in w.pieces:
                assert ref.grasp_configs(w, pid) is not None, (name, pid)
    finally:
        w.close()


def test_generate_scenario_script(tmp_path):
    out = tmp_path / "g.yaml"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "generate_scenario"),
        "--seed",
        "4",
        "--pieces",
        "7",
        "--clutter",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=60)
    s = sc.load(str(out))
    assert len(s.pieces) == 7 and s.seed == 4
    bad = subprocess.run(cmd[:-2] + ["--pieces", "0"], capture_output=True, timeout=60)
    assert bad.returncode != 0 and b"pieces" in bad.stderr


@pytest.mark.parametrize("spec", ["x" * 100_000, "s1_five_pieces\x00", "/etc", "/etc/passwd"])
def test_hostile_scenario_names_are_scenario_errors(spec):
    with pytest.raises(sc.ScenarioError) as e:
        sc.load(spec)
    assert len(str(e.value)) < 2000  # a huge name is cut in the message


def test_generated_layouts_by_name(puzzle):
    """``random[-N][-clutter]`` names the generator (the soak's layouts are asked for by name)."""
    assert sc.to_yaml(sc.load("random", 7, puzzle)) == sc.to_yaml(sc.generate(7, 5, False, puzzle))
    ten = sc.load("random-10-clutter", 1000, puzzle)
    assert sc.to_yaml(ten) == sc.to_yaml(sc.generate(1000, 10, True, puzzle))
    assert len(sc.load("random-3", 1, puzzle).pieces) == 3
    with pytest.raises(sc.ScenarioError, match="1..10"):
        sc.load("random-11", 1, puzzle)
    with pytest.raises(sc.ScenarioError, match="unknown scenario"):
        sc.load("random-ten", 1, puzzle)
