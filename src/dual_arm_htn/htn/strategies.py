"""The planner object the executive and the node use: the strategies of paper §VI (defined in
:mod:`.registry`) over the HTN domain.

- ``random`` (A, B): an automaton applies a fixed operator sequence for a random piece, one arm at a
  time, home between moves (B examines every piece). Steps are symbolic (motions at execution time).
- ``least entropy`` (C): the symbolic HTN (no geometric checks), the first plannable piece in order
  of the entropy of its row of P. Steps are symbolic.
- ``lowest cost`` (D, horizon 1; E, horizon 2): every candidate (E: every ordered pair) planned with
  geometric checks; the first piece of the cheapest.
- ``lowest y`` (F): the HTN with geometric checks, the first plannable piece nearest the catcher.

Each returns the plan of the NEXT piece; when a piece is held (a re-plan after a failed examination)
the next piece is the held one (the plan continues with m2: grasped is empty).
"""

from __future__ import annotations

import math
import random
import threading
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from dual_arm_htn.config import CONFIG_DIR, ConfigError, load_puzzle, load_world, parse_yaml
from dual_arm_htn.htn import engine, registry
from dual_arm_htn.htn.domain import HtnDomain
from dual_arm_htn.htn.geometry import Geometry
from dual_arm_htn.htn.memo import CachedGeometry
from dual_arm_htn.htn.plan import Plan, Step
from dual_arm_htn.htn.poses import Poses
from dual_arm_htn.htn.state import CLOSE_LOOK, HOME, State, examination_passes


@dataclass(frozen=True)
class HtnConfig:
    """Parameters of config/htn.yaml (see the file for units and meaning)."""

    min_sim: float = 0.6
    max_ent: float = 0.5
    gripper_s: float = 0.5
    examine_s: float = 2.0
    symbolic_move_s: float = 0.0
    symbolic_cartesian_s: float = 0.0
    approach: float = 0.10
    table_approach: float = 0.06
    isolation_min: float = 0.05
    push_margin: float = 0.02
    grasp_yaw: float = 0.0
    max_expansions: int = 20000

    @classmethod
    def from_dict(cls, d: Mapping) -> "HtnConfig":
        """From a flat dict (the node's private params); unknown keys and bad values raise.

        :raises ConfigError: unknown key, non-numeric value, or a value out of range.
        """
        known = {f.name: f for f in fields(cls)}
        kw = {}
        for k, v in d.items():
            if k not in known:
                raise ConfigError(f"htn config: unknown parameter {k!r}; known: {sorted(known)}")
            try:
                kw[k] = int(v) if known[k].type in ("int", int) else float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"htn config: {k} must be a number, got {v!r}") from None
        c = cls(**kw)
        for name in ("min_sim", "max_ent"):
            if not 0.0 <= getattr(c, name) <= 1.0:
                raise ConfigError(f"htn config: {name} must be in [0, 1]")
        for name in (
            "gripper_s",
            "examine_s",
            "symbolic_move_s",
            "symbolic_cartesian_s",
            "approach",
            "table_approach",
            "isolation_min",
            "push_margin",
        ):
            if not (getattr(c, name) >= 0.0 and math.isfinite(getattr(c, name))):
                raise ConfigError(f"htn config: {name} must be finite and >= 0")
        if c.max_expansions < 1:
            raise ConfigError("htn config: max_expansions must be >= 1")
        return c

    @classmethod
    def load(cls, path: Optional[Path] = None) -> "HtnConfig":
        """From config/htn.yaml (sections flattened)."""
        with open(path or CONFIG_DIR / "htn.yaml") as f:
            doc = parse_yaml(f) or {}
        flat = {}
        for v in doc.values():
            if isinstance(v, dict):
                flat.update(v)
        return cls.from_dict(flat)


