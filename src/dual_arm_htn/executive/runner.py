"""The executive's loop (paper §VI): observe -> plan -> execute -> examine -> re-plan, until the puzzle
is done or nothing more can be done; it counts re-plans and measures the run.

The loop talks to small interfaces (:class:`~dual_arm_htn.executive.robot.Robot`,
:class:`~dual_arm_htn.executive.robot.Perception` and the HTN
:class:`~dual_arm_htn.htn.strategies.Planner`), so that it runs without ROS in unit tests; the node
(:mod:`dual_arm_htn.ros.executive_node`) hands it the ROS implementations. What it believes between
observations is its :class:`~dual_arm_htn.perception.book.BeliefBook`; what each segment of a plan
makes the robot do is in :mod:`~dual_arm_htn.executive.segments`; its observers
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
from typing import Callable, Iterable, List, Optional, Sequence

import numpy as np

from dual_arm_htn.config import load_puzzle, load_world
from dual_arm_htn.executive import inhand
from dual_arm_htn.executive.clearing import clearing_goal
from dual_arm_htn.executive.metrics import Metrics, RunResult
from dual_arm_htn.executive.observer import RunObserver
from dual_arm_htn.executive.releases import ReleaseWatch
from dual_arm_htn.executive.segments import Outcome, PlanContext, SegmentHandlers
from dual_arm_htn.htn import registry
from dual_arm_htn.htn.plan import Plan
from dual_arm_htn.htn.state import HOME_TOLERANCE, State
from dual_arm_htn.perception.book import BeliefBook, Observation, blob_id

#: A missing piece is taken as gone only when no blob is seen this near where it lay (m): two
#: pieces a few millimetres apart may be seen as one blob, whose centre is within this of either.
VANISHED_CLEARANCE = 0.06


class Executive:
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
        shapes = load_puzzle().shapes
        arms = load_world()["arms"]
        self._home = tuple(arms["picker"]["home"]) + tuple(arms["catcher"]["home"])
        self._home_by_arm = {a: tuple(arms[a]["home"]) for a in ("picker", "catcher")}
        self._symmetry = lambda s: shapes[s].symmetry if s in shapes else 0
        #: The robot's clock when the current run started (s), and the run's metrics so far.
        self.start_time: Optional[float] = None
        self.metrics: Optional[Metrics] = None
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
        rng = random.Random(seed)
        result = RunResult(m, False, "")
        obs = self.perception.observe()
        m.pieces = len(obs.rows)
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
            state.must_examine = tuple(b for b in book.misfits if b in state.objects)
            if holding is not None and holding in book.examined:
                # The close look is the best evidence there is: looking again would see the same, so
                # the re-plan takes its verdict (m14 succeeds for the shape it points to).
                state.verified[holding] = state.best_shape(holding)
            t0 = time.perf_counter()
            plan: Plan = self.planner.plan_next(
                state, strategy, pieces=fixed_next(order, state), rng=rng
            )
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

    def _replanned(self, m: Metrics, piece: str, why: str) -> None:
        if m.replans is not None:
            m.replans += 1
        self._progress("replan", piece, why, m)

    # ---- looking -----------------------------------------------------------------------------------
    def _look(self, m: Metrics, book: BeliefBook, strategy: str) -> Observation:
        """Observe the table, and learn from it what became of the pieces released at the sphere
        (:mod:`~dual_arm_htn.executive.releases`).

        The arms may hide pieces from the ceiling camera: when fewer pieces are seen than there
        must be, the arms that hide where they were last seen move out of the view as far as
        uncovers them (:meth:`_clear_view`), or both go home, and the camera looks again.
        """
        obs = self.perception.observe()
        self._settle(obs, m, book)
        # First only the arms predicted to hide where the missing pieces were, only as far as
        # uncovers them; then, if pieces are still missing, both arms home.
        for spots in (self._missing_spots(obs, m), ()):
            if len(obs.rows) >= m.pieces - m.inserted - len(m.vanished):
                break
            moved = self._clear_view(m, obs, book, strategy, spots)
            if moved:
                obs = self.perception.observe()
            if moved or self._at_home():
                self._settle(obs, m, book, in_view=self._at_home())
        self._note_vanished(obs, m)
        # More pieces than counted: two that lay close and were seen as one blob came apart (a
        # push, a failed grasp): the run has that many more to insert.
        m.pieces = max(m.pieces, m.inserted + len(m.vanished) + len(obs.rows))
        self._watch.saw((blob_id(b), _position(b)) for b in obs.blobs)
        return obs

    def _note_vanished(self, obs: Observation, m: Metrics) -> None:
        """Fewer pieces than there must be in a view from home (no arm hides one), none of them
        released, and nothing seen within ``VANISHED_CLEARANCE`` of where the missing ones lay:
        someone took them away. The run goes on without them (as many of the missing
        blobs as the count lacks: a piece moved far has a new id, and its old one is missing
        too)."""
        short = m.pieces - m.inserted - len(m.vanished) - len(obs.rows)
        if short <= 0 or not self._at_home() or self._watch.pending or self._watch.provisional:
            return
        # A blob seen near its spot may be it and a neighbour seen as one (clutter): not gone.
        seen = [_position(b) for b in obs.blobs]
        empty = [
            blob
            for blob in self._missing_spots(obs, m, blobs=True)
            if all(
                math.dist(self._watch.seen_at[blob][:2], xyz[:2]) > VANISHED_CLEARANCE
                for xyz in seen
            )
        ]
        for blob in empty[:short]:
            m.vanished.append(blob)
            self._progress("observe", blob, f"piece {blob} is gone from the table: not inserted", m)

    def _missing_spots(self, obs: Observation, m: Metrics, blobs: bool = False) -> list:
        """Where the pieces not seen now were last seen (the pieces known to be in, or gone,
        excepted); with ``blobs``, their ids."""
        rows = set(obs.rows)
        return [
            blob if blobs else xyz
            for blob, xyz in self._watch.seen_at.items()
            if blob not in rows and blob not in self._inserted and blob not in m.vanished
        ]

    def _confirm_from_home(self, m: Metrics, book: BeliefBook, strategy: str) -> Observation:
        """Nothing left on the table, but a piece taken as in lay where an arm hid it: uncover its
        spot (the arms that hide it, as far as needed; else from home) and look (if the arms
        cannot go there, nothing seen is all there is)."""
        self._progress("observe", "", "a released piece's spot was hidden: looking from home", m)
        obs = self.perception.observe()
        spots = [
            self._watch.seen_at[b] for b in self._watch.provisional if b in self._watch.seen_at
        ]
        # Only as far as uncovers their spots, if that can be predicted; else home.
        for where in (spots, ()):
            if self._clear_view(m, obs, book, strategy, where):
                obs = self.perception.observe()
            if self._at_home():
                break
            self._settle(obs, m, book)
            if not self._watch.provisional:
                break
        self._settle(obs, m, book, in_view=self._at_home())
        self._watch.saw((blob_id(b), _position(b)) for b in obs.blobs)
        return obs

    def _peek(self, ctx: PlanContext) -> None:
        """Between two steps, look for the pieces taken as in: the arms have moved, the spots they
        hid may be in view now (a look costs no robot time)."""
        obs = self.perception.observe()
        self._settle(obs, ctx.metrics, ctx.book)

    def _settle(self, obs: Observation, m: Metrics, book: BeliefBook, in_view: bool = False):
        """Book the verdicts a view gives on the released pieces."""
        if not (self._watch.pending or self._watch.provisional):
            return
        sees = (lambda spot: True) if in_view else self.perception.in_view
        for blob, shape, verdict in self._watch.settle(obs.rows, sees):
            if verdict == "confirmed":
                self._inserted.add(blob)
            if verdict in ("out", "back"):
                if verdict == "back":
                    m.inserted -= 1
                    book.took_out(shape)
                book.did_not_go_in(blob, shape)
                self._notify("piece", blob, "misfit")
                self._replanned(
                    m, blob, f"piece {blob} is on the table again: it did not go in as {shape}"
                )
            elif verdict in ("in", "in?"):
                if verdict == "in":
                    self._inserted.add(blob)
                book.went_in(blob, shape)
                m.inserted += 1
                self._notify("piece", blob, "inserted")
                hidden = " (its spot is hidden: it is looked for again)" if verdict == "in?" else ""
                self._progress(
                    (
                        "done"
                        if m.inserted == m.pieces - len(m.vanished) and verdict == "in"
                        else "execute"
                    ),
                    blob,
                    f"piece {blob} went in as {shape} ({m.inserted}/{m.pieces}){hidden}",
                    m,
                )
            else:
                self._progress("execute", blob, f"piece {blob} did go in: its spot is clear", m)

    def _at_home(self) -> bool:
        q = self.robot.joints()
        start = tuple(q["picker"]) + tuple(q["catcher"])
        return max(abs(a - b) for a, b in zip(start, self._home)) < HOME_TOLERANCE

    def _clear_view(
        self, m: Metrics, obs: Observation, book: BeliefBook, strategy: str, spots=()
    ) -> bool:
        """Move the arms out of the ceiling camera's view; True when they moved. With ``spots``
        (where missing pieces were last seen) and a prediction of what each arm hides
        (``perception.hidden_by``), only the arms that hide one, only as far as uncovers them
        (:func:`~dual_arm_htn.executive.clearing.clearing_goal`); otherwise both arms home."""
        if getattr(self.planner, "geometry", None) is None:
            return False
        # The planning scene may still hold what the last plan predicted (a piece in the gripper):
        # show it what is on the table now, and an empty gripper.
        blobs, S = book.similarity(obs)
        try:
            if not S["rows"]:
                raise ValueError("nothing seen")
            self.planner.domain(strategy).sync_scene(
                State.from_observation(blobs, S, self.robot.joints())
            )
        except ValueError:
            # Nothing plannable in view (the arms may hide the last pieces): an empty table and
            # gripper for the way home.
            self.planner.geometry.update_scene([])
        if self._at_home():
            return False
        q = self.robot.joints()
        start = tuple(q["picker"]) + tuple(q["catcher"])
        hidden_by = getattr(self.perception, "hidden_by", None)
        part = clearing_goal(q, self._home_by_arm, spots, hidden_by) if hidden_by else None
        what, res = "arms home to clear the camera's view", None
        t0 = time.perf_counter()
        if part is not None:
            moving = [a for a in part if part[a] != tuple(q[a])]
            res = self.planner.geometry.plan(
                "both", start, goal=tuple(part["picker"]) + tuple(part["catcher"])
            )
            what = f"{' and '.join(moving)} out of the camera's view of {len(spots)} hidden spot(s)"
        if res is None or not res.success:  # no prediction, or its point is out of reach: home
            what = "arms home to clear the camera's view"
            res = self.planner.geometry.plan("both", start, goal=self._home)
        m.plan_s += time.perf_counter() - t0
        if not res.success:
            self._progress("observe", "", f"cannot clear the camera's view: {res.error}", m)
            return False
        ok, err = self.robot.execute(res.trajectory)
        self._progress("observe", "", what if ok else f"clearing the view failed: {err}", m)
        return ok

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
                self._notify("piece", step.piece, "pushed")
                # The plan predicted where the push leaves the piece; the world decides. Look again
                # before grasping (a planned observation, not a re-plan).
                return Outcome("look", f"pushed {step.piece}: observe again", ctx.holding)
        let_go = ", ".join(f"{blob} at the {shape} cavity" for blob, shape in ctx.released)
        return Outcome("done", f"released {let_go or 'nothing'}", ctx.holding)

    def _run_step(self, ctx: PlanContext, step) -> Optional[Outcome]:
        """Realise a symbolic step (A-C), then run its segments in order."""
        if step.symbolic:
            t0 = time.perf_counter()
            try:
                step = self.realise(step, self.robot.joints(), self.planner.geometry)
            except Exception as e:  # noqa: BLE001 - any geometry failure aborts this plan only
                return Outcome(
                    "replan", f"motion_planner: cannot realise {step.text()}: {e}", ctx.holding
                )
            finally:
                ctx.metrics.plan_s += time.perf_counter() - t0
        for seg in step.segments:
            out = self.segments.run(ctx, step, seg)
            if out is not None:
                return out
        return None

    def _correct_held(self, ctx: PlanContext) -> Optional[Outcome]:
        """Before a plan that inserts a held piece without examining it (after a close look that
        saw another shape than it examined): turn the wrist by that view's in-hand yaw
        (executive/inhand.py). None to go on, or the outcome of a failed turn."""
        plan, held = ctx.plan, ctx.holding
        if any(g.kind == "examine" and g.blob == held for s in plan.steps for g in s.segments):
            return None  # the plan looks again; its own examination corrects
        shape = plan.shapes.get(held, "")
        look, view_yaw = ctx.book.in_hand[held]
        corr, turn = inhand.correct_held_plan(
            plan, look, view_yaw, self.robot.joints()["picker"], self._symmetry(shape)
        )
        failed = self.segments.turn_wrist(ctx, turn, held)
        if failed is None:
            self._progress(
                "examine", held, f"held {held} as {shape or '?'}: {corr.note}", ctx.metrics
            )
        return failed


def _matrix(S: dict):
    """A LabeledMatrix-like dict's data as a rows x cols array."""
    return np.asarray(S["data"], dtype=float).reshape(len(S["rows"]), len(S["cols"]))


def _position(blob) -> tuple:
    """A blob's (x, y, z) from a dict or a Blob message."""
    p = blob["position"] if isinstance(blob, dict) else blob.position
    return tuple(p) if isinstance(p, (tuple, list)) else (p.x, p.y, p.z)


def fixed_next(order: Sequence[str], state: State) -> Optional[List[str]]:
    """The candidates of the next plan when the order of the pieces is fixed: the first piece of
    ``order`` still to insert; None (the strategy chooses) without an order, while a piece is held
    (the planner goes on with it) or when none of its pieces is left."""
    if not order or state.holding is not None:
        return None
    left = set(state.pieces())
    nxt = [b for b in order if b in left]
    return nxt[:1] or None
