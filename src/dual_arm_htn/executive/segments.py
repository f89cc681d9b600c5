"""What each kind of plan segment makes the robot do: a table of small handlers (no ROS).

A plan's steps carry their motions as segments (:class:`~dual_arm_htn.htn.plan.Segment`): a
trajectory, a gripper command, a dwell or an examination. :class:`SegmentHandlers` runs one segment
with the handler of its kind; a handler returns None to go on with the plan, or the
:class:`Outcome` that ends it (a re-plan, an error).

A release at the sphere is booked in :attr:`PlanContext.released`: whether the piece went in is
seen at the next observation (:class:`~dual_arm_htn.executive.runner.Executive`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Tuple

from dual_arm_htn.executive import inhand
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.book import BeliefBook
from dual_arm_htn.wam import joint_names


@dataclass
class Outcome:
    """How the execution of a plan ended.

    :param kind: "done" (plan finished), "look" (observe, plan on), "replan" or "error".
    :param message: what happened, for the progress line.
    :param holding: the blob held at the end (None: nothing).
    """

    kind: str
    message: str
    holding: Optional[str] = None


@dataclass
class PlanContext:
    """The plan being executed and what its handlers read and update.

    :ivar released: (blob, shape) of each piece let go at the sphere's cavity of ``shape``.
    :ivar wrist_offset: the in-hand corrections' turn of picker_joint_7 so far (rad): the motions
        computed at execution time keep it while the piece is held (inhand.realise_turned).
    """

    plan: Plan
    state: object
    book: BeliefBook
    metrics: Metrics
    holding: Optional[str]
    released: List[Tuple[str, str]] = field(default_factory=list)
    wrist_offset: float = 0.0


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
        ok, err = self.robot.execute(seg.trajectory)
        if ok:
            return None
        return Outcome("replan", f"{step.text()} failed: {err}", ctx.holding)

    def gripper(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Close (a piece is held when the fingers stall on it) or open (a piece let go at the
        sphere is booked as released: the next look tells whether it went in)."""
        g = self.robot.gripper(seg.command)
        if not g.success:
            return Outcome("error", f"gripper {seg.command}: {g.error}", ctx.holding)
        if seg.command == "close":
            if not g.holding:
                return Outcome("replan", f"grasp of {step.piece} failed: nothing held", None)
            if ctx.holding is None:
                ctx.holding = step.piece
                self.notify("piece", ctx.holding, "picked")
            return None
        held, ctx.holding = ctx.holding, None
        ctx.book.in_hand.clear()  # let go: how it sat in the hand no longer matters
        if held is not None:
            self.notify("piece", held, "released")
            if step.op == "insert":
                shape = step.args[1] if len(step.args) > 1 else ctx.plan.shapes.get(held, "")
                ctx.released.append((held, shape))
        return None

    def dwell(self, ctx: PlanContext, step: Step, seg: Segment) -> Optional[Outcome]:
        """Let ``seg.seconds`` pass with the picker held still where it is (a trajectory of one
        standing point: what a real cell's controller does for a still view); a controller that
        refuses or stops it (the picker is not where its joint states said) means a re-plan from
        where the arms are, as for any trajectory."""
        ok, err = self.robot.execute(hold(self.robot.joints()["picker"], seg.seconds))
        if ok:
            return None
        return Outcome("replan", f"{step.text()}: dwell failed: {err}", ctx.holding)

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
        ctx.wrist_offset += corr.delta
        self.progress(
            "examine", seg.blob, f"examined {seg.blob}: {seg.shape}; {corr.note}", ctx.metrics
        )
        return None

    def turn_wrist(self, ctx: PlanContext, turn, blob: str) -> Optional[Outcome]:
        """Run an in-hand correction's wrist turn (None: nothing to do); the outcome if it failed."""
        if turn is None:
            return None
        ok, err = self.robot.execute(turn)
        if ok:
            return None
        return Outcome("replan", f"in-hand yaw correction of {blob} failed: {err}", ctx.holding)


def hold(q, seconds: float, arm: str = "picker") -> Trajectory:
    """A trajectory that keeps ``arm`` at joints ``q`` for ``seconds``."""
    still = (0.0,) * len(q)
    q = tuple(float(v) for v in q)
    return Trajectory(
        joint_names(arm),
        (TrajectoryPoint(q, still, 0.0), TrajectoryPoint(q, still, float(seconds))),
    )
