"""A pushed piece seen under a new id afterwards: its old id is not a piece the arms hide (no ROS)."""

import numpy as np
from _executive_fixtures import (
    BOTH,
    PICKER,
    FakeGeometry,
    FakePlanner,
    FakeWorld,
    blob_at,
)

from dual_arm_htn.executive.runner import Executive
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.book import Observation

#: The push ends with the picker lifted above the pushed piece (joints 0.3).
PUSH = Trajectory(
    PICKER,
    (TrajectoryPoint((0.0,) * 7, (0.0,) * 7, 0.0), TrajectoryPoint((0.3,) * 7, (0.0,) * 7, 2.0)),
)


class PushedAway(FakeWorld):
    """Blob 0 pushed goes so far that the tracker calls it blob 5. The picker above it after the
    push hides it; where it inserts (joints 0.2) it hides blob 2. ``hidden_by`` predicts both."""

    def __init__(self):
        super().__init__()
        self.truth["5"] = "triangle"

    def execute(self, traj):
        ok = super().execute(traj)
        if traj is PUSH:
            self.on_table[self.on_table.index("0")] = "5"
        return ok

    def _hidden(self, joints, spot):
        q = joints["picker"]
        return (np.allclose(q, 0.3) and np.allclose(spot, blob_at("5"))) or (
            np.allclose(q, 0.2) and np.allclose(spot, blob_at("2"))
        )

    def observe(self):
        rows = sorted(b for b in self.on_table if not self._hidden(self.q, blob_at(b)))
        table = {
            "0": [0.9, 0.2, 0.2],
            "5": [0.9, 0.2, 0.2],
            "1": [0.2, 0.5, 0.7],
            "2": [0.2, 0.7, 0.5],
        }
        S = np.array([table[r] for r in rows]).reshape(len(rows), 3)
        blobs = [{"id": r, "colour": "green", "position": blob_at(r)} for r in rows]
        return Observation(blobs, rows, ["triangle", "octagram", "hexagon"], S)

    def in_view(self, spot):
        return not self._hidden(self.q, spot)

    def hidden_by(self, joints, spots):
        return {
            "picker": [i for i, s in enumerate(spots) if self._hidden(joints, s)],
            "catcher": [],
        }


class PushesFirst(FakePlanner):
    """Pushes blob 0 in its first plan; then plans as FakePlanner."""

    def plan_next(self, state, strategy, pieces=None, rng=None):
        if self.calls:
            return super().plan_next(state, strategy, pieces, rng)
        self.calls += 1
        step = Step("push", ("0",), "picker", 2.0, "0", [Segment("trajectory", "picker", PUSH)])
        return Plan(True, strategy=strategy, order=["0"], steps=[step], total_cost=2.0)


def _run(world):
    events = []
    ex = Executive(
        world,
        world,
        PushesFirst(world, examine=True, geometry=FakeGeometry()),
        realise=None,
        progress=lambda ph, piece, msg, m: events.append(msg),
    )
    return ex.run("fake", "D", 0), [e for e in events]


def test_a_pushed_piece_under_a_new_id_is_not_looked_for_under_its_old_one():
    res, events = _run(PushedAway())
    assert res.solved, res.reason
    assert res.metrics.pieces == 3 and res.metrics.vanished == []
    # Once seen as blob 5, blob 0 is no piece the arms hide: after the next piece went in with the picker over
    # blob 2, the view is completed with 2 as last seen instead of clearing for 0 and 2.
    assert "2 hidden by the arms: as last seen" in events, events
    assert not any("2 hidden spot(s)" in e for e in events), events


def test_a_pushed_piece_still_hidden_is_looked_for():
    world = PushedAway()
    res, events = _run(world)
    # The view after the push lacks the pushed piece: the picker moves out of the view of its spot.
    cleared = [i for i, t in enumerate(world.trajectories) if tuple(t.joint_names) == BOTH]
    pushed = next(i for i, t in enumerate(world.trajectories) if t is PUSH)
    assert cleared and cleared[0] == pushed + 1, (cleared, pushed)
