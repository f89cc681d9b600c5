"""Which arm clears the ceiling camera's view of the hidden pieces, and how far (no ROS)."""

import numpy as np

from dual_arm_htn.executive.clearing import clearing_goal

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
