"""The HTN engine: in-order decomposition, method order, backtracking, costs and the trace."""

from dataclasses import dataclass

from dual_arm_htn.htn import engine


@dataclass
class S:
    log: tuple = ()
    cost: float = 0.0
    budget: int = 10


def _domain():
    d = engine.Domain()

    def do(s, name, c, need=0):
        if s.budget < need:
            return f"budget {s.budget} < {need}"
        return S(s.log + (name,), s.cost + c, s.budget - need), name

    d.operator("do", do)
    d.method(
        "job", "cheap", lambda s: [("do", "a", 1.0, 5), ("do", "b", 1.0, 5), ("do", "c", 1.0, 5)]
    )
    d.method("job", "dear", lambda s: [("do", "x", 10.0)])
    d.method("two", "m", lambda s: [("job",), ("do", "z", 0.5)])
    d.method("never", "n1", lambda s: "not today")
    return d


def test_first_method_that_succeeds_in_order():
    r = engine.plan(_domain(), S(budget=15), [("job",)])
    assert r.success
    assert r.steps == ["a", "b", "c"]
    assert r.state.cost == 3.0


def test_backtracks_to_next_method_and_records_why():
    # The cheap method runs out of budget at its third step: the engine backtracks to "dear".
    r = engine.plan(_domain(), S(budget=10), [("job",)])
    assert r.success and r.steps == ["x"] and r.state.cost == 10.0
    text = r.tree_text()
    assert "cheap rejected: do(c, 1.0, 5): budget 0 < 5" in text
    assert "<dear>" in text


def test_state_is_not_mutated_and_costs_add_up_over_tasks():
    s0 = S(budget=15)
    r = engine.plan(_domain(), s0, [("two",), ("do", "w", 2.0)])
    assert r.success and r.steps == ["a", "b", "c", "z", "w"]
    assert r.state.cost == 5.5
    assert s0.log == () and s0.cost == 0.0


def test_failure_reports_the_rejections():
    r = engine.plan(_domain(), S(), [("never",)])
    assert not r.success
    assert "n1: not today" in r.error
    assert "n1 rejected: not today" in r.tree_text()


def test_empty_decomposition_and_trace_marks_it():
    d = engine.Domain()
    d.method("done", "m0", lambda s: [])
    r = engine.plan(d, S(), [("done",)])
    assert r.success and r.steps == []
    assert "<m0 (empty)>" in r.tree_text()


def test_search_bound():
    d = engine.Domain()
    d.method("loop", "again", lambda s: [("loop",)])
    r = engine.plan(d, S(), [("loop",)], max_expansions=50)
    assert not r.success and "search bound" in r.error
