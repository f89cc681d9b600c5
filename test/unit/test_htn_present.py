"""m25/m26: the catcher makes most of its way to the cavity while the picker approaches and picks,
where the full presentation would be in the picker's way (m23 fails), with the in-process geometry.
"""

import dataclasses

import numpy as np
import pytest
from _htn_fixtures import HOME, blob, observation, presenting, three_pieces

from dual_arm_htn.htn import HtnConfig, Planner, State
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.htn.poses import part_way
from dual_arm_htn.profiles import joint_move_time

#: 10 cm approaches over the table and the cavity: the in-process geometry has straight lines only,
#: and the straight line from a lower grasp to a lower insertion pose brushes the sphere.
CFG = dataclasses.replace(HtnConfig.load(), approach=0.10, table_approach=0.10)


def _circle_near_the_catcher():
    """A blue circle the ceiling view is sure of, alone on the table where the picker reaching for
    it stands where the catcher presents the circle's cavity (m23's move has no IK)."""
    blobs = [blob(1, "blue", 0.55, 0.0, 0.2)]
    return State.from_observation(
        blobs, observation(blobs, {"1": dict(circle=0.95, ellipse=0.05)}), HOME
    )


def _planner(without=()):
    planner = Planner(CFG, LocalGeometry())
    methods = planner.domain("F").domain.methods
    methods["piece_handled"] = [(n, m) for n, m in methods["piece_handled"] if n not in without]
    return planner


def test_m25_the_catcher_makes_most_of_its_way_while_the_picker_picks():
    planner = _planner()
    state = _circle_near_the_catcher()
    p = planner.plan_piece(state, "1", "F")
    assert p.success, p.error
    assert "m23 rejected: move_j_both(pre-grasp 1, show-cavity circle)" in p.tree
    assert "<m25>" in p.tree and "<m26/80>" in p.tree and "<m1>" not in p.tree
    assert [s.text() for s in p.steps] == [
        "move_j_both(pre-grasp 1, towards-cavity circle 80)",
        "pick(1)",
        "move_j_both(pre-ungrasp insert-pose circle, show-cavity circle)",
        "insert(1, circle)",
    ]
    # The catcher ends the approach 80 % of its straight joint way from home to the cavity.
    cavity = planner.poses.show_cavity_joints("circle", HOME["catcher"])
    first_end = np.asarray(p.steps[0].segments[-1].trajectory.end[7:])
    np.testing.assert_allclose(first_end, part_way(HOME["catcher"], cavity, 80), atol=1e-6)
    # Its part of the way takes no longer than the picker's approach, so the two-arm move costs
    # what the picker's move alone does.
    picker_end = p.steps[0].segments[-1].trajectory.end[:7]
    assert p.steps[0].cost == pytest.approx(joint_move_time(HOME["picker"], picker_end), abs=0.02)
    assert p.final_state.holding is None and "circle" not in p.final_state.available_shapes
    # After the grasp the insertion move is set by the picker's way, not by the catcher's whole way
    # from home: faster than handling the piece by Fig. 3's m1.
    q = _planner(without=("m25",)).plan_piece(_circle_near_the_catcher(), "1", "F")
    assert q.success and "<m1>" in q.tree
    assert p.total_cost < q.total_cost - 1.0


def test_m26_refuses_a_part_of_the_way_that_outlasts_the_picker_approach():
    """A picker already next to the piece: any part of the catcher's way would make the approach
    longer than the picker's alone, so the piece is handled by m1 (never slower than it)."""
    planner = _planner()
    state = _circle_near_the_catcher()
    pre = planner.poses.target("picker", ("pre-grasp", "1"), state)[1]
    ik = planner.geometry.ik("picker", pre, HOME["picker"], HOME["catcher"])
    assert ik.success, ik.error
    state.joints["picker"] = tuple(np.asarray(ik.joints) + 0.05)
    state.at["picker"] = ("unknown",)
    p = planner.plan_piece(state, "1", "F")
    assert p.success, p.error
    assert "<m1>" in p.tree and "towards-cavity" not in " ".join(s.text() for s in p.steps)
    assert (
        "m25 rejected: move_j_both(pre-grasp 1, towards-cavity circle 80): the catcher's 80 % of"
        " its way" in p.tree
    )
    assert "outlasts the picker's approach" in p.tree


def test_m25_not_for_a_piece_whose_shape_needs_a_look():
    p = Planner(HtnConfig.load(), LocalGeometry()).plan_piece(three_pieces(), "3", "F")
    assert p.success, p.error
    assert "m25 rejected: its shape needs a look first (H(P[3])" in p.tree


@pytest.mark.parametrize("strategy", ["A", "B", "C"])
def test_m25_only_for_the_framework(strategy):
    p = _planner().plan_piece(_circle_near_the_catcher(), "1", strategy)
    assert p.success, p.error
    assert "m25 rejected: strategy moves one arm at a time" in p.tree
    assert "towards-cavity" not in " ".join(s.text() for s in p.steps)


def test_a_two_arm_move_solves_the_catcher_first_when_where_it_is_blocks_the_picker_goal():
    """From the catcher part of the way to the cavity, the picker's insertion pose collides with
    the catcher's sphere where it is, not where it goes: the move solves the catcher's goal first
    and the picker's next to it."""
    planner = _planner()
    state = _circle_near_the_catcher()
    cavity = planner.poses.show_cavity_joints("circle", HOME["catcher"])
    state.joints["catcher"] = part_way(HOME["catcher"], cavity, 80)
    dom = planner.domain("F")
    insert_pose = planner.poses.target("picker", ("pre-ungrasp", "insert-pose", "circle"), state)
    dom.sync_scene(state)
    blocked = planner.geometry.ik(
        "picker", insert_pose[1], state.joints["picker"], state.joints["catcher"]
    )
    assert not blocked.success  # the picker's IK next to where the catcher is fails
    out = dom.op_move_j_both(
        state, ("pre-ungrasp", "insert-pose", "circle"), ("show-cavity", "circle")
    )
    assert not isinstance(out, str), out
    new, step = out
    assert new.at == {
        "picker": ("pre-ungrasp", "insert-pose", "circle"),
        "catcher": ("show-cavity", "circle"),
    }
    assert step.arms == "both" and step.cost > 0.0


def test_m25_not_while_the_catcher_presents_a_cavity():
    """Every cavity is presented with the sphere at the same spot: from a presented cavity the
    catcher's part of the way would leave the sphere where m23 found it in the picker's way."""
    planner = _planner()
    p = planner.plan_piece(presenting(planner, _circle_near_the_catcher()), "1", "F")
    assert "m25 rejected: catcher presenting the square cavity" in p.tree
    assert "towards-cavity" not in " ".join(s.text() for s in p.steps)
