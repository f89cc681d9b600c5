"""The domain of Fig. 3 with the in-process geometry: dual-arm alternatives, push, examine, insert."""

import dataclasses

import numpy as np
import pytest
from _htn_fixtures import (
    HOME,
    ScriptedGeometry,
    at_home,
    blob,
    observation,
    presenting,
    three_pieces,
)

from dual_arm_htn.htn import HtnConfig, Planner, State
from dual_arm_htn.htn.local_geometry import LocalGeometry

COLLISION = "picker_link_6 collides with catcher_sphere"


@pytest.fixture(scope="module")
def planner():
    return Planner(HtnConfig.load(), LocalGeometry())


def ops(plan):
    return [s.op for s in plan.steps]


def test_m17_both_arms_at_once_when_free(planner):
    p = planner.plan_piece(three_pieces(), "4", "F")
    assert p.success, p.error
    assert "move_j_both" in ops(p)
    assert "<m17>" in p.tree
    both = next(s for s in p.steps if s.op == "move_j_both")
    traj = both.segments[0].trajectory
    assert len(traj.joint_names) == 14 and both.arms == "both"
    # The cost is the trajectory duration, and the total the sum of the steps.
    assert both.cost == pytest.approx(traj.duration)
    assert p.total_cost == pytest.approx(sum(s.cost for s in p.steps))


def test_m18_via_home_when_the_direct_dual_move_collides():
    def refuse(arm, start, goal):
        if arm != "both":
            return ""
        going_home = (
            goal is not None and at_home(goal[:7], "picker") and at_home(goal[7:], "catcher")
        )
        from_home = at_home(start[:7], "picker") and at_home(start[7:], "catcher")
        if not going_home and not from_home:
            return COLLISION
        return ""

    planner = Planner(HtnConfig.load(), ScriptedGeometry(refuse))
    # The catcher still shows the previous piece's cavity (m18 needs both arms away from home).
    p = planner.plan_piece(presenting(planner, three_pieces()), "1", "F")
    assert p.success, p.error
    assert (
        f"m17 rejected: move_j_both(pre-ungrasp insert-pose circle, show-cavity circle): motion/plan both: {COLLISION}"
        in p.tree
    )
    assert "<m18>" in p.tree
    texts = [s.text() for s in p.steps]
    i = texts.index("move_j_both(home, home)")
    assert texts[i + 1] == "move_j_both(pre-ungrasp insert-pose circle, show-cavity circle)"


def test_one_arm_at_a_time_when_no_dual_move_is_possible():
    planner = Planner(
        HtnConfig.load(), ScriptedGeometry(lambda arm, s, g: COLLISION if arm == "both" else "")
    )
    p = planner.plan_piece(three_pieces(), "1", "F")
    assert p.success, p.error
    assert "move_j_both" not in ops(p)
    assert "m17 rejected" in p.tree and "m18 rejected" in p.tree and "<m19>" in p.tree
    texts = [s.text() for s in p.steps]
    assert (
        texts.index("move_j_one(catcher, show-cavity circle)")
        < texts.index("move_j_one(picker, pre-ungrasp insert-pose circle)")
        < texts.index("insert(1, circle)")
    )


def test_push_only_when_not_isolated(planner):
    crowded = three_pieces(isolation_2=0.01)
    p = planner.plan_piece(crowded, "2", "F")
    assert p.success, p.error
    assert ops(p)[:3] == ["move_j_one", "push", "move_j_one"]
    assert "m4 rejected: isolation 0.010 m" in p.tree
    # The push moved the piece before the grasp: the pre-grasp is over the new position (from the
    # push's end, table_approach above the table, the in-process geometry's straight lines may go
    # by home).
    push = p.steps[1]
    pre = next(s for s in p.steps[2:] if s.op == "move_j_one" and s.args[1] != "home")
    assert pre.text() == "move_j_one(picker, pre-grasp 2)"
    assert push.spec["items"][0][1][-1].position != crowded.objects["2"].position
    assert "push" not in ops(planner.plan_piece(crowded, "1", "F"))
    assert "push" not in ops(planner.plan_piece(three_pieces(), "2", "F"))


