"""What each kind of plan segment makes the robot do: a table of small handlers (no ROS).

A plan's steps carry their motions as segments (:class:`~dual_arm_htn.htn.plan.Segment`): a
trajectory, a gripper command, a dwell or an examination. :class:`SegmentHandlers` runs one segment
with the handler of its kind; a handler returns None to go on with the plan, or the
:class:`Outcome` that ends it (a re-plan, an error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

from dual_arm_htn.executive import inhand
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.htn.plan import Plan, Segment, Step
from dual_arm_htn.perception.book import BeliefBook


@dataclass
class Outcome:
    """How the execution of a plan ended.

    :param kind: "done" (plan finished), "look" (observe, plan on), "replan", "mistake" or "error".
    :param message: what happened, for the progress line.
    :param holding: the blob held at the end (None: nothing).
    """

    kind: str
    message: str
    holding: Optional[str] = None


@dataclass
class PlanContext:
    """The plan being executed and what its handlers read and update."""

    plan: Plan
    state: object
    book: BeliefBook
    metrics: Metrics
    holding: Optional[str]


class SegmentHandlers:
    """Runs one segment with the handler of its kind.

    :param robot: the :class:`~dual_arm_htn.executive.robot.Robot`.
    :param perception: the :class:`~dual_arm_htn.executive.robot.Perception`.
    :param planner: the HTN planner (``examination_passes``).
    :param progress: called with (phase, piece, message, metrics).
    :param notify: ``notify(method, *args)`` calls every observer.
    :param symmetry: shape -> its rotational symmetry order (0 if unknown).
    """

    def __init__(
        self,
        robot,
        perception,
        planner,
        progress: Callable,
        notify: Callable,
        symmetry: Callable[[str], int],
    ):
        self.robot = robot
        self.perception = perception
        self.planner = planner
        self.progress = progress
        self.notify = notify
        self.symmetry = symmetry
        self.table = {
            "trajectory": self.trajectory,
            "gripper": self.gripper,
            "dwell": self.dwell,
            "examine": self.examine,
        }

    def run(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Run ``seg`` of ``step``: None to go on, or how the plan ends."""
        handler = self.table.get(seg.kind)
        if handler is None:
            return Outcome("error", f"executive: unknown segment kind {seg.kind!r}", ctx.holding)
        return handler(ctx, step, seg)

    def trajectory(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Follow the segment's trajectory; a failure stops the arms where they are: re-plan."""
        ok, err, dur = self.robot.execute(seg.trajectory)
        ctx.metrics.exec_s += dur
        if ok:
            return None
        return Outcome("replan", f"wam_driver: {step.text()} failed: {err}", ctx.holding)

    def gripper(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Open or close; book what the gripper held, inserted or got wrong."""
        book, m = ctx.book, ctx.metrics
        g = self.robot.gripper(seg.command)
        m.exec_s += g.duration
        if not g.success:
            if seg.command == "open":
                book.in_hand.clear()
            if seg.command == "open" and not g.held:
                # A release that did not fit (misaligned): the piece is back on the table; observe
                # again and plan anew.
                book.misfits.append(step.piece)
                self.notify("piece", step.piece, "misfit")
                return Outcome("replan", f"wam_driver: {g.error}", None)
            return Outcome("error", f"wam_driver: gripper {seg.command}: {g.error}", ctx.holding)
        was_held = ctx.holding
        # The driver names pieces by its own ids; the plan's blob is what is held.
        ctx.holding = (step.piece or ctx.holding) if g.held else None
        if ctx.holding is None:
            book.in_hand.clear()  # let go: how it sat in the hand no longer matters
            if was_held is not None:
                self.notify("piece", was_held, "released")
        elif was_held is None:
            self.notify("piece", ctx.holding, "picked")
        if g.inserted:
            m.inserted += 1
            shape = ctx.plan.shapes.get(g.inserted) or (step.args[1] if len(step.args) > 1 else "")
            if shape:
                book.inserted_shapes.append(shape)
            book.examined.pop(g.inserted, None)
            self.notify("piece", g.inserted, "inserted")
        if g.mistake:
            m.mistakes += 1
            blob = step.piece or (step.args[0] if step.args else "")
            shape = step.args[1] if len(step.args) > 1 else ctx.plan.shapes.get(blob, "")
            book.ruled_out.setdefault(blob, []).append(shape)
            return Outcome("mistake", f"mistake: piece {blob} does not fit the {shape} cavity")
        if seg.command == "close" and not g.held:
            return Outcome("replan", f"grasp of {step.piece} failed: nothing held", None)
        return None

    def dwell(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Let ``seg.seconds`` of simulated time pass with the robot still."""
        ok, err = self.robot.dwell(seg.seconds)
        ctx.metrics.exec_s += seg.seconds if ok else 0.0
        if ok:
            return None
        return Outcome("error", f"wam_driver: dwell: {err}", ctx.holding)

    def examine(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """The close look: book its row; a shape it does not confirm means a re-plan, a confirmed
        one turns the wrist so that the piece arrives aligned with its cavity (inhand.py)."""
        row = self.perception.examine(seg.blob)
        row, view_yaw = row if isinstance(row, tuple) else (row, math.nan)
        ctx.book.examined[seg.blob] = dict(row)
        self.notify("piece", seg.blob, "examined")
        belief = ctx.state.belief.with_row(
            seg.blob, {c: row.get(c, 0.0) for c in ctx.state.belief.cols}
        )
        if not self.planner.examination_passes(belief, seg.blob, seg.shape):
            best = max(row, key=row.get) if row else "?"
            look = step.spec.get("look_pose") if isinstance(step.spec, dict) else None
            ctx.book.in_hand[seg.blob] = (look, view_yaw)
            return Outcome(
                "replan",
                f"examined {seg.blob}: not a {seg.shape} (close view says {best})",
                ctx.holding,
            )
        corr, turn = inhand.correct_plan(
            ctx.plan,
            step,
            seg,
            view_yaw,
            self.robot.joints()["picker"],
            self.symmetry(seg.shape),
        )
        failed = self.turn_wrist(ctx, turn, seg.blob)
        if failed is not None:
            return failed
        self.progress(
            "examine", seg.blob, f"examined {seg.blob}: {seg.shape}; {corr.note}", ctx.metrics
        )
        return None

    def turn_wrist(self, ctx: PlanContext, turn, blob: str) -> Optional[Outcome]:
        """Run an in-hand correction's wrist turn (None: nothing to do); the outcome if it failed."""
        if turn is None:
            return None
        ok, err, dur = self.robot.execute(turn)
        ctx.metrics.exec_s += dur
        if ok:
            return None
        return Outcome(
            "replan", f"wam_driver: in-hand yaw correction of {blob} failed: {err}", ctx.holding
        )
