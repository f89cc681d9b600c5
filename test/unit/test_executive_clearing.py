"""Which arm clears the ceiling camera's view of the hidden pieces, and how far (no ROS)."""

import numpy as np
import pytest
from _executive_fixtures import FakeGeometry, FakeWorld, blob_at, run_executive

from dual_arm_htn.executive.clearing import candidates, clearing_goal

HOME = {"picker": (0.0,) * 7, "catcher": (0.0,) * 7}
SPOTS = [(0.4, 0.1, 0.7), (0.6, 0.3, 0.7)]


def test_each_arm_goes_only_as_far_as_uncovers_its_spots():
    now = {"picker": (1.0,) * 7, "catcher": (2.0,) * 7}

    def hidden_by(joints, spots):
        # The picker hides spot 0 beyond 0.3 rad, the catcher spot 1 beyond 0.4 rad.
        return {
            "picker": [0] if joints["picker"][0] > 0.3 else [],
            "catcher": [1] if joints["catcher"][0] > 0.4 else [],
        }

    goal = clearing_goal(now, HOME, SPOTS, hidden_by)
    np.testing.assert_allclose(goal["picker"], 0.25)  # 3/4 of its way
    np.testing.assert_allclose(goal["catcher"], 0.0)  # all the way: 0.75 would still hide


def test_an_arm_that_hides_nothing_stays():
    now = {"picker": (1.0,) * 7, "catcher": (2.0,) * 7}
    goal = clearing_goal(
        now,
        HOME,
        SPOTS,
        lambda j, s: {"picker": [0] if j["picker"][0] > 0.8 else [], "catcher": []},
    )
    np.testing.assert_allclose(goal["catcher"], 2.0)
    # A fifth of its way uncovers: no further (a quarter was the nearest point once).
    np.testing.assert_allclose(goal["picker"], 0.8)


def test_nothing_predicted_means_no_partial_clearing():
    now = {"picker": (1.0,) * 7, "catcher": (2.0,) * 7}
    # No arm hides the spots: the pieces are not where they were, only home tells.
    assert clearing_goal(now, HOME, SPOTS, lambda j, s: {"picker": [], "catcher": []}) is None
    assert clearing_goal(now, HOME, SPOTS, lambda j, s: None) is None
    assert clearing_goal(now, HOME, [], lambda j, s: {"picker": [0], "catcher": []}) is None


def test_a_turn_of_one_joint_clears_when_it_is_cheaper_than_the_way_home():
    """The picker hides spot 0 until its base joint has turned 0.14 rad either way, or until its
    elbow is within 0.2 rad of home: a turn of the base joint alone changes no joint more than
    0.15 rad, the way home all of the elbow's 1.2 rad. With nudges the turn is taken; without,
    the whole way home."""
    now = {"picker": (0.0, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0), "catcher": (0.0,) * 7}

    def hidden_by(joints, spots):
        q = joints["picker"]
        return {"picker": [0] if abs(q[0]) < 0.14 and q[3] > 0.2 else [], "catcher": []}

    goal = clearing_goal(now, HOME, SPOTS, hidden_by, nudges=(0.1, 0.15, 0.2))
    np.testing.assert_allclose(goal["picker"], (0.15, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(goal["catcher"], 0.0)
    old = clearing_goal(now, HOME, SPOTS, hidden_by)
    np.testing.assert_allclose(old["picker"], 0.0)  # 0.75 of the way still hides: home


def test_a_turn_that_would_hide_a_piece_in_view_is_not_taken():
    """As before, the base joint turned 0.15 rad uncovers spot 0, but turned +0.15 the picker
    would hide spot 1, a piece in view now (``keep``): the turn the other way is taken."""
    now = {"picker": (0.0, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0), "catcher": (0.0,) * 7}

    def hidden_by(joints, spots):
        q = joints["picker"]
        out = []
        for i, s in enumerate(spots):
            if np.allclose(s, SPOTS[0]) and abs(q[0]) < 0.14 and q[3] > 0.2:
                out.append(i)
            if np.allclose(s, SPOTS[1]) and q[0] > 0.12:
                out.append(i)
        return {"picker": out, "catcher": []}

    goal = clearing_goal(now, HOME, SPOTS[:1], hidden_by, nudges=(0.15,), keep=SPOTS[1:])
    np.testing.assert_allclose(goal["picker"], (-0.15, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0))
    free = clearing_goal(now, HOME, SPOTS[:1], hidden_by, nudges=(0.15,))
    np.testing.assert_allclose(free["picker"][0], 0.15)


def test_the_candidates_are_ordered_by_their_largest_joint_change_and_stay_within_limits():
    q0 = (2.55, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # the base joint 0.05 rad from its limit (2.6)
    cands = candidates(q0, (0.0,) * 7, fractions=(0.1, 0.5), nudges=(0.1, 0.3))
    costs = [c for c, _ in cands]
    assert costs == sorted(costs)
    for cost, q in cands:
        assert max(abs(a - b) for a, b in zip(q, q0)) == pytest.approx(cost)
    assert not any(q[0] > 2.55 for _, q in cands)  # no turn past the limit's margin
    assert (0.1, (2.55, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0)) in cands


class LastSpotView:
    """The picker at the insertion pose (every joint 0.2) hides where blob 2 lay, until its
    shoulder (joint 1) has turned 0.12 rad away or its elbow (joint 3) 0.25 rad; and its
    perception predicts so (``hidden_by``)."""

    SPOT = blob_at("2")

    def hides(self, joints, spot):
        q = joints["picker"]
        return abs(q[1] - 0.2) < 0.12 and abs(q[3] - 0.2) < 0.25 and np.allclose(spot, self.SPOT)

    def sees(self, joints, spot):
        return not self.hides(joints, spot)


class LastSpotWorld(FakeWorld):
    def hidden_by(self, joints, spots):
        return {"picker": [i for i, s in enumerate(spots) if self.view.hides(joints, s)]}


def test_the_look_at_the_end_of_a_run_turns_one_joint_only_as_far_as_uncovers_the_spot():
    """The last piece's spot is hidden when it is released: nothing is left to plan, so the look
    that confirms it is in takes the cheapest move that uncovers the spot, the shoulder turned by
    0.15 rad (a tenth of the way home would turn the elbow by 0.27 rad)."""
    w = LastSpotWorld()
    w.view = LastSpotView()
    res, w, events = run_executive("D", examine=False, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    assert any("looking from home" in e[2] for e in events), events
    last = [t for t in w.trajectories if len(t.joint_names) == 14][-1]
    moved = np.abs(np.asarray(last.end) - np.asarray(last.points[0].positions))
    np.testing.assert_allclose(moved.max(), 0.15)
    assert int(np.argmax(moved)) == 1 and np.count_nonzero(moved > 1e-9) == 1