def test_examine_only_when_needed(planner):
    s = three_pieces()
    clear = planner.plan_piece(s, "1", "F")
    assert "examine" not in ops(clear) and "<m14 (empty)>" in clear.tree
    ambiguous = planner.plan_piece(s, "3", "F")
    assert "examine" in ops(ambiguous)
    assert "m14 rejected" in ambiguous.tree
    ex = next(st for st in ambiguous.steps if st.op == "examine")
    kinds = [seg.kind for seg in ex.segments]
    assert kinds == ["dwell", "examine"] and ex.segments[1].blob == "3"
    assert ex.segments[1].shape == s.best_shape("3")
    # The step before the examination brought the picker to the close-look pose.
    i = ambiguous.steps.index(ex)
    assert ambiguous.steps[i - 1].args == ("picker", "close-look")


def test_insert_deletes_row_and_column_and_rescales(planner):
    s = three_pieces()
    p = planner.plan_piece(s, "2", "F")
    after = p.final_state
    assert "2" not in after.belief.rows and "ellipse" not in after.available_shapes
    assert after.holding is None and "2" not in after.objects and after.inserted == ("2",)
    assert np.allclose(after.P.sum(axis=1), 1.0)
    # The input state is untouched.
    assert "2" in s.belief.rows and "ellipse" in s.available_shapes


def test_replan_while_holding_continues_from_the_grasp(planner):
    blobs = [blob(3, "yellow", 0.65, 0.12), blob(4, "yellow", 0.42, 0.33)]
    # The ceiling view said pentagon; the close view of the held piece 3 says sector.
    rows = {"3": dict(pentagon=0.02, sector=0.98), "4": dict(pentagon=0.60, sector=0.20)}
    close_look = planner.geometry.ik("picker", planner.poses.close_look(), HOME["picker"]).joints
    s = State.from_observation(
        blobs,
        observation(blobs, rows),
        {"picker": close_look, "catcher": HOME["catcher"]},
        holding="3",
        at={"picker": ("close-look",)},
    )
    p = planner.plan_next(s, "F")
    assert p.success, p.error
    assert p.order == ["3"] and p.shapes["3"] == "sector"
    assert "<m2 (empty)>" in p.tree
    assert "pick" not in ops(p) and "examine" not in ops(p)
    assert p.steps[-1].text() == "insert(3, sector)"


def test_put_down_another_held_piece_first(planner):
    close_look = planner.geometry.ik("picker", planner.poses.close_look(), HOME["picker"]).joints
    s = three_pieces()
    s.joints["picker"] = close_look
    s.holding, s.tool_status, s.at["picker"] = "3", "closed", ("close-look",)
    p = planner.plan_piece(s, "1", "F")
    assert p.success, p.error
    assert "<m11>" in p.tree
    o = ops(p)
    assert o.index("find_location") < o.index("release") < o.index("pick")


def _one_clear_circle(x, y):
    """A blue circle the ceiling view is sure of, alone on the table at (x, y)."""
    blobs = [blob(1, "blue", x, y, 0.2)]
    return State.from_observation(
        blobs, observation(blobs, {"1": dict(circle=0.95, ellipse=0.05)}), HOME
    )


def test_m23_catcher_presents_while_the_picker_picks():
    """A piece certain without a look: the catcher goes to the cavity during the picker's approach,
    so after the grasp only the picker moves; cheaper than handling the piece by Fig. 3's m1.

    With 10 cm approaches over the table and the cavity: the in-process geometry has straight lines
    only, and the straight line from a lower grasp to a lower insertion pose brushes the sphere
    (the motion planner goes round).
    """
    cfg = dataclasses.replace(HtnConfig.load(), approach=0.10, table_approach=0.10)
    p = Planner(cfg, LocalGeometry()).plan_piece(_one_clear_circle(0.3, 0.3), "1", "F")
    assert p.success, p.error
    assert "<m23>" in p.tree and "<m1>" not in p.tree
    assert [s.text() for s in p.steps] == [
        "move_j_both(pre-grasp 1, show-cavity circle)",
        "pick(1)",
        "move_j_one(picker, pre-ungrasp insert-pose circle)",
        "insert(1, circle)",
    ]
    assert p.final_state.holding is None and "circle" not in p.final_state.available_shapes
    assert p.total_cost == pytest.approx(sum(s.cost for s in p.steps))
    # The same piece by m1 alone (m23 taken out of the domain): the catcher moves only after the
    # grasp, and the piece takes longer.
    without = Planner(cfg, LocalGeometry())
    methods = without.domain("F").domain.methods
    methods["piece_handled"] = [(n, m) for n, m in methods["piece_handled"] if n != "m23"]
    q = without.plan_piece(_one_clear_circle(0.3, 0.3), "1", "F")
    assert q.success and "<m1>" in q.tree
    assert p.total_cost < q.total_cost


