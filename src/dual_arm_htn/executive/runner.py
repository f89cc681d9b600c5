"""The executive's loop (paper §VI): observe -> plan -> execute -> examine -> re-plan, until the puzzle is
done or nothing more can be done; it counts re-plans and mistakes and measures the run.

The loop talks to three small interfaces (:class:`Robot`, :class:`Perception` and the HTN
:class:`~dual_arm_htn.htn.strategies.Planner`), so that it runs without ROS in unit tests; the node
(:mod:`dual_arm_htn.ros.executive_node`) hands it the ROS implementations.

What the executive believes between observations (:class:`BeliefBook`): the shapes in play (the
puzzle's kit for this scenario, known before the run as the sphere's cavities are; a colour whose
pieces are all on the table then forms a square block of S, and a lone piece of a colour whose other
shapes are not in play is certain without a look, as §IV says), the shapes already inserted
(their columns leave S), the close-view rows of examined blobs (a close look is better evidence than
the ceiling view, so it replaces the blob's row for the rest of the run) and the (blob, shape) pairs
that a mistake ruled out (the piece does not fit there: that entry of S drops to the floor).

Counting, as §VI defines it:

- a *re-plan* is a plan thrown away and computed anew: after a failed examination (the held piece is
  not the expected one), after an execution failure, and after a mistake. Strategies A and B have no
  planner, so they report ``None`` (the paper's "-").
- a *mistake* is a release at a cavity of another shape (the driver's gripper says so).
- ``plan_s`` is every wall second spent computing plans and motions (HTN planning and, for the
  symbolic steps of A-C, the motion planning done at execution time); ``exec_s`` the simulated seconds
  the robot was busy (the durations the driver reports).
"""

from __future__ import annotations

import json
import math
import random
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple

import numpy as np

from dual_arm_htn.htn.plan import Plan, Trajectory

#: S value given to a (blob, shape) pair that a mistake ruled out (the perception's own floor is
#: 1e-3: this keeps total support while making the pair the least likely by far).
RULED_OUT = 1e-6
#: Strategies without a symbolic planner: their re-plans are not counted (paper Table I: "-").
AUTOMATA = ("A", "B")


class ExecutiveError(RuntimeError):
    """A part the executive depends on failed (says which and why)."""


@dataclass
class Observation:
    """What perception/observe returned: blobs (dicts or Blob messages) and S with labels."""

    blobs: list
    rows: List[str]
    cols: List[str]
    S: np.ndarray
    stamp: float = 0.0


@dataclass
class GripperOutcome:
    """What the gripper reported."""

    success: bool
    error: str = ""
    held: str = ""
    inserted: str = ""
    mistake: bool = False
    duration: float = 0.0


class Robot(Protocol):
    """The robot as the executive drives it (the wam_driver over ROS, or a fake in tests)."""

    def joints(self) -> Dict[str, Tuple[float, ...]]:
        """arm -> current 7 joint values (rad)."""

    def execute(self, trajectory: Trajectory) -> Tuple[bool, str, float]:
        """Follow a trajectory: (success, error, simulated seconds)."""

    def gripper(self, command: str) -> GripperOutcome:
        """Open or close the picker's gripper."""

    def dwell(self, seconds: float) -> Tuple[bool, str]:
        """Hold still for ``seconds`` of simulated time."""


class Perception(Protocol):
    """perception/observe and perception/examine."""

    def observe(self) -> Observation:
        """The ceiling view: blobs and S over all shapes of the colours seen."""

    def examine(self, blob: str) -> Tuple[Dict[str, float], float]:
        """The close view of the held blob: shape -> similarity over its colour's shapes, and the
        held piece's yaw in the close view (srv/Examine.srv ``yaw``: the mirrored footprint's yaw
        about world z, rad; NaN when unknown). A bare dict (no yaw) is accepted too."""


