"""The executive's loop with fake robot, perception and planner: counting, the belief book, and what
a look tells about a release (the gripper never says whether a piece went in)."""

import numpy as np
import pytest
from _executive_fixtures import (
    HOME,
    PICKER,
    SHAPES,
    FakeGeometry,
    FakePlanner,
    FakeWorld,
    InsertShadowView,
    Recorder,
    ShadowView,
    blob_at,
    run_executive,
)

from dual_arm_htn.executive.releases import ReleaseWatch
from dual_arm_htn.executive.runner import Executive, fixed_next
from dual_arm_htn.executive.segments import hold
from dual_arm_htn.htn.plan import Segment
from dual_arm_htn.perception.book import DOUBT, BeliefBook, Observation
from dual_arm_htn.ros.executive_node import ParamError, parse_order


def test_believing_the_ceiling_makes_mistakes_then_recovers():
    res, w, events = run_executive("A", examine=False)
    m = res.metrics
    assert res.solved, res.reason
    assert m.completed and m.error == ""
    assert m.inserted == m.pieces == 3 and sorted(w.inserted) == ["0", "1", "2"]
    assert w.mistakes >= 1  # blob 1 is tried in the hexagon cavity first
    assert m.mistakes is None  # the executive cannot tell a mistake from a misfit
    assert m.replans is None  # automata have no planner to re-plan
    assert any("on the table again" in msg for _, _, msg in events)


def test_examining_replaces_mistakes_by_replans():
    res, w, _ = run_executive("D", examine=True)
    m = res.metrics
    assert res.solved, res.reason
    assert w.mistakes == 0
    assert m.replans >= 1
    assert len(res.replan_times) == m.replans


def test_exec_s_is_the_clock_from_the_start_to_the_end_of_the_run():
    res, w, _ = run_executive("D", examine=True)
    assert res.metrics.exec_s == pytest.approx(w.t - 100.0)
    # 3 pieces, each pick 2 + 0.5, dwell 1, insert 2 + 0.5, plus a repeated examination's
    # insertion after its re-plan.
    assert res.metrics.exec_s >= 3 * 6.0


def test_a_fixed_order_is_followed():
    w = FakeWorld()
    planner = FakePlanner(w, examine=True)
    chosen = []
    plan_next = planner.plan_next

    def recording(state, strategy, pieces=None, rng=None):
        plan = plan_next(state, strategy, pieces, rng)
        if state.holding is None:
            chosen.append(plan.order[0])
        return plan

    planner.plan_next = recording
    res = Executive(w, w, planner, realise=None).run("fake", "D", 0, order=["2", "0", "1"])
    assert res.solved, res.reason
    assert [b for i, b in enumerate(chosen) if b not in chosen[:i]] == ["2", "0", "1"]
    first = planner.states[0]  # every piece on the table, none held
    assert fixed_next(["9", "1"], first) == ["1"]
    assert fixed_next(["9"], first) is None  # not seen under that id: the strategy chooses
    assert fixed_next([], first) is None


def test_the_dwell_is_a_trajectory_that_holds_the_picker_still():
    _, w, _ = run_executive("D", examine=True)
    holds = [t for t in w.trajectories if t.start == t.end and t.duration == 1.0]
    assert holds and all(t.joint_names == PICKER for t in holds)
    t = hold((0.1,) * 7, 2.0)
    assert t.duration == 2.0 and t.start == t.end == (0.1,) * 7
    assert all(v == 0.0 for p in t.points for v in p.velocities)


def test_a_piece_that_did_not_fit_is_seen_again_and_examined():
    # Blob 0 (the triangle, certain from the ceiling) is misaligned at its first release.
    res, w, events = run_executive("C", examine=True, world=FakeWorld(misalign={"0"}, pieces=["0"]))
    assert res.solved, res.reason
    assert w.mistakes == 0 and w.inserted == ["0"]
    assert res.metrics.inserted == 1 and res.metrics.replans == 1
    assert "examine(0" not in res.plans[0]
    again = [e for e in events if e[0] == "replan" and "on the table again" in e[2]]
    assert again and again[0][1] == "0"
    # Next time it is planned, blob 0 must be examined (and then it fits).
    later = [s for s in res.plans if "examine(0" in s]
    assert later, res.plans


