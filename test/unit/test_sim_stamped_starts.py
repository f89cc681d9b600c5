"""sim.trajectory.StampedStarts: goals that share a stamp start in one step and never jump, even
when they arrive after it (a slow sender, or one that read an older clock); a partner too late to
join without a jump, or a stamp older than its trajectory, is refused; an arm's second goal with a
stamp it used is a motion of its own."""

import math

import pytest

from dual_arm_htn.sim.trajectory import StampedStarts, StampError


def test_a_goal_without_a_stamp_starts_on_arrival_and_opens_no_sync_window():
    starts = StampedStarts(0.05)
    assert starts.start(0.0, 3.0, 2.0, "picker") == 3.0
    assert starts.sync_until == -math.inf


def test_a_late_partner_starts_with_the_goal_that_came_in_time():
    starts = StampedStarts(0.05)
    assert starts.start(10.05, 10.0, 4.0, "picker") == 10.05  # in time: at its stamp
    assert starts.start(10.05, 10.08, 4.0, "catcher") == 10.05  # 30 ms late: in step with it
    assert starts.sync_until == pytest.approx(10.10)


def test_a_late_pair_starts_from_its_beginning_together_rather_than_jumping():
    starts = StampedStarts(0.05)
    # Both goals come 0.3 s after their stamp: they start when the first arrives, from the start
    # of their trajectories, and the second joins the first.
    assert starts.start(5.05, 5.35, 4.0, "picker") == 5.35
    assert starts.start(5.05, 5.36, 4.0, "catcher") == 5.35
    assert starts.sync_until == pytest.approx(5.40)
    # Another stamp is another motion.
    assert starts.start(9.0, 9.5, 4.0, "picker") == 9.5


def test_a_stamp_older_than_the_trajectory_is_refused():
    starts = StampedStarts(0.05)
    with pytest.raises(StampError, match="longer ago than its duration"):
        starts.start(1.0, 4.0, 2.0, "picker")


def test_a_reset_forgets_the_starts():
    starts = StampedStarts(0.05)
    assert starts.start(1.0, 1.5, 4.0, "picker") == 1.5
    starts.clear()
    assert starts.sync_until == -math.inf
    assert starts.start(1.0, 1.2, 4.0, "catcher") == 1.2  # time started again: a new motion


def test_old_starts_are_forgotten():
    starts = StampedStarts(0.05)
    starts.start(1.0, 1.0, 4.0, "picker")
    starts.start(1.0 + 2 * StampedStarts.MEMORY, 1.0 + 2 * StampedStarts.MEMORY, 4.0, "picker")
    assert list(starts._starts) == [1.0 + 2 * StampedStarts.MEMORY]


def test_a_partner_later_than_the_sync_window_is_refused_not_started_part_way():
    starts = StampedStarts(0.05)
    assert starts.start(10.05, 10.0, 4.0, "picker") == 10.05
    # The catcher's goal comes 0.3 s after the picker's started (a sender descheduled between
    # them): joining would skip 0.3 s of its trajectory (a jump of its reference), starting it
    # from its beginning would leave the two arms out of the step they were checked in.
    with pytest.raises(StampError, match="started 0.300 s ago"):
        starts.start(10.05, 10.35, 4.0, "catcher")


def test_the_same_arm_with_a_stamp_it_used_starts_a_new_motion_not_part_way():
    starts = StampedStarts(0.05)
    # A sender whose clock stood still stamps its next two-arm motion as its last: the picker's
    # new goal starts now from its beginning (not 0.62 s along, with the last one's start), and
    # the catcher's joins this new start.
    assert starts.start(29.05, 29.05, 0.62, "picker") == 29.05
    assert starts.start(29.05, 29.06, 0.62, "catcher") == 29.05
    assert starts.start(29.05, 29.67, 2.74, "picker") == 29.67
    assert starts.start(29.05, 29.68, 2.74, "catcher") == 29.67
