"""A perception that restarts mid-run and is given the run's blob tracks by its client
(:meth:`Perceiver.restore`, what ``perception/restore_tracks`` calls) sees the pieces under the ids
of the run and examines a held piece it never saw, as the perception before it would have."""

import numpy as np
import pytest

from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.perceiver import Perceiver, load_params
from dual_arm_htn.perception.segmentation import PerceptionError

hold_at_close_look = pytest.importorskip("dual_arm_htn.sim.reference").hold_at_close_look


def _view(world, perceiver):
    rgb, depth, K, T = world.render_camera()
    return rgb, depth, Camera(K, T, rgb.shape[1], rgb.shape[0])


def _tracks(obs):
    """What a client keeps of each blob: (id, colour, position, isolation)."""
    return [(b.id, b.colour, tuple(b.position), b.isolation) for b in obs.blobs]


def test_a_restored_perception_keeps_the_run_ids_and_examines_a_held_piece(world):
    world.reset("s1_five_pieces", 0)
    old = Perceiver(load_params(), world.puzzle, world.world_cfg)
    rgb, depth, cam = _view(world, old)
    # Ids a fresh perception would not give: the run has renumbered its pieces.
    old.tracker._next = 7
    old.tracker.tracks.clear()
    first = old.observe(rgb, depth, cam, 1.0)
    ids = {b.id: b.colour for b in first.blobs}
    assert min(ids) >= 7
    held = first.blobs[0]
    truth = world.world_state()["pieces"]
    piece = min(
        truth, key=lambda p: np.linalg.norm(np.asarray(p["position"][:2]) - held.position[:2])
    )
    hold_at_close_look(world, piece["id"], use_arm=False)

    new = Perceiver(load_params(), world.puzzle, world.world_cfg)
    new.restore(_tracks(first))
    rgb, depth, cam = _view(world, new)
    again = new.observe(rgb, depth, cam, 2.0)
    # The pieces still on the table keep their ids; the held one is out of view.
    assert {b.id: b.colour for b in again.blobs} == {i: c for i, c in ids.items() if i != held.id}
    got = new.examine(rgb, depth, cam, held.id)
    old.last = first
    want = old.examine(rgb, depth, cam, held.id)
    assert got.blob.id == held.id
    assert got.belief.best(str(held.id)) == want.belief.best(str(held.id)) == piece["shape"]
    world.reset("s1_five_pieces", 0)


def test_restore_refuses_an_unknown_colour_a_bad_position_or_an_id_twice_changing_nothing():
    p = Perceiver(load_params())
    p.restore([(4, "green", (0.1, 0.2, 0.0), 0.05)])
    for bad in (
        [(1, "purple", (0.0, 0.0, 0.0), 0.0)],
        [(1, "red", (0.0, 0.0, 0.0), 0.0), (1, "blue", (0.3, 0.0, 0.0), 0.0)],
        [(1, "red", (float("nan"), 0.0, 0.0), 0.0)],
    ):
        with pytest.raises(PerceptionError):
            p.restore(bad)
        assert set(p.tracker.tracks) == {4}
    # Empty: every track forgotten (a new run).
    p.restore([])
    assert not p.tracker.tracks and not p.seen
