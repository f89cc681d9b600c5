"""A piece taken away or seen merged with a neighbour, with the executive's fakes (no ROS): the run
goes on without a piece that is gone, and the record says so; a grasp that holds nothing is not
repeated unchanged."""

import numpy as np
from _executive_fixtures import FakeGeometry, FakePlanner, FakeWorld, run_executive

from dual_arm_htn.executive.grasps import MAX_EMPTY_GRASPS, merged_blobs, next_candidates
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.executive.releases import ReleaseWatch
from dual_arm_htn.executive.robot import GripperOutcome
from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.perception.book import BeliefBook, Observation


class TakenAwayWorld(FakeWorld):
    """Once the first piece is in, someone takes ``gone`` off the table."""

    def __init__(self, gone="2", **kw):
        super().__init__(**kw)
        self.gone = gone

    def gripper(self, command):
        out = super().gripper(command)
        if self.inserted and self.gone in self.on_table and self.gone != self.target:
            self.on_table.remove(self.gone)
        return out


def test_a_piece_taken_away_is_left_out_and_the_run_completes():
    w = TakenAwayWorld()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    m = res.metrics
    assert res.solved, res.reason
    assert m.completed and m.error == ""
    assert m.vanished == ["2"] and m.pieces == 3 and m.inserted == 2
    assert sorted(w.inserted) == ["0", "1"] and w.mistakes == 0
    assert m.as_dict()["vanished"] == ["2"]
    assert any(piece == "2" and "gone from the table" in msg for _, piece, msg in events), events
    assert "gone from the table" in res.reason


def test_nothing_vanishes_in_an_undisturbed_run():
    res, _, _ = run_executive("D", examine=True)
    assert res.solved and res.metrics.vanished == []


class ComingApartWorld(FakeWorld):
    """Blobs 0 and 2 lie so close that the camera sees one blob (0) until the first piece is in."""

    def observe(self):
        obs = super().observe()
        if self.inserted or "2" not in obs.rows:
            return obs
        keep = [i for i, r in enumerate(obs.rows) if r != "2"]
        return Observation(
            [obs.blobs[i] for i in keep], [obs.rows[i] for i in keep], obs.cols, obs.S[keep]
        )


def test_pieces_seen_as_one_blob_at_first_are_counted_once_apart():
    res, w, _ = run_executive("D", examine=True, world=ComingApartWorld(), geometry=FakeGeometry())
    m = res.metrics
    assert sorted(w.inserted) == ["0", "1", "2"]
    assert res.solved, res.reason
    assert m.completed and m.pieces == m.inserted == 3 and m.vanished == []


class MergedWorld(FakeWorld):
    """Once the first piece is in, blob 2 is seen as part of blob 1 (a blob near 2's spot) while
    blob 1 lies on the table."""

    def observe(self):
        obs = super().observe()
        if not self.inserted or "2" not in obs.rows or "1" not in obs.rows:
            return obs
        keep = [i for i, r in enumerate(obs.rows) if r != "2"]
        blobs = [dict(obs.blobs[i]) for i in keep]
        for b in blobs:
            if b["id"] == "1":
                b["position"] = (0.5, 0.17, 0.7)  # 3 cm from where blob 2 lay
        return Observation(blobs, [obs.rows[i] for i in keep], obs.cols, obs.S[keep])


def test_a_piece_seen_as_part_of_a_neighbour_has_not_vanished():
    res, w, _ = run_executive("D", examine=True, world=MergedWorld(), geometry=FakeGeometry())
    m = res.metrics
    assert m.vanished == []
    assert sorted(w.inserted) == ["0", "1", "2"] and m.completed and m.inserted == m.pieces == 3


class EmptyGraspWorld(FakeWorld):
    """The camera sees blob 0 where no piece can be grasped (two pieces seen as one blob, its centre
    between them): every grasp there closes on nothing. Records every gripper command."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.commands = []

    def gripper(self, command):
        self.commands.append((command, self.target))
        if command == "close" and self.target == "0":
            self.t += 0.5
            return GripperOutcome(True, holding=False)
        return super().gripper(command)


def test_a_grasp_that_holds_nothing_is_not_repeated_unchanged():
    """The other pieces go first; the empty blob is tried at most MAX_EMPTY_GRASPS times where it
    lies (the fingers opened after each), then the run ends saying why, long before its rounds."""
    w = EmptyGraspWorld()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    closes = [t for c, t in w.commands if c == "close"]
    assert sorted(w.inserted) == ["1", "2"] and w.mistakes == 0
    assert closes.count("0") == MAX_EMPTY_GRASPS, closes
    # The first empty grasp is followed by the other pieces, not by the same grasp.
    assert closes[0] == "0" and closes[1] != "0"
    # Each empty grasp is followed by opening the fingers.
    for i, (c, t) in enumerate(w.commands):
        if c == "close" and t == "0":
            assert w.commands[i + 1][0] == "open"
    assert not res.solved and "closed on nothing" in res.reason, res.reason
    assert "rounds" not in res.reason


def test_a_piece_more_than_counted_that_goes_in_is_counted():
    """Two pieces were seen as one blob at the start (9 counted of 10) and the tenth went in where
    the arms hid its spot: the count follows the insertions, and the run is complete."""
    w = FakeWorld(pieces=("0",))
    ex = Executive(w, w, FakePlanner(w, True), realise=None)
    ex._watch, ex._inserted = ReleaseWatch(), set()
    m = Metrics("fake", "D", 0, inserted=9, pieces=9)
    ex._watch.released("10", "square")
    ex._settle(Observation([], [], list(w.truth.values()), np.zeros((0, 3))), m, BeliefBook())
    assert m.inserted == 10 and m.pieces == 10


def test_a_blob_perception_sees_as_pieces_that_touch_waits_for_the_others_then_a_push():
    book = BeliefBook()
    spots = {"3": (0.5, 0.2, 0.7), "4": (0.3, 0.1, 0.7)}
    assert merged_blobs([{"id": 3, "merged": True}, {"id": 4}]) == {"3"}
    first = next_candidates(book, spots, None, merged={"3"})
    assert first.pieces == ["4"] and not first.stop
    alone = next_candidates(book, {"3": spots["3"]}, None, merged={"3"})
    assert alone.pieces == ["3"] and alone.push == ["3"]
    book.grasped_nothing("3", spots["3"])
    assert next_candidates(book, {"3": spots["3"]}, None, merged={"3"}).stop
