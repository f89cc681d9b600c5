"""sim.perturb: a piece moved, turned or taken away behind the robot's back, bad changes refused
with the world unchanged."""

import math

import numpy as np
import pytest

from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.perturb import perturb
from dual_arm_htn.transforms import yaw_of_quat


def _poses(world):
    return {pid: world.piece_pose(pid) for pid in world.pieces}


def test_move_and_turn_change_only_that_piece(fresh):
    before = _poses(fresh)
    text = perturb(fresh, "1", "move", dx=0.0, dy=0.06)
    assert "moved" in text
    pos, _ = fresh.piece_pose("1")
    np.testing.assert_allclose(pos[:2], before["1"][0][:2] + [0.0, 0.06], atol=1e-3)
    perturb(fresh, "4", "turn", dyaw=0.5)
    _, q = fresh.piece_pose("4")
    turned = yaw_of_quat(q) - yaw_of_quat(before["4"][1])
    assert math.isclose(math.remainder(turned, 2 * math.pi), 0.5, abs_tol=1e-3)
    for pid in ("0", "2", "3"):
        np.testing.assert_allclose(fresh.piece_pose(pid)[0], before[pid][0], atol=1e-6)


def test_remove_takes_the_piece_out_of_the_world(fresh):
    perturb(fresh, "2", "remove")
    assert "2" not in fresh.pieces
    st = fresh.world_state()
    assert st["removed"] == ["2"] and all(p["id"] != "2" for p in st["pieces"])
    assert st["inserted"] == 0
    fresh.render_camera()  # the picture has no body for it any more, and draws
    fresh.reset("s1_five_pieces", 0)
    assert fresh.world_state()["removed"] == [] and "2" in fresh.pieces


@pytest.mark.parametrize(
    "args, text",
    [
        (("9", "move"), "unknown piece"),
        (("1", "fly"), "unknown action"),
        (("1", "move", float("nan")), "finite"),
        (("1", "move", 1.0), "at most"),
        (("1", "move", 0.5, 0.0), "at most"),
        (("1", "move", 0.3, 0.0), "outside"),
        (("1", "move", -0.12, 0.0), "from piece 0"),  # onto the hexagon next to it
    ],
)
def test_bad_changes_are_refused_and_change_nothing(fresh, args, text):
    before = _poses(fresh)
    with pytest.raises(SimError, match=text):
        perturb(fresh, *args)
    after = _poses(fresh)
    assert set(after) == set(before)
    for pid in before:
        np.testing.assert_allclose(after[pid][0], before[pid][0], atol=1e-9)


def test_a_held_or_inserted_piece_is_refused(fresh):
    fresh.hand.held = "3"  # as after a grasp (the constraint is not needed to refuse)
    try:
        with pytest.raises(SimError, match="in the gripper"):
            perturb(fresh, "3", "remove")
    finally:
        fresh.hand.held = ""
    fresh.pieces["0"].inserted = True
    try:
        with pytest.raises(SimError, match="inserted"):
            perturb(fresh, "0", "turn", dyaw=0.1)
    finally:
        fresh.pieces["0"].inserted = False