@dataclass
class BeliefBook:
    """What the executive remembers across observations (see the module docstring)."""

    in_play: Optional[List[str]] = None
    inserted_shapes: List[str] = field(default_factory=list)
    examined: Dict[str, Dict[str, float]] = field(default_factory=dict)
    ruled_out: Dict[str, List[str]] = field(default_factory=dict)
    misfits: List[str] = field(default_factory=list)
    #: held blob -> (close-look tool pose, view yaw) of a close look that did not confirm the
    #: shape it examined: the re-plan inserts the shape it saw, corrected by that view's yaw.
    in_hand: Dict[str, tuple] = field(default_factory=dict)

    def similarity(self, obs: Observation, held: Optional[str] = None) -> Tuple[list, dict]:
        """The blobs to plan with and S as a LabeledMatrix-like dict.

        Inserted shapes' columns are deleted; examined rows replace the ceiling rows; ruled-out pairs
        drop to :data:`RULED_OUT`. A held blob (not on the table, so not observed) keeps a row from its
        examination.
        """
        cols = [
            c
            for c in obs.cols
            if c not in self.inserted_shapes and (self.in_play is None or c in self.in_play)
        ]
        keep = [obs.cols.index(c) for c in cols]
        rows = list(obs.rows)
        S = np.array(obs.S, dtype=float).reshape(len(obs.rows), len(obs.cols))[:, keep]
        if held is not None and held not in rows and held in self.examined:
            rows.append(held)
            S = np.vstack([S, np.zeros(len(cols))])
        for i, r in enumerate(rows):
            if r in self.examined:
                ex = self.examined[r]
                # The close view covers the blob's colour: its shapes take the close values.
                for j, c in enumerate(cols):
                    if c in ex:
                        S[i, j] = ex[c]
            for c in self.ruled_out.get(r, []):
                if c in cols and S[i, cols.index(c)] > 0:
                    S[i, cols.index(c)] = RULED_OUT
        # Blobs whose every available shape is gone (a shape inserted by mistake elsewhere) cannot be
        # planned; keep only rows with support.
        ok = [i for i in range(len(rows)) if S[i].max(initial=0.0) > 0]
        rows = [rows[i] for i in ok]
        S = S[ok]
        # Columns no blob can be (their piece is held or was not seen) would break the scaling's
        # support only if some row needed them; drop the empty ones.
        used = [j for j in range(len(cols)) if S[:, j].max(initial=0.0) > 0]
        cols = [cols[j] for j in used]
        S = S[:, used]
        blobs = [b for b in obs.blobs if _blob_id(b) in rows]
        return blobs, {"rows": rows, "cols": cols, "data": S.ravel().tolist()}


def _symmetry(shape: str) -> int:
    """Rotational symmetry order of a shape of config/puzzle.yaml (0 if unknown)."""
    from dual_arm_htn.config import load_puzzle

    shapes = load_puzzle().shapes
    return shapes[shape].symmetry if shape in shapes else 0


def _blob_id(b) -> str:
    return str(b["id"] if isinstance(b, Mapping) else b.id)


@dataclass
class Metrics:
    """One run's metrics (DESIGN.md's metrics line)."""

    scenario: str
    strategy: str
    seed: int
    plan_s: float = 0.0
    exec_s: float = 0.0
    replans: Optional[int] = 0
    mistakes: int = 0
    inserted: int = 0
    pieces: int = 0
    wall_s: float = 0.0

    @property
    def total_s(self) -> float:
        """plan_s + exec_s, as in Table I."""
        return self.plan_s + self.exec_s

    def as_dict(self) -> dict:
        """The metrics object with the keys of DESIGN.md, in its order."""
        return {
            "scenario": self.scenario,
            "strategy": self.strategy,
            "seed": self.seed,
            "plan_s": round(self.plan_s, 4),
            "exec_s": round(self.exec_s, 3),
            "total_s": round(self.total_s, 3),
            "replans": self.replans,
            "mistakes": self.mistakes,
            "inserted": self.inserted,
            "pieces": self.pieces,
            "wall_s": round(self.wall_s, 2),
        }

    def line(self) -> str:
        """The metrics as one JSON line."""
        return json.dumps(self.as_dict())


@dataclass
class RunResult:
    """The end of a run: metrics, whether the puzzle was solved, and why it stopped."""

    metrics: Metrics
    solved: bool
    reason: str
    trees: List[str] = field(default_factory=list)
    plans: List[str] = field(default_factory=list)
    replan_times: List[float] = field(default_factory=list)


