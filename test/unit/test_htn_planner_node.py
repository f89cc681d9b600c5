"""The htn_planner node's inputs without a master: the kit parameter and the joint states."""

import pytest

from dual_arm_htn.config import ConfigError, load_puzzle
from dual_arm_htn.ros import htn_planner_node
from dual_arm_htn.ros.htn_planner_node import arm_joints, read_params
from dual_arm_htn.ros.kit import parse_kit
from dual_arm_htn.wam import joint_names

SHAPES = load_puzzle().shape_names


@pytest.mark.parametrize(
    "value",
    [
        ["hexagon", "circle", "triangle"],
        "hexagon, circle,triangle",
        ("triangle", "hexagon", "circle"),
    ],
)
def test_kit_is_a_list_or_a_comma_separated_string_in_the_puzzles_order(value):
    kit = parse_kit(value, SHAPES)
    assert sorted(kit) == ["circle", "hexagon", "triangle"]
    assert kit == [s for s in SHAPES if s in kit]


@pytest.mark.parametrize("value", [None, "", " , ", []])
def test_no_kit_means_every_shape(value):
    assert parse_kit(value, SHAPES) is None


def test_bad_kit_is_a_clear_error():
    with pytest.raises(ConfigError, match="unknown shape.*dodecagon"):
        parse_kit("hexagon,dodecagon", SHAPES)
    with pytest.raises(ConfigError, match="list of shape names"):
        parse_kit(5, SHAPES)


def test_joint_states_give_each_arm_whose_seven_joints_they_name():
    both = list(joint_names("both"))
    got = arm_joints(list(reversed(both)), list(reversed(range(14))))
    assert got == {"picker": list(range(7)), "catcher": list(range(7, 14))}
    assert arm_joints(list(joint_names("catcher")), range(7)) == {"catcher": list(range(7))}
    # An arm with a joint missing is not taken.
    assert arm_joints(both[:13], range(13)) == {"picker": list(range(7))}


def test_node_params_keep_the_waits_apart_from_the_planners(monkeypatch):
    """timeout, startup_timeout and reconnect are the node's (reconnect 0: no wait for a respawned
    server); the rest goes to the planner's config; a bad value is a clear error."""
    given = {"timeout": 5, "reconnect": 0, "examine": {"min_sim": 0.7}}
    monkeypatch.setattr(htn_planner_node.rospy, "get_param", lambda name, default=None: given)
    p = read_params()
    assert (p["timeout"], p["startup_timeout"], p["reconnect"]) == (5.0, 60.0, 0.0)
    assert p["cfg"].min_sim == 0.7
    given = {"reconnect": -1}
    with pytest.raises(ConfigError, match="reconnect"):
        read_params()
    given = {"timeout": 0}
    with pytest.raises(ConfigError, match="timeout"):
        read_params()