def test_a_piece_that_fell_back_where_an_arm_hides_it_is_found_from_home():
    # Blob 0 is misaligned at its first release and falls back where an arm hides it: it is taken
    # as in until, nothing else left, the arms go home and the camera sees it again.
    w = FakeWorld(misalign={"0"})
    w.view = ShadowView()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    assert res.metrics.inserted == 3 and sorted(w.inserted) == ["0", "1", "2"]
    text = [f"{e[1]}: {e[2]}" for e in events]
    hidden = [i for i, t in enumerate(text) if t.startswith("0: ") and "spot is hidden" in t]
    back = [i for i, t in enumerate(text) if t.startswith("0: ") and "on the table again" in t]
    home = [i for i, t in enumerate(text) if "looking from home" in t]
    assert len(hidden) == 2 and len(back) == 1 and len(home) == 2, text
    assert hidden[0] < home[0] < back[0] < hidden[1] < home[1]
    # While it was taken as in, the count said so; found again, it was taken back (the other two
    # went in meanwhile, so it is the third again).
    assert "(1/3)" in text[hidden[0]] and "(3/3)" in text[hidden[1]]
    assert any("0: piece 0 did go in" in t for t in text[home[1] :]), text


def test_a_piece_taken_as_in_is_confirmed_once_the_arms_uncover_its_spot():
    w = FakeWorld()
    w.view = InsertShadowView()
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    text = [f"{e[1]}: {e[2]}" for e in events]
    hidden = next(i for i, t in enumerate(text) if t.startswith("0: ") and "spot is hidden" in t)
    seen = next(i for i, t in enumerate(text) if t.startswith("0: piece 0 did go in"))
    # Confirmed between two steps of the next plan, before that plan's piece is released; no look
    # from home was needed.
    next_release = next(i for i, t in enumerate(text) if i > hidden and "released" in t)
    assert hidden < seen < next_release, text
    assert not any("looking from home" in t for t in text)


def test_observers_hear_every_event_in_order():
    rec = Recorder()
    res, w, _ = run_executive("D", examine=True, observers=[rec])
    assert res.solved, res.reason
    names = [c[0] for c in rec.calls]
    assert names[0] == "observed" and names[-1] == "finished"
    final = rec.calls[-1][1]
    assert final["inserted"] == 3 and final["completed"] is True and final["mistakes"] is None
    opened = 0
    for c in rec.calls:
        opened += {"step_started": 1, "step_finished": -1}.get(c[0], 0)
        assert opened in (0, 1)  # every step that starts finishes before the next starts
    events = [(c[1], c[2]) for c in rec.calls if c[0] == "piece"]
    for blob in ("0", "1", "2"):
        mine = [e for b, e in events if b == blob]
        assert mine.index("picked") < mine.index("released") < mine.index("inserted")
        assert "examined" in mine
    # A failed examination ends its step not ok, and the plan with it.
    assert ("step_finished", "examine", False) in rec.calls


def test_an_unknown_segment_kind_stops_the_run_with_a_reason():
    w = FakeWorld()
    planner = FakePlanner(w, examine=False)
    plan_next = planner.plan_next

    def odd_plan(state, strategy, pieces=None, rng=None):
        plan = plan_next(state, strategy, pieces, rng)
        plan.steps[0].segments.insert(0, Segment("teleport"))
        return plan

    planner.plan_next = odd_plan
    res = Executive(w, w, planner, realise=None).run("fake", "D", 0)
    assert not res.solved and not res.metrics.completed
    assert "unknown segment kind 'teleport'" in res.reason == res.metrics.error
    assert res.metrics.inserted == 0


def test_belief_book_deletes_inserted_columns_and_doubts_failed_releases():
    obs = Observation(
        [{"id": "0"}, {"id": "1"}],
        ["0", "1"],
        list(SHAPES),
        np.array([[0.9, 0.2, 0.3], [0.1, 0.5, 0.7]]),
    )
    book = BeliefBook(examined={"0": {"triangle": 0.1, "octagram": 0.9, "hexagon": 0.2}})
    book.went_in("9", "triangle")
    book.did_not_go_in("1", "hexagon")
    blobs, S = book.similarity(obs)
    assert S["cols"] == ["octagram", "hexagon"]
    data = np.array(S["data"]).reshape(2, 2)
    assert data[0].tolist() == [0.9, 0.2]  # examined row wins over the ceiling's
    assert data[1, 1] == pytest.approx(0.7 * DOUBT)
    assert book.misfits == ["1"]
    book.did_not_go_in("1", "hexagon")
    _, S = book.similarity(obs)
    assert S["data"][3] == pytest.approx(0.7 * DOUBT**2)
    assert [b["id"] for b in blobs] == ["0", "1"]
    # A close look made after the failed releases is believed as it is.
    book.examined["1"] = {"octagram": 0.2, "hexagon": 0.9}
    _, S = book.similarity(obs)
    assert S["data"][3] == pytest.approx(0.9)


