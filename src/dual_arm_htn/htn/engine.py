"""A small HTN engine: SHOP-style total-order forward decomposition with backtracking and a trace.

Why not GTPyhop: GTPyhop keeps its domain and verbosity in module globals (unsafe with rospy's
threaded service callbacks, and two planners could not coexist in one process), has no notion of
operator cost, and records no decomposition tree with the reasons methods were rejected. This engine
is about 150 lines and does exactly what the paper's §III describes:

- a task is ``(name, *args)``; it is *primitive* when the domain has an operator of that name,
  otherwise *compound* and decomposed by the domain's methods for that name, tried in order;
- an operator is ``fn(state, *args) -> (new_state, step)`` or a string (why it does not apply);
  it must not mutate ``state`` (copy it);
- a method is ``fn(state, *args) -> list of tasks`` (possibly empty: the task is already achieved) or
  a string (why it is rejected); it never mutates the state;
- tasks are achieved in order; when a later task fails, the engine backtracks into the next method of
  the most recent compound task (full chronological backtracking);
- the cost of a plan is ``state.cost`` after the last operator (the operators add their own cost).

The engine keeps no state between calls: one :class:`Domain` per planner object, and :func:`plan` can
run concurrently on different states.

Example::

    >>> d = Domain()
    >>> d.operator("inc", lambda s, n: ({"v": s["v"] + n}, f"inc {n}"))
    >>> d.method("twice", "m1", lambda s, n: [("inc", n), ("inc", n)])
    >>> r = plan(d, {"v": 0}, [("twice", 2)])
    >>> r.success, r.state["v"], r.steps
    (True, 4, ['inc 2', 'inc 2'])
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

Task = Tuple[Any, ...]
OperatorFn = Callable[..., Any]
MethodFn = Callable[..., Any]


class Domain:
    """Operators and methods by task name (one instance per planner; no globals)."""

    def __init__(self) -> None:
        self.operators: Dict[str, OperatorFn] = {}
        self.methods: Dict[str, List[Tuple[str, MethodFn]]] = {}

    def operator(self, name: str, fn: OperatorFn) -> None:
        """Declare a primitive task ``name`` achieved by ``fn``."""
        if name in self.methods:
            raise ValueError(f"{name!r} is already a compound task")
        self.operators[name] = fn

    def method(self, task: str, name: str, fn: MethodFn) -> None:
        """Append a method ``name`` (e.g. "m17") for the compound task ``task``."""
        if task in self.operators:
            raise ValueError(f"{task!r} is a primitive task")
        self.methods.setdefault(task, []).append((name, fn))


@dataclass
class Node:
    """A node of the decomposition tree: a task, the method that decomposed it, its children, and the
    notes of rejected methods."""

    task: Task
    method: str = ""
    children: List["Node"] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)
    cost: Optional[float] = None
    primitive: bool = False

    def text(self, indent: int = 0) -> str:
        """The subtree as indented text."""
        pad = "  " * indent
        label = task_text(self.task)
        if self.primitive:
            head = f"{pad}{label}" + (f"  [{self.cost:.2f} s]" if self.cost is not None else "")
        else:
            head = f"{pad}{label}  <{self.method or 'FAILED'}{' (empty)' if self.method and not self.children else ''}>"
        lines = [head]
        lines += [f"{pad}  x {n}" for n in self.notes]
        lines += [c.text(indent + 1) for c in self.children]
        return "\n".join(lines)


def task_text(task: Task) -> str:
    """``name(arg, ...)`` with tuples (pose ids) written with spaces."""
    args = [" ".join(map(str, a)) if isinstance(a, tuple) else str(a) for a in task[1:]]
    return f"{task[0]}({', '.join(args)})"


@dataclass
class Result:
    """The outcome of :func:`plan`.

    :ivar success: a decomposition into applicable operators was found.
    :ivar state: the state after the last step (the initial state on failure).
    :ivar steps: what the operators returned as steps, in order.
    :ivar tree: the root nodes (one per top-level task).
    :ivar error: the last failure reason when ``success`` is False.
    :ivar expansions: number of method/operator applications tried (search effort).
    """

    success: bool
    state: Any
    steps: List[Any]
    tree: List[Node]
    error: str = ""
    expansions: int = 0

    def tree_text(self) -> str:
        """The decomposition tree of the whole plan as text."""
        return "\n".join(n.text() for n in self.tree)


class _Fail:
    __slots__ = ("reason",)

    def __init__(self, reason: str):
        self.reason = reason


def plan(domain: Domain, state: Any, tasks: Sequence[Task], max_expansions: int = 100000) -> Result:
    """Decompose ``tasks`` (in order) from ``state``.

    :param domain: the operators and methods.
    :param state: the initial state (not mutated).
    :param tasks: the top-level tasks.
    :param max_expansions: bound on the search effort (a failure beyond it).
    :returns: a :class:`Result`; the tree of a failed search keeps the notes of what was rejected.
    """
    roots = [Node(tuple(t)) for t in tasks]
    counter = [0]
    out = _seek(domain, state, [(n.task, n) for n in roots], counter, max_expansions)
    if isinstance(out, _Fail):
        return Result(False, state, [], roots, out.reason, counter[0])
    final, steps = out
    return Result(True, final, steps, roots, "", counter[0])


#: Bound on the decomposition depth (one level per task taken off the agenda, so it stays well inside
#: Python's recursion limit): deeper means methods that decompose into themselves.
MAX_DEPTH = 600


def _seek(
    domain: Domain,
    state: Any,
    todo: List[Tuple[Task, Node]],
    counter: List[int],
    limit: int,
    depth: int = 0,
):
    """Achieve ``todo`` in order; returns (state, steps) or a :class:`_Fail`."""
    if not todo:
        return state, []
    if depth > MAX_DEPTH:
        return _Fail(
            f"decomposition deeper than {MAX_DEPTH} at {task_text(todo[0][0])}: a method loop?"
        )
    (task, node), rest = todo[0], todo[1:]
    counter[0] += 1
    if counter[0] > limit:
        return _Fail(f"search bound of {limit} expansions reached")
    name, args = task[0], task[1:]
    if name in domain.operators:
        node.primitive = True
        out = domain.operators[name](state, *args)
        if isinstance(out, str):
            node.notes = [f"not applicable: {out}"]
            return _Fail(f"{task_text(task)}: {out}")
        new_state, step = out
        node.cost = getattr(new_state, "cost", 0.0) - getattr(state, "cost", 0.0)
        node.notes = []
        tail = _seek(domain, new_state, rest, counter, limit, depth + 1)
        if isinstance(tail, _Fail):
            return tail
        return tail[0], [step] + tail[1]
    if name not in domain.methods:
        return _Fail(f"unknown task {name!r}")
    node.notes = []
    # The reported failure is that of the first applicable method (the preferred decomposition);
    # the notes keep every method's reason.
    first: Optional[_Fail] = None
    rejected = []
    for mname, fn in domain.methods[name]:
        sub = fn(state, *args)
        if isinstance(sub, str):
            node.notes.append(f"{mname} rejected: {sub}")
            rejected.append(f"{mname}: {sub}")
            continue
        children = [Node(tuple(t)) for t in sub]
        node.method, node.children = mname, children
        out = _seek(
            domain, state, [(c.task, c) for c in children] + rest, counter, limit, depth + 1
        )
        if not isinstance(out, _Fail):
            return out
        node.notes.append(f"{mname} rejected: {out.reason}")
        node.method, node.children = "", []
        first = first or out
    if first is not None:
        return first
    return _Fail(f"{task_text(task)}: no method applies ({'; '.join(rejected)})")
