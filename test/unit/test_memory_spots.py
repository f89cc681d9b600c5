"""The arms' memory of hidden pieces and where each piece was last seen (no ROS): a remembered blob
that is not where its piece was last seen is an older view, and is not planned with."""

from dual_arm_htn.executive.memory import SPOT_AGREEMENT, SeenBlobs
from dual_arm_htn.perception.book import Observation


def _blob(i, x):
    return {"id": i, "colour": "green", "position": (x, 0.1, 0.7), "area": 0.002, "isolation": 0.2}


def _hidden(joints, spots):
    return {"picker": list(range(len(spots))), "catcher": []}


def _seen_before_a_push():
    seen = SeenBlobs()
    seen.saw(Observation([_blob(1, 0.4), _blob(2, 0.6)], ["1", "2"], ["hexagon"], [[0.9], [0.8]]))
    return seen


def test_a_blob_remembered_elsewhere_than_its_last_spot_is_not_filled_in():
    # Blob 2 was pushed from x 0.6 to 0.68 and seen there by a view this memory did not keep:
    # filling it in from the view before the push would send the grasp to where it no longer is.
    seen = _seen_before_a_push()
    now = Observation([_blob(1, 0.4)], ["1"], ["hexagon"], [[0.9]])
    assert seen.complete(now, ["2"], [(0.68, 0.1, 0.7)], {}, _hidden) is now
    # Within the agreement it is the same view: filled in.
    near = (0.6 + 0.5 * SPOT_AGREEMENT, 0.1, 0.7)
    assert seen.complete(now, ["2"], [near], {}, _hidden).rows == ["1", "2"]


def test_the_latest_view_of_a_blob_is_the_one_filled_in():
    seen = _seen_before_a_push()
    # The view after the arms cleared it shows blob 2 where the push left it.
    seen.saw(Observation([_blob(1, 0.4), _blob(2, 0.68)], ["1", "2"], ["hexagon"], [[0.9], [0.8]]))
    now = Observation([_blob(1, 0.4)], ["1"], ["hexagon"], [[0.9]])
    full = seen.complete(now, ["2"], [(0.68, 0.1, 0.7)], {}, _hidden)
    assert full.rows == ["1", "2"]
    assert full.blobs[1]["position"] == (0.68, 0.1, 0.7)
