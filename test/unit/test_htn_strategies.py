"""Strategies A-F: piece orderings, symbolic vs geometric steps, examinations, realise."""

import random
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from _htn_fixtures import three_pieces

from dual_arm_htn.htn import HtnConfig, Planner, realise, registry
from dual_arm_htn.htn.local_geometry import LocalGeometry


@pytest.fixture(scope="module")
def planner():
    return Planner(HtnConfig.load(), LocalGeometry())


def ops(plan):
    return [s.op for s in plan.steps]


def test_F_takes_the_lowest_y_first(planner):
    s = three_pieces()
    p = planner.plan_next(s, "F")
    assert p.success
    assert p.order == [min(s.pieces(), key=lambda b: s.objects[b].position[1])] == ["3"]
    assert all(not st.symbolic and st.segments for st in p.steps if st.op != "examine")


def test_D_takes_the_cheapest_piece(planner):
    s = three_pieces()
    costs = {b: planner.plan_piece(s, b, "D").total_cost for b in s.pieces()}
    p = planner.plan_next(s, "D")
    assert p.order == [min(costs, key=costs.get)]
    assert p.total_cost == pytest.approx(min(costs.values()))


def test_E_takes_the_first_piece_of_the_cheapest_pair(planner):
    s = three_pieces()
    best = None
    for a in s.pieces():
        pa = planner.plan_piece(s, a, "E")
        for b in pa.final_state.pieces():
            c = pa.total_cost + planner.plan_piece(pa.final_state, b, "E").total_cost
            if best is None or c < best[0] - 1e-9:
                best = (c, a)
    p = planner.plan_next(s, "E")
    assert p.order == [best[1]]
    assert f"pair cost {best[0]:.2f} s" in p.tree


def test_C_symbolic_least_entropy_one_arm_via_home(planner):
    s = three_pieces()
    calls = planner.geometry.misses
    p = planner.plan_next(s, "C")
    assert planner.geometry.misses == calls  # no geometric checks while planning
    assert p.order[0] == min(s.pieces(), key=lambda b: (s.entropy(b), int(b)))
    assert "move_j_both" not in ops(p)
    assert all(st.symbolic for st in p.steps if st.op not in ("find_location",))
    # One arm moves to a pose only from home.
    arm_at = {"picker": "home", "catcher": "home"}
    for st in p.steps:
        if st.op == "move_j_one":
            arm, pose = st.args
            assert pose == "home" or arm_at[arm] == "home", st.text()
            arm_at[arm] = pose
        elif st.op in ("pick", "insert", "push", "release"):
            arm_at["picker"] = "moved"


def test_C_examines_only_the_uncertain_pieces(planner):
    s = three_pieces()
    clear = planner.plan_sequence(s, "C", ["1", "2"])
    assert "examine" not in ops(clear) and clear.order == ["1", "2"]
    assert "examine" in ops(planner.plan_next(s, "C", ["3"]))


def test_A_random_no_examination_and_B_always(planner):
    s = three_pieces()
    a1 = planner.plan_next(s, "A", rng=random.Random(3))
    a2 = planner.plan_next(s, "A", rng=random.Random(3))
    assert a1.order == a2.order
    assert {planner.plan_next(s, "A", rng=random.Random(k)).order[0] for k in range(12)} == set(
        s.pieces()
    )
    assert "examine" not in ops(planner.plan_next(s, "A", ["3"]))
    b = planner.plan_next(s, "B", ["1"])
    assert "examine" in ops(b)
    assert all(st.arms != "both" for st in a1.steps + b.steps)
    # Home between moves: every move to a pose other than home starts from home.
    last = {"picker": "home", "catcher": "home"}
    for st in b.steps:
        if st.op == "move_j_one":
            arm, pose = st.args
            assert pose == "home" or last[arm] == "home"
            last[arm] = pose


def test_realise_makes_a_symbolic_step_concrete(planner):
    s = three_pieces()
    p = planner.plan_next(s, "A", ["1"])
    step = p.steps[0]
    assert step.symbolic and not step.segments
    done = realise(step, s.joints, planner.geometry)
    assert not done.symbolic and done.segments[0].kind == "trajectory"
    assert done.cost == pytest.approx(done.segments[0].trajectory.duration) and done.cost > 0


def test_plan_sequence_covers_every_piece_and_bad_input(planner):
    s = three_pieces()
    p = planner.plan_sequence(s, "C")
    assert p.success and sorted(p.order) == sorted(s.pieces())
    assert not planner.plan_next(s, "Z").success
    bad = planner.plan_next(s, "F", ["99"])
    assert not bad.success and "99" in bad.error


def test_plan_sequence_in_order_keeps_the_given_order_and_chains_the_costs(planner):
    s = three_pieces()
    chosen = planner.plan_sequence(s, "F")
    order = list(reversed(chosen.order))
    assert order != chosen.order
    fixed = planner.plan_sequence(s, "F", order, in_order=True)
    assert fixed.success and fixed.order == order
    # The same as planning each piece in turn from the state the last one predicts.
    cur, cost = s, 0.0
    for b in order:
        p = planner.plan_next(cur, "F", [b])
        cost, cur = cost + p.total_cost, p.final_state
    assert fixed.total_cost == pytest.approx(cost)
    # Without in_order the strategy chooses among the given pieces (F: the lowest y first).
    assert planner.plan_sequence(s, "F", order).order == chosen.order


def test_registry_holds_the_papers_six_strategies():
    assert registry.LETTERS == "ABCDEF"
    assert [s.letter for s in registry.STRATEGIES.values() if s.automaton] == ["A", "B"]
    assert registry.get(" e ").horizon == 2
    assert {s.letter for s in registry.STRATEGIES.values() if s.horizon != 1} == {"E"}
    assert {s.letter: s.order for s in registry.STRATEGIES.values()} == {
        "A": registry.RANDOM,
        "B": registry.RANDOM,
        "C": registry.LEAST_ENTROPY,
        "D": registry.LOWEST_COST,
        "E": registry.LOWEST_COST,
        "F": registry.LOWEST_Y,
    }
    # Only D, E and F check geometry while planning; only B always examines, A never.
    assert [s.letter for s in registry.STRATEGIES.values() if s.options.geometric] == list("DEF")
    assert registry.get("B").options.examine == "always"
    assert registry.get("A").options.examine == "never"
    with pytest.raises(registry.UnknownStrategy, match="A, B, C, D, E, F"):
        registry.get("G")


def test_planner_answers_an_unknown_letter_with_the_registrys_message(planner):
    p = planner.plan_next(three_pieces(), "Z")
    assert not p.success and "use one of A, B, C, D, E, F" in p.error
    # Lower case is the same strategy.
    assert planner.plan_next(three_pieces(), "f").order == ["3"]


ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("launch", sorted(ROOT.glob("launch/**/*.launch*")), ids=lambda p: p.name)
def test_launch_files_document_the_strategy_arg_from_the_registry(launch):
    """A drift guard: every launch file's ``strategy`` argument says what registry.launch_doc()
    says (the doc= attribute cannot import Python)."""
    for arg in ET.parse(launch).getroot().iter("arg"):
        if arg.get("name") == "strategy" and arg.get("doc") is not None:
            assert arg.get("doc") == registry.launch_doc(), launch