class Planner:
    """One planner: a domain per strategy option set, memoised geometry, the strategies.

    Thread-safe: planning calls are serialised by a lock (the geometry server is one resource).

    :param cfg: thresholds, costs and planner parameters.
    :param geometry: the geometry (wrapped in a :class:`~dual_arm_htn.htn.memo.CachedGeometry`
        unless it is one already): the motion planner's, or the in-process one in tests.
    :param puzzle: config/puzzle.yaml (default: loaded); :param world: config/world.yaml.
    """

    def __init__(
        self,
        cfg: HtnConfig,
        geometry: Geometry,
        puzzle=None,
        world: Optional[dict] = None,
    ):
        self.cfg = cfg
        self.geometry = (
            geometry if isinstance(geometry, CachedGeometry) else CachedGeometry(geometry)
        )
        self.puzzle = puzzle or load_puzzle()
        self.world = world or load_world()
        self.poses = Poses(
            self.puzzle,
            self.world,
            self.cfg.approach,
            self.cfg.grasp_yaw,
            self.cfg.isolation_min,
            self.cfg.push_margin,
            table_approach=self.cfg.table_approach,
            geometry=self.geometry,
        )
        self._domains: Dict[str, HtnDomain] = {}
        self._lock = threading.RLock()
        #: ``lowest cost`` by horizon: one piece (D) or every ordered pair (E).
        self._lowest_cost = {1: self._cheapest, 2: self._pairs}

    def domain(self, strategy: str) -> HtnDomain:
        """The domain bound to a strategy's options (built once per distinct options)."""
        opts = registry.get(strategy).options
        key = repr(opts)
        if key not in self._domains:
            self._domains[key] = HtnDomain(self.cfg, self.poses, self.geometry, opts)
        return self._domains[key]

    def examination_passes(self, belief_or_state, blob: str, shape: str) -> bool:
        """The §V-B examine test with this planner's thresholds (for the executive's check)."""
        return examination_passes(
            belief_or_state, str(blob), shape, self.cfg.min_sim, self.cfg.max_ent
        )[0]

    # ---- one piece ------------------------------------------------------------------------------
    def plan_piece(self, state: State, blob: str, strategy: str = "F") -> Plan:
        """Plan ``piece_handled(blob)`` with the strategy's domain (HTN; strategies C-F)."""
        t0 = time.perf_counter()
        dom = self.domain(strategy)
        res = engine.plan(dom.domain, state, [("piece_handled", blob)], self.cfg.max_expansions)
        return self._result(res, strategy, [blob], state, t0)

    def _result(
        self, res: engine.Result, strategy: str, order: List[str], state: State, t0: float
    ) -> Plan:
        tree = res.tree_text()
        if not res.success:
            return Plan(
                False, res.error, strategy, order, tree=tree, planning_time=time.perf_counter() - t0
            )
        steps = [_with_piece(s, order[0]) for s in res.steps]
        shapes = {b: state.best_shape(b) for b in order if b in state.belief.rows}
        return Plan(
            True,
            "",
            strategy,
            list(order),
            shapes,
            steps,
            res.state.cost - state.cost,
            time.perf_counter() - t0,
            tree,
            res.state,
        )

    # ---- strategies -----------------------------------------------------------------------------
    def plan_next(
        self,
        state: State,
        strategy: str,
        pieces: Optional[Sequence[str]] = None,
        rng: Optional[random.Random] = None,
    ) -> Plan:
        """The plan of the next piece under a strategy.

        :param state: the current state (:meth:`State.from_observation`).
        :param strategy: a letter of :data:`~dual_arm_htn.htn.registry.STRATEGIES`.
        :param pieces: candidate blobs (default: every piece still to insert).
        :param rng: random source of A and B's piece choice (default: seeded 0).
        :returns: a :class:`Plan` (``success`` False with ``error`` when nothing can be planned).
        """
        try:
            chosen = registry.get(strategy)
        except registry.UnknownStrategy as e:
            return Plan(False, str(e), strategy)
        strategy = chosen.letter
        with self._lock:
            t0 = time.perf_counter()
            cands = self._candidates(state, pieces)
            if isinstance(cands, str):
                return Plan(False, cands, strategy)
            if chosen.order == registry.RANDOM:
                plan = self._automaton(state, strategy, cands, rng or random.Random(0))
            elif chosen.order == registry.LOWEST_COST:
                plan = self._lowest_cost[chosen.horizon](state, strategy, cands)
            else:
                key = _ORDER_KEYS[chosen.order]
                plan = self._first_feasible(
                    state, strategy, sorted(cands, key=lambda b: key(state, b))
                )
            plan.planning_time = time.perf_counter() - t0
            return plan

    def plan_sequence(
        self,
        state: State,
        strategy: str,
        pieces: Optional[Sequence[str]] = None,
        rng: Optional[random.Random] = None,
        in_order: bool = False,
    ) -> Plan:
        """Chain :meth:`plan_next` over the predicted states until every candidate is planned (the
        ``htn/plan`` service's answer). Stops at the first piece that cannot be planned.

        :param in_order: plan ``pieces`` in the order given instead of letting the strategy choose
            the next one (an evaluation tool: the cost of one order, e.g. to find the best of all).
        """
        t0 = time.perf_counter()
        rng = rng or random.Random(0)
        total = Plan(True, "", strategy, final_state=state)
        remaining = list(pieces) if pieces else None
        cur = state
        trees = []
        while True:
            if remaining is not None and not remaining:
                break
            cands = self._candidates(cur, remaining[:1] if in_order and remaining else remaining)
            if isinstance(cands, str) or not cands:
                break
            p = self.plan_next(cur, strategy, cands, rng)
            trees.append(p.tree)
            if not p.success:
                total.success = False
                total.error = p.error
                break
            total.steps += p.steps
            total.order += p.order[:1]
            total.shapes.update({k: v for k, v in p.shapes.items() if k in p.order[:1]})
            total.total_cost += sum(s.cost for s in p.steps)
            cur = p.final_state
            if remaining is not None:
                remaining = [b for b in remaining if b not in p.order[:1]]
        total.final_state = cur
        total.tree = "\n".join(trees)
        total.planning_time = time.perf_counter() - t0
        if not total.steps and not total.error:
            total.success, total.error = False, "no piece to plan"
        return total

    def _candidates(self, state: State, pieces: Optional[Sequence[str]]):
        if state.holding is not None:
            return [state.holding]
        avail = state.pieces()
        if pieces:
            bad = [str(b) for b in pieces if str(b) not in avail]
            if bad:
                return f"unknown or already inserted pieces: {', '.join(bad)} (known: {', '.join(avail)})"
            return [str(b) for b in pieces]
        return list(avail)

    def _first_feasible(self, state: State, strategy: str, ordered: List[str]) -> Plan:
        """Plan the pieces in the given order; the first that succeeds (C, F)."""
        failures = []
        for b in ordered:
            p = self.plan_piece(state, b, strategy)
            if p.success:
                if failures:
                    p.tree = "\n".join(failures + [p.tree])
                return p
            failures.append(f"# piece {b} failed: {p.error}\n{p.tree}")
        return Plan(
            False,
            "no piece can be planned: " + "; ".join(f.splitlines()[0] for f in failures),
            strategy,
            tree="\n".join(failures),
        )

    def _cheapest(self, state: State, strategy: str, cands: List[str]) -> Plan:
        """``lowest cost`` over one piece (D): plan every candidate; the cheapest."""
        plans = [self.plan_piece(state, b, strategy) for b in cands]
        ok = [p for p in plans if p.success]
        lines = [
            f"# {strategy}: {p.order[0]}: "
            + (f"cost {p.total_cost:.2f} s" if p.success else f"failed: {p.error}")
            for p in plans
        ]
        if not ok:
            return Plan(False, "no piece can be planned", strategy, tree="\n".join(lines))
        best = min(ok, key=lambda p: (p.total_cost, _num(p.order[0])))
        best.tree = "\n".join(lines + [f"# chosen {best.order[0]}", best.tree])
        return best

    def _pairs(self, state: State, strategy: str, cands: List[str]) -> Plan:
        """``lowest cost`` over two pieces (E): every ordered pair; the first piece of the cheapest."""
        firsts = {b: self.plan_piece(state, b, strategy) for b in cands}
        lines = []
        best, best_cost = None, math.inf
        for a, pa in firsts.items():
            if not pa.success:
                lines.append(f"# {strategy}: {a} first: failed: {pa.error}")
                continue
            rest = [b for b in cands if b != a and b in pa.final_state.pieces()]
            if not rest:
                cost = pa.total_cost
                lines.append(f"# {strategy}: ({a}): {cost:.2f} s")
                if cost < best_cost:
                    best, best_cost = pa, cost
                continue
            for b in rest:
                pb = self.plan_piece(pa.final_state, b, strategy)
                if not pb.success:
                    lines.append(f"# {strategy}: ({a}, {b}): failed: {pb.error}")
                    continue
                cost = pa.total_cost + pb.total_cost
                lines.append(f"# {strategy}: ({a}, {b}): {cost:.2f} s")
                if cost < best_cost - 1e-9:
                    best, best_cost = pa, cost
        if best is None:
            return Plan(False, "no piece can be planned", strategy, tree="\n".join(lines))
        best.tree = "\n".join(
            lines + [f"# chosen {best.order[0]} (pair cost {best_cost:.2f} s)", best.tree]
        )
        return best

    # ---- A and B ------------------------------------------------------------------------------
    def _automaton(self, state: State, strategy: str, cands: List[str], rng: random.Random) -> Plan:
        """``random`` (A, B): a fixed sequence of operators, one arm at a time, home between moves;
        the piece is examined when the strategy always examines (B)."""
        t0 = time.perf_counter()
        dom = self.domain(strategy)
        blob = state.holding if state.holding is not None else rng.choice(sorted(cands, key=_num))
        shape = state.best_shape(blob)
        seq: List[Tuple] = []
        at = dict(state.at)

        def go(arm, pid):
            if at.get(arm) == pid:
                return
            if at.get(arm) != HOME and pid != HOME:
                seq.append(("move_j_one", arm, HOME))
            seq.append(("move_j_one", arm, pid))
            at[arm] = pid

        go("catcher", HOME)
        if state.holding is None:
            go("picker", HOME)
            if state.tool_status != "open":
                seq.append(("open_tool",))
            # A piece no push can give more room is grasped as it lies (a push into a crowd can
            # leave two pieces touching, one blob to the camera, that no grasp can hold).
            if state.objects[blob].isolation < self.cfg.isolation_min and dom.poses.push_helps(
                state, blob
            ):
                go("picker", ("push-stage", blob, 0))
                seq.append(("push", blob))
                at["picker"] = ("push-stage", blob, 3)
                go("picker", HOME)
            go("picker", ("pre-grasp", blob))
            seq.append(("pick", blob))
            at["picker"] = ("post-grasp", blob)
            go("picker", HOME)
        examine = dom.options.examine == "always"
        if examine and state.verified.get(blob) != shape and at.get("picker") != CLOSE_LOOK:
            go("picker", CLOSE_LOOK)
            seq.append(("examine", blob, shape))
        go("picker", HOME)
        go("catcher", ("show-cavity", shape))
        go("picker", ("pre-ungrasp", "insert-pose", shape))
        seq.append(("insert", blob, shape))
        at["picker"] = ("post-insert", shape)
        go("picker", HOME)
        go("catcher", HOME)
        cur, steps, lines = state, [], [f"automaton {strategy}: piece {blob} as {shape}"]
        for task in seq:
            out = dom.domain.operators[task[0]](cur, *task[1:])
            if isinstance(out, str):
                lines.append(f"  {engine.task_text(task)}  x {out}")
                return Plan(
                    False,
                    f"{engine.task_text(task)}: {out}",
                    strategy,
                    [blob],
                    tree="\n".join(lines),
                    planning_time=time.perf_counter() - t0,
                )
            cur, step = out
            lines.append(f"  {engine.task_text(task)}")
            steps.append(_with_piece(step, blob))
        return Plan(
            True,
            "",
            strategy,
            [blob],
            {blob: shape},
            steps,
            cur.cost - state.cost,
            time.perf_counter() - t0,
            "\n".join(lines),
            cur,
        )


def _with_piece(step: Step, blob: str) -> Step:
    step.piece = blob
    return step


def _num(b: str):
    return (0, int(b), "") if str(b).lstrip("-").isdigit() else (1, 0, str(b))


#: The first-feasible orders of the registry: a blob's sort key in a state (ties by blob number).
_ORDER_KEYS = {
    registry.LEAST_ENTROPY: lambda state, b: (state.entropy(b), _num(b)),
    registry.LOWEST_Y: lambda state, b: (state.objects[b].position[1], _num(b)),
}


__all__ = ["HtnConfig", "Planner"]
