"""Putting a held piece down to grasp it again (no ROS).

A close look that confirms no shape, followed by an insertion as that look saw it that did not go in,
says the hold itself is wrong (a piece pushed onto its side and grasped so looks like no shape and
fits no cavity, whatever its yaw): inserting it once more would fail the same way. Put down on a free
spot of the table, the piece lies flat again and the next view and grasp start anew
(:meth:`~dual_arm_htn.perception.book.BeliefBook.hold_in_doubt` decides when).

The put-down is the domain's own ``tool_ready`` with a piece in the hand (m11 of Fig. 3: find a free
spot, move the picker above it, release), planned with the strategy's domain so that its motions are
checked like every other plan's.
"""

from __future__ import annotations

import time

from dual_arm_htn.htn import engine
from dual_arm_htn.htn.plan import Plan
from dual_arm_htn.htn.state import State


def put_down_plan(planner, state: State, strategy: str) -> Plan:
    """The plan that puts ``state.holding`` down on a free spot of the table (``tool_ready``).

    :param planner: the HTN planner (``domain(strategy).domain``, ``cfg.max_expansions``).
    :returns: a :class:`~dual_arm_htn.htn.plan.Plan` of the held blob with no shape (``success``
        False with the reason when the put-down cannot be planned).
    """
    held = state.holding
    t0 = time.perf_counter()
    if held is None:
        return Plan(False, "nothing held to put down", strategy)
    res = engine.plan(
        planner.domain(strategy).domain,
        state,
        [("tool_ready",)],
        int(getattr(getattr(planner, "cfg", None), "max_expansions", 20000)),
    )
    dt = time.perf_counter() - t0
    if not res.success:
        return Plan(
            False, f"cannot put {held} down: {res.error}", strategy, [held], tree=res.tree_text()
        )
    for step in res.steps:
        step.piece = step.piece or held
    return Plan(
        True,
        "",
        strategy,
        [held],
        {},
        list(res.steps),
        res.state.cost - state.cost,
        dt,
        res.tree_text(),
        res.state,
    )