class SpotView:
    """Sees everything but the spots listed in ``hidden``."""

    def __init__(self):
        self.hidden = set()

    def __call__(self, spot):
        return tuple(spot) not in self.hidden


def test_release_watch_verdicts():
    view = SpotView()
    watch = ReleaseWatch()
    watch.saw([("1", (0.1, 0.2, 0.7)), ("2", (0.3, 0.2, 0.7)), ("3", (0.5, 0.2, 0.7))])
    view.hidden = {(0.3, 0.2, 0.7), (0.5, 0.2, 0.7)}
    for blob, shape in (("1", "circle"), ("2", "square"), ("3", "cross")):
        watch.released(blob, shape)
    # 1's spot is in view and empty: in; 2 and 3 lie where an arm hides them: taken as in.
    assert watch.settle(["9"], view) == [
        ("1", "circle", "in"),
        ("2", "square", "in?"),
        ("3", "cross", "in?"),
    ]
    assert watch.settle(["9"], view) == []  # still hidden: nothing new
    view.hidden = set()
    # The spots come into view: 2 is gone (confirmed), 3 is on the table after all.
    assert watch.settle(["3", "9"], view) == [("2", "square", "confirmed"), ("3", "cross", "back")]
    assert not watch.pending and not watch.provisional
    watch.released("3", "cross")
    view.hidden = {(0.5, 0.2, 0.7)}
    assert watch.settle(["9"], lambda spot: True) == [("3", "cross", "in")]


def test_the_order_parameter_is_checked():
    assert parse_order("") == [] and parse_order(None) == []
    assert parse_order(" 3, 0,1 ") == ["3", "0", "1"]
    assert parse_order(4) == ["4"]  # roslaunch gives a single id as an int
    for bad in ("1,,2", "1,2,1", ","):
        with pytest.raises(ParamError):
            parse_order(bad)


class ReachShadowView:
    """The picker hides blobs 1 and 2 while it is less than half its way from where it inserts
    (joints 0.2) to home."""

    SPOTS = (blob_at("1"), blob_at("2"))
    INSERTS = np.full(7, 0.2)

    def hides(self, joints, spot):
        way = np.linalg.norm(np.asarray(HOME["picker"]) - self.INSERTS)
        near = np.linalg.norm(np.asarray(joints["picker"]) - self.INSERTS) < 0.5 * way - 1e-9
        return near and any(np.allclose(spot, s) for s in self.SPOTS)

    def sees(self, joints, spot):
        return not self.hides(joints, spot)


class PredictingWorld(FakeWorld):
    """A world whose perception also predicts which arm hides which spot (as the real one does
    from the robot description), and rightly."""

    def hidden_by(self, joints, spots):
        self.predictions = getattr(self, "predictions", 0) + 1
        hidden = [i for i, s in enumerate(spots) if self.view.hides(joints, s)]
        return {"picker": hidden, "catcher": []}


def _clearings(w):
    """The 14-joint trajectories the executive sent (the plans' own are the picker's)."""
    return [t for t in w.trajectories if len(t.joint_names) == 14]


def test_only_the_arm_that_hides_a_piece_moves_and_only_as_far_as_needed():
    w = PredictingWorld(pieces=("0", "1", "2"))
    w.view = ReachShadowView()
    res, w, events = run_executive("D", examine=False, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason and w.predictions > 0
    moves = _clearings(w)
    assert moves, "the picker hid two pieces after the first insertion"
    half = tuple(0.2 + 0.5 * (np.asarray(HOME["picker"]) - 0.2))
    for t in moves:
        # The catcher, which hides nothing, stays; the picker stops half way home.
        np.testing.assert_allclose(t.end[7:], HOME["catcher"])
        np.testing.assert_allclose(t.end[:7], half)
    assert any("picker out of the camera's view of 2 hidden spot(s)" in e[2] for e in events)


def test_without_a_prediction_both_arms_go_home_to_look():
    w = FakeWorld(pieces=("0", "1", "2"))
    w.view = ReachShadowView()
    res, w, events = run_executive("D", examine=False, world=w, geometry=FakeGeometry())
    assert res.solved, res.reason
    moves = _clearings(w)
    assert moves and all(np.allclose(t.end, HOME["picker"] + HOME["catcher"]) for t in moves)
    assert any("arms home to clear the camera's view" in e[2] for e in events)


# A piece taken away behind the robot's back: noticed missing from a view from home, the run goes
# on without it and the record says so (vanished; completed when every other piece went in).
