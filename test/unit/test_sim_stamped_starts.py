"""sim.trajectory.StampedStarts: goals that share a stamp start in one step and never jump, even
when they arrive after it (a slow sender, or one that read an older clock)."""

import math

import pytest

from dual_arm_htn.sim.trajectory import StampedStarts, StampError


def test_a_goal_without_a_stamp_starts_on_arrival_and_opens_no_sync_window():
    starts = StampedStarts(0.05)
    assert starts.start(0.0, 3.0, 2.0) == 3.0
    assert starts.sync_until == -math.inf


def test_a_late_partner_starts_with_the_goal_that_came_in_time():
    starts = StampedStarts(0.05)
    assert starts.start(10.05, 10.0, 4.0) == 10.05  # in time: at its stamp
    assert starts.start(10.05, 10.08, 4.0) == 10.05  # 30 ms late: in step with the first
    assert starts.sync_until == pytest.approx(10.10)


def test_a_late_pair_starts_from_its_beginning_together_rather_than_jumping():
    starts = StampedStarts(0.05)
    # Both goals come 0.3 s after their stamp: they start when the first arrives, from the start
    # of their trajectories, and the second joins the first.
    assert starts.start(5.05, 5.35, 4.0) == 5.35
    assert starts.start(5.05, 5.36, 4.0) == 5.35
    assert starts.sync_until == pytest.approx(5.40)
    # Another stamp is another motion.
    assert starts.start(9.0, 9.5, 4.0) == 9.5


def test_a_stamp_older_than_the_trajectory_is_refused():
    starts = StampedStarts(0.05)
    with pytest.raises(StampError, match="longer ago than its duration"):
        starts.start(1.0, 4.0, 2.0)


def test_a_reset_forgets_the_starts():
    starts = StampedStarts(0.05)
    assert starts.start(1.0, 1.5, 4.0) == 1.5
    starts.clear()
    assert starts.sync_until == -math.inf
    assert starts.start(1.0, 1.2, 4.0) == 1.2  # the world's time started again: a new motion


def test_old_starts_are_forgotten():
    starts = StampedStarts(0.05)
    starts.start(1.0, 1.0, 4.0)
    starts.start(1.0 + 2 * StampedStarts.MEMORY, 1.0 + 2 * StampedStarts.MEMORY, 4.0)
    assert list(starts._starts) == [1.0 + 2 * StampedStarts.MEMORY]
