"""The pieces the arms hide, taken as last seen instead of clearing the camera's view (no ROS)."""

import numpy as np
from _executive_fixtures import BOTH, FakeGeometry, FakeWorld, blob_at, run_executive

from dual_arm_htn.executive.memory import SeenBlobs
from dual_arm_htn.perception.book import Observation


class PickerHidesTwo:
    """The picker, where it inserts (joints 0.2), hides the spot of blob 2."""

    def sees(self, joints, spot):
        return not (np.allclose(joints["picker"], 0.2) and np.allclose(spot, blob_at("2")))


class Predicting(FakeWorld):
    """A world whose perception predicts what the picker hides (``hidden_by``), right or wrong."""

    def __init__(self, prediction="right", **kw):
        super().__init__(**kw)
        self.prediction = prediction
        self.predictions = 0

    def hidden_by(self, joints, spots):
        self.predictions += 1
        if self.prediction == "none":
            return None
        if self.prediction == "nothing":
            return {"picker": [], "catcher": []}
        return {
            "picker": [i for i, s in enumerate(spots) if not self.view.sees(joints, s)],
            "catcher": [],
        }


def _clearings(world):
    return [t for t in world.trajectories if tuple(t.joint_names) == BOTH]


def test_a_piece_predicted_hidden_is_planned_as_last_seen_without_clearing():
    w = Predicting()
    w.view = PickerHidesTwo()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    assert sorted(w.inserted) == ["0", "1", "2"] and w.mistakes == 0
    text = [e[2] for e in events]
    assert sum("2 hidden by the arms: as last seen" in t for t in text) == 2, text
    # The one clearing: the last piece went in where the picker hides its spot, and a run is not
    # over until that spot is seen empty.
    assert len(_clearings(w)) == 1
    assert [t for t in text if "camera's view" in t or "from home" in t] == [
        "a released piece's spot was hidden: looking from home",
        "picker out of the camera's view of 1 hidden spot(s)",
    ], text


def test_without_a_sound_prediction_the_arms_clear_the_view():
    for prediction in ("none", "nothing"):
        w = Predicting(prediction)
        w.view = PickerHidesTwo()
        res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
        assert res.solved, res.reason
        assert sorted(w.inserted) == ["0", "1", "2"]
        assert len(_clearings(w)) >= 2, f"{prediction}: the arms clear the view"
        assert not any("as last seen" in e[2] for e in events)


def test_after_a_misfit_the_view_is_cleared():
    # Blob 0 does not go in at its first release: the plan did not end as planned for the world,
    # so what the arms hide is looked at, not remembered.
    w = Predicting(misalign={"0"})
    w.view = PickerHidesTwo()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    assert sorted(w.inserted) == ["0", "1", "2"]


def _blob(i, x, area=0.002, isolation=0.2):
    return {
        "id": i,
        "colour": "green",
        "position": (x, 0.1, 0.7),
        "area": area,
        "isolation": isolation,
    }


def test_fill_adds_rows_and_columns_and_narrows_isolation():
    seen = SeenBlobs()
    seen.saw(
        Observation(
            [_blob(1, 0.4), _blob(2, 0.47), _blob(3, 0.9)],
            ["1", "2", "3"],
            ["hexagon", "square"],
            [[0.9, 0.0], [0.8, 0.0], [0.0, 1.0]],
        )
    )
    # Blob 3 (the only square) hidden too: its colour's column is gone from the view.
    now = Observation([_blob(1, 0.4)], ["1"], ["hexagon"], [[0.9]])
    full = seen.fill(now, ["2", "3", "7"])
    assert full.rows == ["1", "2", "3"] and full.cols == ["hexagon", "square"]
    assert np.allclose(full.S, [[0.9, 0.0], [0.8, 0.0], [0.0, 1.0]])
    r = 1.15 * np.sqrt(0.002 / np.pi)
    assert np.isclose(full.blobs[0]["isolation"], 0.07 - 2 * r)
    assert now.blobs[0]["isolation"] == 0.2, "the view itself is not changed"


def test_complete_needs_known_blobs_and_every_spot_hidden():
    seen = SeenBlobs()
    seen.saw(Observation([_blob(1, 0.4), _blob(2, 0.6)], ["1", "2"], ["hexagon"], [[0.9], [0.8]]))
    now = Observation([_blob(1, 0.4)], ["1"], ["hexagon"], [[0.9]])
    spot = [(0.6, 0.1, 0.7)]
    all_hidden = lambda joints, spots: {"picker": [0], "catcher": []}  # noqa: E731
    assert seen.complete(now, ["2"], spot, {}, all_hidden).rows == ["1", "2"]
    assert seen.complete(now, ["2"], spot, {}, lambda j, s: {"catcher": []}) is now
    assert seen.complete(now, ["2"], spot, {}, None) is now
    assert seen.complete(now, [], [], {}, all_hidden) is now
    new = Observation([_blob(5, 0.4)], ["5"], ["hexagon"], [[0.9]])
    assert seen.complete(new, ["2"], spot, {}, all_hidden) is new, "a blob never seen before"


def test_a_hidden_blob_whose_neighbour_went_in_is_isolated_again():
    seen = SeenBlobs()
    # Blob 2 lay 1 cm from blob 1 (not isolated); blob 1 went in since, blob 3 is far.
    seen.saw(
        Observation(
            [_blob(1, 0.4, isolation=0.01), _blob(2, 0.468, isolation=0.01), _blob(3, 0.9)],
            ["1", "2", "3"],
            ["hexagon"],
            [[0.9], [0.8], [0.7]],
        )
    )
    now = Observation([_blob(3, 0.9)], ["3"], ["hexagon"], [[0.7]])
    full = seen.fill(now, ["2"])
    r = 1.15 * np.sqrt(0.002 / np.pi)
    then, later = 0.068 - 2 * r, 0.432 - 2 * r
    assert np.isclose(full.blobs[1]["isolation"], 0.01 + later - then)
    # Alone on the table: nothing near it at all.
    alone = seen.fill(Observation([], [], ["hexagon"], np.zeros((0, 1))), ["2"])
    assert alone.blobs[0]["isolation"] == float("inf")
