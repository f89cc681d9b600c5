"""How many motion queries a move costs: a stop on the way is planned only when its two straight lines
could beat the best way found, and the way chosen is the one the full search finds."""

import random

import numpy as np
import pytest

from dual_arm_htn.htn.geometry import MotionResult
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.htn.realise import VIA_FRACTIONS, _fastest_way, _straight
from dual_arm_htn.profiles import joint_move_time


def _way(a, b, seconds, bend=0.0):
    """A motion from a to b taking ``seconds``, through a mid point moved by ``bend`` off the line."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    mid = (a + b) / 2
    mid[-1] += bend
    points = tuple(
        TrajectoryPoint(tuple(q), (0.0,) * len(a), t)
        for q, t in ((a, 0.0), (mid, seconds / 2), (b, seconds))
    )
    return MotionResult(
        True, "", seconds, Trajectory(tuple(f"j{i}" for i in range(len(a))), points)
    )


def _every_stop(plan, direct, home):
    """The reference answer, without any bound: of the direct way and every way through a stop
    (both legs planned), the first fastest one."""
    start, end = direct.trajectory.start, direct.trajectory.end
    stops = [
        tuple(float(v) for v in np.asarray(base) + f * (np.asarray(home) - np.asarray(base)))
        for base in (start, end)
        for f in VIA_FRACTIONS
    ]
    ways = [[direct]] + [[plan(start, s), plan(s, end)] for s in stops]
    ways = [w for w in ways if all(m.success for m in w)]
    return (
        [direct]
        if _straight(direct.trajectory)
        else min(ways, key=lambda w: sum(m.duration for m in w))
    )


def test_a_detour_barely_slower_than_its_straight_line_asks_for_no_stop():
    """The straight lines through either stop take longer than the detour: no query is made."""
    start, end, home = (1.0, 0.2, 0.0), (0.0, 1.0, 0.3), (0.0, 0.0, 0.0)
    asked = []

    def plan(a, b):
        asked.append((a, b))
        return _way(a, b, joint_move_time(a, b))

    direct = _way(start, end, joint_move_time(start, end) + 0.05, bend=0.01)
    assert _fastest_way(plan, direct, home) == [direct]
    assert asked == []


def test_the_second_move_is_not_asked_when_the_first_leaves_no_time_for_it():
    start, end, home = (2.0, 0.0), (0.0, 2.0), (0.0, 0.0)
    asked = []

    def plan(a, b):
        asked.append((a, b))
        return _way(a, b, 3.0 * joint_move_time(a, b))  # every stop's first leg goes around

    direct = _way(start, end, 5.0, bend=0.5)
    assert _fastest_way(plan, direct, home) == [direct]
    # Each stop's first leg is asked; its second leg is not (it could not make up the time).
    assert len(asked) == 2 * len(VIA_FRACTIONS)
    assert all(np.allclose(a, start) for a, _ in asked)


@pytest.mark.parametrize("seed", range(40))
def test_the_way_chosen_is_the_full_searchs(seed):
    """Random moves and planners whose motions take at least their straight lines (as any motion
    within the joint limits does): the bounded search chooses what planning every stop chooses."""
    rng = random.Random(seed)
    n = rng.choice((2, 7, 14))
    start = tuple(rng.uniform(-2, 2) for _ in range(n))
    end = tuple(rng.uniform(-2, 2) for _ in range(n))
    home = tuple(rng.uniform(-1, 1) for _ in range(n))
    slowdown = {}

    def plan(a, b):
        key = (tuple(np.round(a, 9)), tuple(np.round(b, 9)))
        if key not in slowdown:  # the same question gets the same answer
            slowdown[key] = rng.choice((1.0, 1.0, 1.3, 2.0, None))
        if slowdown[key] is None:
            return MotionResult(False, "collides")
        return _way(a, b, slowdown[key] * joint_move_time(a, b))

    direct = _way(start, end, rng.uniform(1.0, 2.5) * joint_move_time(start, end), bend=0.2)
    got = _fastest_way(plan, direct, home)
    want = _every_stop(plan, direct, home)
    assert [m.duration for m in got] == [m.duration for m in want]
    for g, w in zip(got, want):
        np.testing.assert_allclose(g.trajectory.end, w.trajectory.end)
