"""The approach above a piece on the table (``table_approach``) apart from the one above the
cavity (``approach``): the grasp's and the push's short straight moves start and end at rest, so a
lower approach over the table is quicker, while the insertion keeps its height over the sphere."""

from __future__ import annotations

import math

import pytest
from _htn_fixtures import PUZZLE, WORLD, three_pieces

from dual_arm_htn.config import ConfigError
from dual_arm_htn.htn import HtnConfig, Planner
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.htn.poses import PUSH_EXITS, Poses

TOP = WORLD["table"]["top_z"]


def test_the_config_sets_a_lower_approach_over_the_table_than_over_the_cavity():
    cfg = HtnConfig.load()
    assert 0.0 < cfg.table_approach < cfg.approach
    with pytest.raises(ConfigError, match="table_approach"):
        HtnConfig.from_dict({"table_approach": -0.01})


def test_grasps_and_pushes_approach_the_table_by_table_approach():
    poses = Poses(PUZZLE, WORLD, approach=0.10, table_approach=0.05)
    state = three_pieces(isolation_2=0.01)
    obj = state.objects["2"]
    shape = state.best_shape("2")
    grasp_z = TOP + PUZZLE.height / 2
    assert math.isclose(poses.pre_grasp(obj, shape).position[2], grasp_z + 0.05)
    stages, _, _ = poses.push_plan(state, "2")
    z = [p.position[2] for p in stages]
    assert math.isclose(z[0], grasp_z + 0.05) and math.isclose(z[3], grasp_z + PUSH_EXITS[0][2])
    assert math.isclose(z[1], grasp_z) and math.isclose(z[2], grasp_z)
    # Over the sphere the insertion keeps ``approach``.
    cavity = poses.cavity_centre()[2] + PUZZLE.height / 2
    assert math.isclose(poses.pre_ungrasp(shape).position[2], cavity + 0.10)


def test_without_table_approach_the_table_is_approached_as_the_cavity():
    poses = Poses(PUZZLE, WORLD, approach=0.08)
    state = three_pieces()
    obj = state.objects["1"]
    z = TOP + PUZZLE.height / 2 + 0.08
    assert math.isclose(poses.pre_grasp(obj, state.best_shape("1")).position[2], z)


def test_a_plan_grasps_from_table_approach_above_the_piece():
    cfg = HtnConfig.load()
    planner = Planner(cfg, LocalGeometry())
    assert planner.poses.table_approach == cfg.table_approach
    kind, pose = planner.poses.target("picker", ("pre-grasp", "1"), three_pieces())
    assert kind == "pose"
    assert math.isclose(pose.position[2], TOP + PUZZLE.height / 2 + cfg.table_approach)
