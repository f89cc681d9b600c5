"""Pieces the ceiling sees badly, with the executive's fakes (no ROS): a piece whose own view fits no
shape is looked at before it is inserted; a piece seen as two blobs is counted once; a missing blob
is gone only when its colour lacks a piece; a hold that proved wrong is put down and made again."""

import numpy as np
from _executive_fixtures import FakeGeometry, FakePlanner, FakeWorld, TippedWorld, run_executive

from dual_arm_htn.executive.memory import SeenBlobs
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.executive.releases import ReleaseWatch
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.perception.book import FAINT, BeliefBook, Observation


class FaintWorld(FakeWorld):
    """Blob 0 (an octagram) and blob 1 (the triangle) are poorly seen from the ceiling (an outline
    cut by a neighbour): neither row fits any shape well, and the scaling hands the triangle to
    blob 0, whose row is the least bad at it."""

    ROWS = {"0": [0.24, 0.04, 0.06], "1": [0.005, 0.07, 0.12], "2": [0.2, 0.7, 0.5]}

    def __init__(self, **kw):
        super().__init__(**kw)
        self.truth = {"0": "octagram", "1": "triangle", "2": "hexagon"}

    def observe(self):
        obs = super().observe()
        S = np.array([self.ROWS[r] for r in obs.rows]).reshape(len(obs.rows), 3)
        return Observation(obs.blobs, obs.rows, obs.cols, S)


def test_a_piece_whose_own_view_fits_no_shape_is_examined_before_its_insertion():
    """Strategy C examines only what it must: the faint rows are among it, so no piece goes into
    another shape's cavity (believing the scaling put blob 0 into the triangle's)."""
    res, w, _ = run_executive("C", examine=True, world=FaintWorld())
    assert w.mistakes == 0, w.inserted
    assert res.solved, res.reason
    assert sorted(w.inserted) == ["0", "1", "2"]


def test_faint_rows_need_more_than_one_possible_shape():
    book = BeliefBook()
    S = {"rows": ["0", "1", "2"], "cols": ["a", "b"], "data": [0.2, 0.05, 0.9, 0.1, 0.1, 0.0]}
    assert book.faint(S) == ["0"]  # 1 is clear; 2 can be one shape only (the kit decides)
    assert FAINT > 0.2
    book.examined["0"] = {"a": 0.2, "b": 0.05}
    assert book.faint(S) == []  # a close look's row is not the ceiling's


class TwoBlobWorld(FakeWorld):
    """Blob 1 is also seen as a second green blob 9 beside it (a piece on its side, two faces)."""

    def observe(self):
        obs = super().observe()
        if "1" not in obs.rows:
            return obs
        blobs = obs.blobs + [{"id": "9", "colour": "green", "position": (0.5, 0.12, 0.7)}]
        S = np.vstack([obs.S, [[0.02, 0.03, 0.02]]])
        return Observation(blobs, obs.rows + ["9"], obs.cols, S)


def _looking(world):
    ex = Executive(world, world, FakePlanner(world, True, FakeGeometry()), realise=None)
    ex._watch, ex._inserted, ex._seen, ex._remember = ReleaseWatch(), set(), SeenBlobs(), False
    return ex


def test_no_more_pieces_are_counted_than_the_kit_has_of_a_colour():
    w = TwoBlobWorld()
    ex = _looking(w)
    m = Metrics("fake", "D", 0, inserted=0, pieces=3)
    ex._look(m, BeliefBook(), "D")
    assert m.pieces == 3  # three green shapes: four green blobs are three pieces
    m0 = Metrics("fake", "D", 0)
    assert ex._pieces_in_view(w.observe(), BeliefBook()) == 3 and m0.pieces == 0


class BlueGoneWorld(FakeWorld):
    """Green blobs 0 and 1 as usual, green blob 2 seen under a new id 7 far from its spot (it was
    moved), and the blue circle 3 taken away."""

    def observe(self):
        blobs = [
            {"id": "0", "colour": "green", "position": (0.5, 0.0, 0.7)},
            {"id": "1", "colour": "green", "position": (0.5, 0.1, 0.7)},
            {"id": "7", "colour": "green", "position": (0.3, -0.3, 0.7)},
        ]
        S = np.array([[0.9, 0.2, 0.2], [0.2, 0.5, 0.7], [0.2, 0.7, 0.5]])
        return Observation(blobs, ["0", "1", "7"], list(self.truth.values()), S)


def test_a_missing_blob_is_gone_only_when_its_colour_lacks_a_piece():
    w = BlueGoneWorld()
    ex = _looking(w)
    ex._watch.saw([("0", (0.5, 0.0, 0.7)), ("1", (0.5, 0.1, 0.7)), ("2", (0.5, 0.2, 0.7))])
    ex._watch.saw([("3", (0.7, 0.2, 0.7))])
    ex._seen.blobs.update({"2": {"id": "2", "colour": "green"}, "3": {"id": "3", "colour": "blue"}})
    m = Metrics("fake", "D", 0, pieces=4)
    ex._look(m, BeliefBook(), "D")
    # Both are missing and far from every blob; only the blue one can be gone (the view shows as
    # many green pieces as there are green shapes).
    assert m.vanished == ["3"]


def test_a_piece_whose_hold_proved_wrong_is_put_down_and_grasped_again():
    """An insertion as the close look saw it did not go in and the next close look confirms no
    shape either: the piece is put down (once) instead of inserted the same way until the run's
    rounds end."""
    w = TippedWorld()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert w.put_downs == ["0"], events
    assert res.solved, res.reason
    assert sorted(w.inserted) == ["0", "1", "2"] and w.mistakes == 0
    assert any("putting it down" in msg for _, _, msg in events)