class Executive:
    """Runs one strategy on the current world until the puzzle is done or impossible.

    :param robot: the :class:`Robot`.
    :param perception: the :class:`Perception`.
    :param planner: the HTN planner (``plan_next``, ``examination_passes``, ``geometry``).
    :param realise: turns a symbolic step into segments (``dual_arm_htn.htn.realise``).
    :param progress: called with (phase, piece, message, metrics) at every event.
    :param max_rounds: bound on plan-execute rounds (a run never loops for ever).
    """

    def __init__(
        self,
        robot: Robot,
        perception: Perception,
        planner,
        realise: Callable,
        progress: Optional[Callable[[str, str, str, Metrics], None]] = None,
        max_rounds: int = 60,
    ):
        self.robot = robot
        self.perception = perception
        self.planner = planner
        self.realise = realise
        self.progress = progress or (lambda *a: None)
        self.max_rounds = max_rounds

    # ---- the loop --------------------------------------------------------------------------------
    def run(
        self, scenario: str, strategy: str, seed: int = 0, in_play: Optional[Sequence[str]] = None
    ) -> RunResult:
        """Solve the puzzle with ``strategy`` ("A".."F"); returns the metrics and why it stopped.

        :param in_play: the shapes of this scenario's kit (None: every shape of the colours seen).
        """
        from dual_arm_htn.htn.state import State

        wall0 = time.perf_counter()
        m = Metrics(scenario, strategy, seed, replans=None if strategy in AUTOMATA else 0)
        book = BeliefBook(in_play=list(in_play) if in_play is not None else None)
        rng = random.Random(seed)
        result = RunResult(m, False, "")
        obs = self.perception.observe()
        m.pieces = len(obs.rows)
        self.progress("observe", "", f"{m.pieces} pieces on the table", m)
        holding: Optional[str] = None
        rounds = 0
        while True:
            rounds += 1
            if rounds > self.max_rounds:
                result.reason = f"stopped after {self.max_rounds} rounds"
                break
            if holding is None:
                obs = self.perception.observe()
                if len(obs.rows) < m.pieces - m.inserted and self._clear_view(
                    m, obs, book, strategy
                ):
                    # Fewer pieces than there must be: the arms hide some; look again from home.
                    obs = self.perception.observe()
            blobs, S = book.similarity(obs, holding)
            if not S["rows"]:
                result.solved = m.inserted == m.pieces
                result.reason = (
                    "every piece inserted" if result.solved else "no piece left that fits"
                )
                break
            joints = self.robot.joints()
            at = {"picker": ("close-look",)} if holding is not None else None
            try:
                state = State.from_observation(blobs, S, joints, holding=holding, at=at)
            except ValueError as e:
                result.reason = f"executive: cannot build the planning state: {e}"
                break
            state.must_examine = tuple(b for b in book.misfits if b in state.objects)
            if holding is not None and holding in book.examined:
                # The close look is the best evidence there is: looking again would see the same, so
                # the re-plan takes its verdict (m14 succeeds for the shape it points to).
                state.verified[holding] = state.best_shape(holding)
            t0 = time.perf_counter()
            plan: Plan = self.planner.plan_next(state, strategy, rng=rng)
            dt = time.perf_counter() - t0
            m.plan_s += dt
            if holding is not None:
                result.replan_times.append(dt)
            result.trees.append(plan.tree)
            if not plan.success:
                result.reason = f"htn_planner: no plan: {plan.error}"
                self.progress("failed", "", result.reason, m)
                break
            result.plans.append(plan.text())
            piece = plan.order[0] if plan.order else ""
            self.progress(
                "plan",
                piece,
                f"plan {', '.join(plan.order)}: {len(plan.steps)} steps, "
                f"expected {plan.total_cost:.1f} s, planned in {dt * 1000:.0f} ms",
                m,
            )
            outcome = self._execute(plan, state, book, m, strategy)
            holding = outcome.holding
            if outcome.kind == "error":
                result.reason = outcome.message
                self.progress("failed", piece, outcome.message, m)
                break
            if outcome.kind == "look":
                self.progress("observe", piece, outcome.message, m)
                continue
            if outcome.kind in ("replan", "mistake"):
                if m.replans is not None:
                    m.replans += 1
                self.progress("replan", piece, outcome.message, m)
                continue
            self.progress(
                "done" if m.inserted == m.pieces else "execute", piece, outcome.message, m
            )
        m.wall_s = time.perf_counter() - wall0
        return result

    def _correct_held(
        self, plan: Plan, held: str, book: BeliefBook, m: Metrics
    ) -> "Optional[_Outcome]":
        """Before a plan that inserts a held piece without examining it (after a close look that
        saw another shape than it examined): turn the wrist by that view's in-hand yaw
        (executive/inhand.py). None to go on, or the outcome of a failed turn."""
        if any(g.kind == "examine" and g.blob == held for s in plan.steps for g in s.segments):
            return None  # the plan looks again; its own examination corrects
        from dual_arm_htn.executive import inhand

        shape = plan.shapes.get(held, "")
        look, view_yaw = book.in_hand[held]
        corr, turn = inhand.correct_held_plan(
            plan, look, view_yaw, self.robot.joints()["picker"], _symmetry(shape)
        )
        failed = self._turn_wrist(turn, held, m)
        if failed is None:
            self.progress("examine", held, f"held {held} as {shape or '?'}: {corr.note}", m)
        return failed

    def _turn_wrist(self, turn, blob: str, m: Metrics) -> "Optional[_Outcome]":
        """Run an in-hand correction's wrist turn (None: nothing to do); the outcome if it failed."""
        if turn is None:
            return None
        ok, err, dur = self.robot.execute(turn)
        m.exec_s += dur
        if ok:
            return None
        return self._Outcome(
            "replan", f"wam_driver: in-hand yaw correction of {blob} failed: {err}", blob
        )

    def _clear_view(self, m: Metrics, obs: Observation, book: BeliefBook, strategy: str) -> bool:
        """Move both arms home (they may hide pieces from the ceiling camera); True when they moved."""
        from dual_arm_htn.config import load_world
        from dual_arm_htn.htn.state import State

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
        arms = load_world()["arms"]
        home = tuple(arms["picker"]["home"]) + tuple(arms["catcher"]["home"])
        q = self.robot.joints()
        start = tuple(q["picker"]) + tuple(q["catcher"])
        if max(abs(a - b) for a, b in zip(start, home)) < 0.02:
            return False
        t0 = time.perf_counter()
        res = self.planner.geometry.plan("both", start, goal=home)
        m.plan_s += time.perf_counter() - t0
        if not res.success:
            self.progress("observe", "", f"cannot clear the camera's view: {res.error}", m)
            return False
        ok, err, dur = self.robot.execute(res.trajectory)
        m.exec_s += dur
        self.progress(
            "observe",
            "",
            "arms home to clear the camera's view" if ok else f"clearing the view failed: {err}",
            m,
        )
        return ok

    # ---- executing one plan ------------------------------------------------------------------------
    @dataclass
    class _Outcome:
        kind: str  # "done" (plan finished), "look" (observe, plan on), "replan", "mistake", "error"
        message: str
        holding: Optional[str] = None

    def _execute(
        self, plan: Plan, state, book: BeliefBook, m: Metrics, strategy: str
    ) -> "_Outcome":
        holding: Optional[str] = state.holding
        if holding is not None and holding in book.in_hand:
            out = self._correct_held(plan, holding, book, m)
            if out is not None:
                return out
        for step in plan.steps:
            if step.symbolic:
                t0 = time.perf_counter()
                try:
                    step = self.realise(step, self.robot.joints(), self.planner.geometry)
                except Exception as e:  # noqa: BLE001 - any geometry failure aborts this plan only
                    m.plan_s += time.perf_counter() - t0
                    return self._Outcome(
                        "replan", f"motion_planner: cannot realise {step.text()}: {e}", holding
                    )
                m.plan_s += time.perf_counter() - t0
            for seg in step.segments:
                if seg.kind == "trajectory":
                    ok, err, dur = self.robot.execute(seg.trajectory)
                    m.exec_s += dur
                    if not ok:
                        # The arms stopped where they were: plan again from there.
                        return self._Outcome(
                            "replan", f"wam_driver: {step.text()} failed: {err}", holding
                        )
                elif seg.kind == "gripper":
                    g = self.robot.gripper(seg.command)
                    m.exec_s += g.duration
                    if not g.success:
                        if seg.command == "open":
                            book.in_hand.clear()
                        if seg.command == "open" and not g.held:
                            # A release that did not fit (misaligned): the piece is back on the
                            # table; observe again and plan anew.
                            book.misfits.append(step.piece)
                            return self._Outcome("replan", f"wam_driver: {g.error}", None)
                        return self._Outcome(
                            "error", f"wam_driver: gripper {seg.command}: {g.error}", holding
                        )
                    # The driver names pieces by its own ids; the plan's blob is what is held.
                    holding = (step.piece or holding) if g.held else None
                    if holding is None:
                        book.in_hand.clear()  # let go: how it sat in the hand no longer matters
                    if g.inserted:
                        m.inserted += 1
                        shape = plan.shapes.get(g.inserted) or (
                            step.args[1] if len(step.args) > 1 else ""
                        )
                        if shape:
                            book.inserted_shapes.append(shape)
                        book.examined.pop(g.inserted, None)
                    if g.mistake:
                        m.mistakes += 1
                        blob = step.piece or (step.args[0] if step.args else "")
                        shape = step.args[1] if len(step.args) > 1 else plan.shapes.get(blob, "")
                        book.ruled_out.setdefault(blob, []).append(shape)
                        return self._Outcome(
                            "mistake",
                            f"mistake: piece {blob} does not fit the " f"{shape} cavity",
                            None,
                        )
                    if seg.command == "close" and not g.held:
                        return self._Outcome(
                            "replan", f"grasp of {step.piece} failed: nothing held", None
                        )
                elif seg.kind == "dwell":
                    ok, err = self.robot.dwell(seg.seconds)
                    m.exec_s += seg.seconds if ok else 0.0
                    if not ok:
                        return self._Outcome("error", f"wam_driver: dwell: {err}", holding)
                elif seg.kind == "examine":
                    row = self.perception.examine(seg.blob)
                    row, view_yaw = row if isinstance(row, tuple) else (row, math.nan)
                    book.examined[seg.blob] = dict(row)
                    belief = state.belief.with_row(
                        seg.blob, {c: row.get(c, 0.0) for c in state.belief.cols}
                    )
                    if not self.planner.examination_passes(belief, seg.blob, seg.shape):
                        best = max(row, key=row.get) if row else "?"
                        look = step.spec.get("look_pose") if isinstance(step.spec, dict) else None
                        book.in_hand[seg.blob] = (look, view_yaw)
                        return self._Outcome(
                            "replan",
                            f"examined {seg.blob}: not a {seg.shape} " f"(close view says {best})",
                            holding,
                        )
                    # The close view measured how the piece sits in the hand: turn the wrist so that
                    # it arrives aligned with its cavity (executive/inhand.py).
                    from dual_arm_htn.executive import inhand

                    corr, turn = inhand.correct_plan(
                        plan,
                        step,
                        seg,
                        view_yaw,
                        self.robot.joints()["picker"],
                        _symmetry(seg.shape),
                    )
                    failed = self._turn_wrist(turn, seg.blob, m)
                    if failed is not None:
                        return failed
                    self.progress(
                        "examine", seg.blob, f"examined {seg.blob}: {seg.shape}; " f"{corr.note}", m
                    )
                else:
                    return self._Outcome(
                        "error", f"executive: unknown segment kind {seg.kind!r}", holding
                    )
            if step.op == "push":
                # The plan predicted where the push leaves the piece; the world decides. Look again
                # before grasping (a planned observation, not a re-plan).
                return self._Outcome("look", f"pushed {step.piece}: observe again", holding)
        return self._Outcome(
            "done", f"piece {', '.join(plan.order)} done ({m.inserted}/{m.pieces})", holding
        )
