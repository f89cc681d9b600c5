"""The executive's loop (paper §VI): observe -> plan -> execute -> examine -> re-plan, until the puzzle
is done or nothing more can be done; it counts re-plans and measures the run.

The loop talks to small interfaces (:class:`~dual_arm_htn.executive.robot.Robot`,
:class:`~dual_arm_htn.executive.robot.Perception` and the HTN
:class:`~dual_arm_htn.htn.strategies.Planner`), so that it runs without ROS in unit tests; the node
(:mod:`dual_arm_htn.ros.executive_node`) hands it the ROS implementations. What it believes between
observations is its :class:`~dual_arm_htn.perception.book.BeliefBook`; what each segment of a plan
makes the robot do is in :mod:`~dual_arm_htn.executive.segments`, what it learns by looking in
:mod:`~dual_arm_htn.executive.looking`, what it does after a grasp that held nothing in
:mod:`~dual_arm_htn.executive.grasps`; its observers
(:class:`~dual_arm_htn.executive.observer.RunObserver`) hear every event.

Counting, as §VI defines it:

- a *re-plan* is a plan thrown away and computed anew: after a failed examination (the held piece is
  not the expected one), after an execution failure, and after an insertion that did not go in.
  Strategies A and B have no planner, so they report ``None`` (the paper's "-").
- ``plan_s`` is every wall second spent computing plans and motions (HTN planning and, for the
  symbolic steps of A-C, the motion planning done at execution time); ``exec_s`` the simulated
  seconds of execution.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import replace
from typing import Callable, Iterable, List, Optional, Sequence

import numpy as np

from dual_arm_htn.config import load_puzzle, load_world
from dual_arm_htn.executive import grasps, inhand, regrasp
from dual_arm_htn.executive.looking import Looking
from dual_arm_htn.executive.memory import SeenBlobs
from dual_arm_htn.executive.metrics import Metrics, RunResult
from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.executive.releases import ReleaseWatch
from dual_arm_htn.executive.segments import Outcome, PlanContext, SegmentHandlers
from dual_arm_htn.htn import registry
from dual_arm_htn.htn.plan import Plan
from dual_arm_htn.htn.state import State
from dual_arm_htn.perception.book import BeliefBook


class Executive(Looking):
    """Runs one strategy on the current world until the puzzle is done or impossible.

    :param robot: the :class:`~dual_arm_htn.executive.robot.Robot`.
    :param perception: the :class:`~dual_arm_htn.executive.robot.Perception`.
    :param planner: the HTN planner (``plan_next``, ``examination_passes``, ``geometry``).
    :param realise: turns a symbolic step into segments (``dual_arm_htn.htn.realise``).
    :param progress: called with (phase, piece, message, metrics) at every event.
    :param max_rounds: bound on plan-execute rounds (a run never loops for ever).
    :param observers: :class:`~dual_arm_htn.executive.observer.RunObserver` s told of every event.
    """

    def __init__(
        self,
        robot,
        perception,
        planner,
        realise: Callable,
        progress: Optional[Callable[[str, str, str, Metrics], None]] = None,
        max_rounds: int = 60,
        observers: Iterable[RunObserver] = (),
    ):
        self.robot = robot
        self.perception = perception
        self.planner = planner
        self.realise = realise
        self.progress = progress or (lambda *a: None)
        self.max_rounds = max_rounds
        self.observers = list(observers)
        puzzle = load_puzzle()
        shapes = puzzle.shapes
        arms = load_world()["arms"]
        self._home = tuple(arms["picker"]["home"]) + tuple(arms["catcher"]["home"])
        self._home_by_arm = {a: tuple(arms[a]["home"]) for a in ("picker", "catcher")}
        self._symmetry = lambda s: shapes[s].symmetry if s in shapes else 0
        #: colour -> its shapes (a colour has at most that many pieces: Looking's counts).
        self._colour_shapes = {c: tuple(puzzle.shapes_of(c)) for c in puzzle.colours}
        #: The robot's clock when the current run started (s), and the run's metrics so far.
        self.start_time: Optional[float] = None
        self.metrics: Optional[Metrics] = None
        #: Blobs pushed and not seen since under their id (Looking._forget_pushed).
        self._pushed: set = set()
        self.segments = SegmentHandlers(
            robot, perception, planner, self._progress, self._notify, self._symmetry
        )

    def _notify(self, method: str, *args) -> None:
        for o in self.observers:
            getattr(o, method)(*args)

    def _progress(self, phase: str, piece: str, message: str, m: Metrics) -> None:
        """Bring exec_s up to the clock, then report."""
        if self.start_time is not None:
            m.exec_s = self.robot.now() - self.start_time
        self.progress(phase, piece, message, m)

    # ---- the loop --------------------------------------------------------------------------------
    def run(
        self,
        scenario: str,
        strategy: str,
        seed: int = 0,
        in_play: Optional[Sequence[str]] = None,
        order: Sequence[str] = (),
    ) -> RunResult:
        """Solve the puzzle with ``strategy`` ("A".."F"); returns the metrics and why it stopped.

        The metrics being filled are :attr:`metrics` while the run goes on (a caller whose robot
        failed under it can still write them).

        :param in_play: the shapes of the kit (None: every shape of the colours seen).
        :param order: blob ids in the order the pieces are to be handled (an evaluation tool: the
            execution time of one order under the strategy's domain); empty: the strategy
            chooses. A piece not in it (or seen under another id) is left to the strategy.
        """
        wall0 = time.perf_counter()
        self.start_time = self.robot.now()
        # An automaton has no symbolic planner: its re-plans are not counted (paper Table I: "-").
        automaton = registry.get(strategy).automaton
        m = Metrics(scenario, strategy, seed, replans=None if automaton else 0)
        self.metrics = m
        book = BeliefBook(in_play=list(in_play) if in_play is not None else None)
        self._watch = ReleaseWatch()
        #: Blobs seen to have gone in (a view showed their spot empty).
        self._inserted = set()
        #: The last view of every blob, and whether the pieces the arms hide may be taken from it
        #: (the last plan ended as planned: nothing seen went astray).
        self._seen, self._remember = SeenBlobs(), False
        self._pushed = set()
        rng = random.Random(seed)
        result = RunResult(m, False, "")
        obs = self.perception.observe()
        m.pieces = self._pieces_in_view(obs, book)
        self._progress("observe", "", f"{m.pieces} pieces on the table", m)
        holding: Optional[str] = None
        rounds = 0
        while True:
            rounds += 1
            if rounds > self.max_rounds:
                result.reason = f"stopped after {self.max_rounds} rounds"
                break
            if holding is None:
                obs = self._look(m, book, strategy)
            blobs, S = book.similarity(obs, holding)
            self._notify("observed", obs, (S["rows"], S["cols"], _matrix(S)))
            if not S["rows"] and self._watch.provisional:
                obs = self._confirm_from_home(m, book, strategy)
                blobs, S = book.similarity(obs, holding)
                self._notify("observed", obs, (S["rows"], S["cols"], _matrix(S)))
            if not S["rows"]:
                # A piece someone took away is not the robot's to insert (Metrics.vanished).
                result.solved = m.inserted == m.pieces - len(m.vanished)
                result.reason = (
                    "every piece inserted" if result.solved else "no piece left that fits"
                )
                if result.solved and m.vanished:
                    result.reason += f" but {', '.join(m.vanished)}, gone from the table"
                break
            at = {"picker": ("close-look",)} if holding is not None else None
            try:
                state = State.from_observation(
                    blobs, S, self.robot.joints(), holding=holding, at=at
                )
            except ValueError as e:
                result.reason = f"executive: cannot build the planning state: {e}"
                break
            # A piece that did not fit, or whose own ceiling view fits no shape well (its shape in P
            # is what the other rows left it), gets a close look before it is inserted.
            state.must_examine = tuple(
                b for b in dict.fromkeys(book.misfits + book.faint(S)) if b in state.objects
            )
            if holding is not None and holding in book.examined:
                # The close look is the best evidence there is: looking again would see the same, so
                # the re-plan takes its verdict (m14 succeeds for the shape it points to; the book
                # keeps the held row's P on the shape that look saw best, whatever the table rows).
                state.verified[holding] = state.best_shape(holding)
            pieces = fixed_next(order, state)
            if holding is None:
                # After a grasp that closed on nothing, never the same grasp unchanged (grasps.py).
                choice = grasps.next_candidates(
                    book,
                    {b: state.objects[b].position for b in state.pieces()},
                    pieces,
                    merged=grasps.merged_blobs(blobs),
                )
                if choice.stop:
                    result.reason = choice.stop
                    self._progress("failed", "", choice.stop, m)
                    break
                if choice.note:
                    self._progress("plan", "", choice.note, m)
                pieces = choice.pieces
                for b in choice.push:
                    state.objects[b] = replace(state.objects[b], isolation=0.0)
            t0 = time.perf_counter()
            plan: Plan = self._plan(state, strategy, pieces, rng, book, m)
            dt = time.perf_counter() - t0
            m.plan_s += dt
            if holding is not None:
                result.replan_times.append(dt)
            result.trees.append(plan.tree)
            if not plan.success:
                result.reason = f"htn_planner: no plan: {plan.error}"
                self._progress("failed", "", result.reason, m)
                break
            result.plans.append(plan.text())
            self._notify("planned", plan)
            piece = plan.order[0] if plan.order else ""
            self._progress(
                "plan",
                piece,
                f"plan {', '.join(plan.order)}: {len(plan.steps)} steps, "
                f"expected {plan.total_cost:.1f} s, planned in {dt * 1000:.0f} ms",
                m,
            )
            outcome = self._execute(plan, state, book, m)
            holding = outcome.holding
            # After a push only the pushed piece went elsewhere (the push sweeps past the others).
            self._remember = outcome.kind == "done" or (
                outcome.kind == "look" and bool(self._pushed)
            )
            if outcome.kind == "error":
                result.reason = outcome.message
                self._progress("failed", piece, outcome.message, m)
                break
            if outcome.kind == "look":
                self._progress("observe", piece, outcome.message, m)
                continue
            if outcome.kind == "replan":
                self._replanned(m, piece, outcome.message)
                continue
            self._progress("execute", piece, outcome.message, m)
        m.wall_s = time.perf_counter() - wall0
        m.exec_s = self.robot.now() - self.start_time
        m.completed = result.solved
        m.error = "" if result.solved else result.reason
        self._notify("finished", m.as_dict())
        return result

    def _plan(self, state: State, strategy: str, pieces, rng, book: BeliefBook, m: Metrics) -> Plan:
        """The next plan: the planner's, or putting the held piece down when its hold is in doubt
        (:mod:`~dual_arm_htn.executive.regrasp`; if that cannot be planned, the planner's)."""
        held = state.holding
        if held is not None and book.hold_in_doubt(held):
            seen = book.close_best(held)
            why = (
                f"its close look saw it best as {seen}, no longer in play"
                if book.look_fits_no_shape(held)
                else "it fitted no cavity as its close look saw it and that look confirms no shape"
            )
            book.put_down(held)
            plan = regrasp.put_down_plan(self.planner, state, strategy)
            if plan.success:
                self._progress("plan", held, f"{held}: {why}: putting it down to grasp it again", m)
                return plan
            self._progress("plan", held, plan.error, m)
        return self.planner.plan_next(state, strategy, pieces=pieces, rng=rng)

    def _replanned(self, m: Metrics, piece: str, why: str) -> None:
        if m.replans is not None:
            m.replans += 1
        self._progress("replan", piece, why, m)

    # ---- executing one plan ------------------------------------------------------------------------
    def _execute(self, plan: Plan, state: State, book: BeliefBook, m: Metrics) -> Outcome:
        ctx = PlanContext(plan, state, book, m, state.holding)
        try:
            return self._run_plan(ctx)
        finally:
            # Whatever ended the plan, the pieces it let go at the sphere are looked for next.
            for blob, shape in ctx.released:
                self._watch.released(blob, shape)

    def _run_plan(self, ctx: PlanContext) -> Outcome:
        plan, book = ctx.plan, ctx.book
        if ctx.holding is not None and ctx.holding in book.in_hand:
            out = self._correct_held(ctx)
            if out is not None:
                return out
        for index, step in enumerate(plan.steps):
            self._notify("step_started", plan, index)
            out = self._run_step(ctx, step)
            self._notify("step_finished", plan, index, out is None)
            if out is not None:
                return out
            if self._watch.provisional:
                self._peek(ctx)
            if step.op == "push":
                self._pushed.add(step.piece)
                self._expect_pushed(ctx.state, step.piece)
                self._notify("piece", step.piece, "pushed")
                # The plan predicted where the push leaves the piece; the world decides. Look again
                # before grasping (a planned observation, not a re-plan).
                return Outcome("look", f"pushed {step.piece}: observe again", ctx.holding)
        let_go = ", ".join(f"{blob} at the {shape} cavity" for blob, shape in ctx.released)
        put = [s.piece for s in plan.steps if s.op == "release"]
        if put and not let_go:
            return Outcome("done", f"put {', '.join(put)} down on the table", ctx.holding)
        return Outcome("done", f"released {let_go or 'nothing'}", ctx.holding)

    def _run_step(self, ctx: PlanContext, step) -> Optional[Outcome]:
        """Realise a symbolic step (A-C), then run its segments in order."""
        if ctx.holding is None:
            ctx.wrist_offset = 0.0  # let go: the wrist's turn no longer aligns anything
        if step.symbolic:
            t0 = time.perf_counter()
            try:
                step, note = inhand.realise_turned(
                    self.realise,
                    step,
                    self.robot.joints(),
                    self.planner.geometry,
                    ctx.wrist_offset,
                )
            except Exception as e:  # noqa: BLE001 - any geometry failure aborts this plan only
                return Outcome(
                    "replan", f"motion_planner: cannot realise {step.text()}: {e}", ctx.holding
                )
            finally:
                ctx.metrics.plan_s += time.perf_counter() - t0
            if note:
                self._progress("execute", ctx.holding or "", note, ctx.metrics)
        for seg in step.segments:
            out = self.segments.run(ctx, step, seg)
            if out is not None:
                if seg.kind == "gripper" and seg.command == "close" and out.kind == "replan":
                    self._grasped_nothing(ctx, step.piece)
                return out
        return None

    def _expect_pushed(self, state: State, blob: str) -> None:
        """Where the push the plan made of ``blob`` from ``state`` leaves it (its direction and
        distance, the planner's ``push_plan``) is where the next views look for it: the arm that
        hides that spot moves out of the view as far as uncovers it."""
        poses = getattr(self.planner, "poses", None)
        obj = state.objects.get(blob)
        if poses is None or obj is None or blob not in self._watch.seen_at:
            return
        try:
            _, direction, dist = poses.push_plan(state, blob)
        except (KeyError, ValueError):
            return  # no push of it from this state: where it was seen is all there is
        x, y, z = self._watch.seen_at[blob]
        self._watch.seen_at[blob] = (x + direction[0] * dist, y + direction[1] * dist, z)

    def _grasped_nothing(self, ctx: PlanContext, blob: str) -> None:
        """A grasp of ``blob`` closed on nothing: book where (the next plans change something
        before grasping there again, grasps.py) and open the fingers for the next grasp."""
        obj = ctx.state.objects.get(blob)
        if obj is not None:
            ctx.book.grasped_nothing(blob, obj.position)
        g = self.robot.gripper("open")
        if not g.success:
            self._progress(
                "execute", blob, f"opening the empty gripper failed: {g.error}", ctx.metrics
            )

    def _correct_held(self, ctx: PlanContext) -> Optional[Outcome]:
        """Before a plan that inserts a held piece without examining it (after a close look that
        saw another shape than it examined): turn the wrist by that view's in-hand yaw
        (executive/inhand.py). None to go on, or the outcome of a failed turn."""
        plan, held = ctx.plan, ctx.holding
        if any(g.kind == "examine" and g.blob == held for s in plan.steps for g in s.segments):
            return None  # the plan looks again; its own examination corrects
        shape = plan.shapes.get(held, "")
        look, view_yaw = ctx.book.in_hand[held]
        if ctx.book.look_fits_no_shape(held):
            # The view's yaw was measured for a shape no longer in play, not for the one inserted.
            view_yaw = math.nan
        corr, turn = inhand.correct_held_plan(
            plan, look, view_yaw, self.robot.joints()["picker"], self._symmetry(shape)
        )
        failed = self.segments.turn_wrist(ctx, turn, held)
        if failed is None:
            ctx.wrist_offset += corr.delta
            self._progress(
                "examine", held, f"held {held} as {shape or '?'}: {corr.note}", ctx.metrics
            )
        return failed


def _matrix(S: dict):
    """A LabeledMatrix-like dict's data as a rows x cols array."""
    return np.asarray(S["data"], dtype=float).reshape(len(S["rows"]), len(S["cols"]))


def fixed_next(order: Sequence[str], state: State) -> Optional[List[str]]:
    """The candidates of the next plan when the order of the pieces is fixed: the first piece of
    ``order`` still to insert; None (the strategy chooses) without an order, while a piece is held
    (the planner goes on with it) or when none of its pieces is left."""
    if not order or state.holding is not None:
        return None
    left = set(state.pieces())
    nxt = [b for b in order if b in left]
    return nxt[:1] or None
