"""Pushes (htn.poses.Poses.push_plan) in a crowded layout: a push must not leave the piece beside
another one. In scenario 2's grid (pieces 10 cm apart in x, 12 cm in y, outlines about 5 cm apart)
a piece seen a little under ``isolation_min`` from its row neighbour was pushed sideways towards
the next row: once 1.5 cm from a piece there, then, pushed again, against another, where the two
looked like one blob to the ceiling camera and every grasp closed on the gap between them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _htn_fixtures import HOME, PUZZLE, WORLD, observation

from dual_arm_htn.htn import HtnConfig, Planner, State
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.htn.poses import FINGER_OFFSET, Poses, _segment_distance

GRID = [(0.36 + 0.10 * (i % 4), 0.10 + 0.12 * (i // 4)) for i in range(10)]
COLOURS = ["green", "green", "green", "red", "red", "red", "blue", "blue", "yellow", "yellow"]


#: A piece's footprint as the ceiling camera measured them in scenario 2 (m^2).
AREA = 0.0014


def blob(i, colour, x, y, isolation):
    """A Blob-like dict."""
    return dict(
        id=str(i), colour=colour, position=(x, y, 0.70), yaw=0.0, area=AREA, isolation=isolation
    )


def grid_state(moved: dict, isolation: dict) -> State:
    """Scenario 2's layout with some pieces moved and some isolations as seen."""
    blobs, rows = [], {}
    for i, (x, y) in enumerate(GRID):
        x, y = moved.get(i, (x, y))
        blobs.append(blob(i, COLOURS[i], x, y, isolation.get(i, 0.056)))
        shapes = [s for s in PUZZLE.shape_names if PUZZLE.shapes[s].colour == COLOURS[i]]
        rows[str(i)] = {s: 0.5 for s in shapes}
    return State.from_observation(blobs, observation(blobs, rows), HOME)


def outline_gaps(state: State, blob_id: str, end) -> float:
    """The pushed piece's outline at ``end`` to the nearest other outline (m)."""
    r = state.objects[blob_id].radius
    return min(
        float(np.linalg.norm(np.array(o.position[:2]) - end)) - o.radius - r
        for b, o in state.objects.items()
        if b != blob_id
    )


@pytest.fixture
def poses():
    return Poses(PUZZLE, WORLD, isolation_min=0.05, push_margin=0.02)


@pytest.fixture(scope="module")
def planner():
    return Planner(HtnConfig.load(), LocalGeometry())


CROWDED = [
    {},  # the grid as laid out: piece 5's row neighbours 10 cm away
    {5: (0.467, 0.141)},  # where the first sideways push left it, 1.5 cm from piece 1
    {5: (0.43, 0.22)},  # nearer its row neighbour
]


@pytest.mark.parametrize("moved", CROWDED)
def test_a_push_gives_the_piece_more_room_or_is_not_made(poses, moved):
    state = grid_state(moved, {5: 0.015})
    stages, direction, dist = poses.push_plan(state, "5")
    p = np.array(state.objects["5"].position[:2])
    before = outline_gaps(state, "5", p)
    if dist == 0.0:
        assert not poses.push_helps(state, "5")
        return
    end = p + direction * dist
    assert math.isclose(float(np.linalg.norm(direction)), 1.0, abs_tol=1e-9)
    assert outline_gaps(state, "5", end) > before
    # Both fingers sweep past every other piece from the descent to the end of the push.
    tcp0 = np.array(stages[1].position[:2])
    tcp1 = np.array(stages[2].position[:2])
    for b, o in state.objects.items():
        if b == "5":
            continue
        for off in (-FINGER_OFFSET, FINGER_OFFSET):
            gap = _segment_distance(tcp0 + direction * off, tcp1 + direction * off, o.position[:2])
            assert gap > o.radius, (b, off, gap)


def test_a_piece_at_a_gap_is_pushed_into_it(poses):
    # Piece 5 7 cm from piece 4: a push back towards its place gives it room.
    state = grid_state({5: (0.43, 0.22)}, {5: 0.015})
    assert poses.push_helps(state, "5")


@pytest.mark.parametrize("strategy", ["A", "F"])
def test_a_piece_no_push_helps_is_grasped_as_it_lies(planner, strategy):
    # The grid as laid out, piece 5 seen a little under isolation_min: no push gives it more
    # room, so neither the automaton nor the HTN pushes it (both did: it ended beside piece 1).
    state = grid_state({}, {5: 0.045})
    plan = planner.plan_next(state, strategy, pieces=["5"])
    assert plan.success, plan.error
    ops = [s.op for s in plan.steps]
    assert "push" not in ops and "pick" in ops


def test_a_sideways_push_with_room_is_kept(poses):
    # Two pieces alone on the table: the sideways push (the finger cannot get between them) has
    # room at its end, as before.
    blobs = [
        blob(1, "blue", 0.45, 0.20, 0.01),
        blob(2, "blue", 0.45 + 0.07, 0.20, 0.01),
    ]
    rows = {"1": dict(circle=0.9, ellipse=0.1), "2": dict(circle=0.1, ellipse=0.9)}
    state = State.from_observation(blobs, observation(blobs, rows), HOME)
    _stages, direction, _dist = poses.push_plan(state, "1")
    assert abs(float(direction[0])) < 1e-9 and abs(abs(float(direction[1])) - 1.0) < 1e-9