def test_m23_not_for_a_piece_whose_shape_needs_a_look(planner):
    p = planner.plan_piece(three_pieces(), "3", "F")
    assert p.success, p.error
    assert "m23 rejected: its shape needs a look first (H(P[3])" in p.tree
    assert "examine(3, pentagon)" in [s.text() for s in p.steps]


def test_m23_falls_back_to_m1_when_its_motions_fail(planner):
    # Here the picker's direct way from the grasp to the cavity crosses the presented sphere.
    p = planner.plan_piece(three_pieces(), "1", "F")
    assert p.success, p.error
    assert "m23 rejected: move_j_one(picker, pre-ungrasp insert-pose circle)" in p.tree
    assert "<m1>" in p.tree


@pytest.mark.parametrize("strategy", ["A", "B", "C"])
def test_m23_only_for_the_framework(planner, strategy):
    p = planner.plan_piece(_one_clear_circle(0.3, 0.3), "1", strategy)
    assert p.success, p.error
    assert "m23 rejected: strategy moves one arm at a time" in p.tree
    assert "move_j_both" not in [s.op for s in p.steps]


def _catcher_presenting(planner, shape="square"):
    """three_pieces() with the catcher still showing ``shape``'s cavity."""
    return presenting(planner, three_pieces(), shape)


def _without_m23(planner):
    methods = planner.domain("F").domain.methods
    methods["piece_handled"] = [(n, m) for n, m in methods["piece_handled"] if n != "m23"]
    return planner


def test_m24_the_catcher_backs_off_half_way_while_the_picker_approaches():
    # The picker alone cannot reach the piece past the presented sphere (m7, m8 refused).
    planner = _without_m23(
        Planner(
            HtnConfig.load(), ScriptedGeometry(lambda a, s, g: COLLISION if a == "picker" else "")
        )
    )
    s = _catcher_presenting(planner)
    start = np.asarray(s.joints["catcher"])
    p = planner.plan_piece(s, "1", "F")
    assert p.success, p.error
    assert "m7 rejected" in p.tree and "m8 rejected" in p.tree and "<m24>" in p.tree
    first = p.steps[0]
    assert first.text() == "move_j_both(pre-grasp 1, aside 50)"
    end = np.asarray(first.segments[-1].trajectory.end[7:])
    assert np.allclose(end, (start + np.asarray(HOME["catcher"])) / 2, atol=1e-6)


@pytest.mark.parametrize("strategy", ["A", "B", "C"])
def test_m24_only_for_the_framework(planner, strategy):
    s = three_pieces()
    s.at["catcher"] = ("show-cavity", "square")
    s.joints = {"picker": None, "catcher": None}
    p = planner.plan_piece(s, "1", strategy)
    assert "aside" not in " ".join(st.text() for st in p.steps)


# ---- a move is the motion the geometry answers (htn/realise.py) --------------------------------


def test_a_move_is_the_one_motion_the_geometry_answers():
    """The motion planner answers the fastest way it finds (out of the way and back through a
    rounded corner included): a move step carries that one motion, costed as its duration, and
    plans nothing else."""
    from dual_arm_htn.htn.geometry import MotionResult
    from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
    from dual_arm_htn.htn.realise import run_spec

    start, goal = tuple(np.asarray(HOME["picker"]) + 0.8), tuple(np.asarray(HOME["picker"]) - 0.8)
    calls = []

    class AroundSomething:
        """Every motion bends off the straight line (on the first joint) and takes 9 s."""

        def plan(self, arm, a, goal=None, goal_poses=None, other_joints=None):
            calls.append((arm, a, goal))
            a, b = np.asarray(a, dtype=float), np.asarray(goal, dtype=float)
            pts = []
            for i in range(5):
                q = a + i / 4 * (b - a)
                q[0] += 0.2 if 0 < i < 4 else 0.0
                pts.append(TrajectoryPoint(tuple(q), (0.0,) * len(q), i / 4 * 9.0))
            traj = Trajectory(tuple(f"j{k}" for k in range(len(a))), tuple(pts))
            return MotionResult(True, "", traj.duration, traj)

    spec = {"kind": "move", "targets": {"picker": ("joints", goal)}}
    out = run_spec(spec, {"picker": start, "catcher": tuple(HOME["catcher"])}, AroundSomething())
    assert out.success, out.error
    assert [s.kind for s in out.segments] == ["trajectory"] and len(calls) == 1
    assert out.cost == pytest.approx(9.0)
    np.testing.assert_allclose(out.joints["picker"], goal)
