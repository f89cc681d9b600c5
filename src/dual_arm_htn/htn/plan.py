"""What the planner hands to the executive: plain data, no ROS.

A :class:`Plan` is the ordered list of primitive :class:`Step` s for the next piece (or pieces); each
step carries the concrete motions (:class:`Segment` s) that the executive runs without any planning:
joint trajectories (trajectory_msgs-compatible plain data), gripper commands, dwells and examinations.
Steps of strategies A, B and C are *symbolic* (``symbolic=True``, no segments): the executive turns
them into segments at execution time with :func:`dual_arm_htn.htn.realise.realise`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple


@dataclass(frozen=True)
class TrajectoryPoint:
    """One point of a joint trajectory (as trajectory_msgs/JointTrajectoryPoint).

    :param positions: joint values (rad), in the order of the trajectory's joint names.
    :param velocities: joint velocities (rad/s), same order.
    :param time_from_start: seconds from the trajectory's start.
    """

    positions: Tuple[float, ...]
    velocities: Tuple[float, ...]
    time_from_start: float


@dataclass(frozen=True)
class Trajectory:
    """A time-parameterised joint trajectory (as trajectory_msgs/JointTrajectory).

    :param joint_names: e.g. ``picker_joint_1 .. picker_joint_7`` (7 names for one arm, 14 for both,
        picker first).
    :param points: the points, time_from_start increasing.
    """

    joint_names: Tuple[str, ...]
    points: Tuple[TrajectoryPoint, ...]

    @property
    def duration(self) -> float:
        """time_from_start of the last point (s)."""
        return self.points[-1].time_from_start if self.points else 0.0

    @property
    def start(self) -> Tuple[float, ...]:
        """Positions of the first point."""
        return self.points[0].positions

    @property
    def end(self) -> Tuple[float, ...]:
        """Positions of the last point."""
        return self.points[-1].positions


@dataclass(frozen=True)
class Segment:
    """One thing the executive does, in order.

    :param kind: ``"trajectory"`` (run ``trajectory`` with the arms' trajectory controllers),
        ``"gripper"`` (the gripper controller, ``command`` "open"/"close"), ``"dwell"`` (let
        ``seconds`` of simulated time pass, e.g. the examination's dwell) or ``"examine"`` (call
        perception/examine for ``blob`` and check that it is ``shape``, see
        :meth:`dual_arm_htn.htn.strategies.Planner.examination_passes`).
    :param arms: "picker", "catcher", "both" or "" (no arm moves).
    :param duration: expected simulated seconds.
    """

    kind: str
    arms: str = ""
    trajectory: Optional[Trajectory] = None
    command: str = ""
    seconds: float = 0.0
    blob: str = ""
    shape: str = ""
    duration: float = 0.0


@dataclass
class Step:
    """One primitive task of the plan (an operator application).

    :ivar op: operator name (move_j_one, move_j_both, push, pick, insert, examine, open_tool,
        close_tool, find_location, release).
    :ivar args: operator arguments as text (blob ids, shape names, pose ids).
    :ivar arms: "picker", "catcher", "both" or "".
    :ivar cost: expected execution time (simulated s).
    :ivar piece: the blob whose handling this step belongs to.
    :ivar segments: the concrete motions; empty when ``symbolic``.
    :ivar symbolic: True when the motions must be computed at execution time (strategies A-C).
    :ivar spec: what :func:`~dual_arm_htn.htn.realise.realise` needs to compute the motions: target
        poses / joints per arm, Cartesian waypoints, gripper commands (plain data).
    """

    op: str
    args: Tuple[str, ...]
    arms: str
    cost: float
    piece: str = ""
    segments: List[Segment] = field(default_factory=list)
    symbolic: bool = False
    spec: Dict[str, Any] = field(default_factory=dict)

    def text(self) -> str:
        """``op(arg, ...)``."""
        return f"{self.op}({', '.join(self.args)})"


@dataclass
class Plan:
    """The planner's answer.

    :ivar success: a plan was found.
    :ivar error: why not, when ``success`` is False.
    :ivar strategy: "A" .. "F".
    :ivar order: the pieces (blob ids) in the order the steps handle them.
    :ivar shapes: blob -> the shape the plan inserts it into (argmax P at planning time).
    :ivar steps: the primitive steps in execution order.
    :ivar total_cost: sum of the steps' costs (expected simulated s).
    :ivar planning_time: wall seconds spent (HTN and geometry).
    :ivar tree: the decomposition tree as text (rejected methods and why included).
    :ivar final_state: the planner's predicted state after the steps (for chaining; not for ROS).
    """

    success: bool
    error: str = ""
    strategy: str = ""
    order: List[str] = field(default_factory=list)
    shapes: Dict[str, str] = field(default_factory=dict)
    steps: List[Step] = field(default_factory=list)
    total_cost: float = 0.0
    planning_time: float = 0.0
    tree: str = ""
    final_state: Any = None

    def text(self) -> str:
        """The steps, one a line with their costs, and the total."""
        lines = [f"strategy {self.strategy}: order {', '.join(self.order)}"]
        for s in self.steps:
            mark = " (symbolic)" if s.symbolic else ""
            lines.append(f"  {s.text():60s} {s.arms:8s} {s.cost:7.2f} s{mark}")
        lines.append(f"total {self.total_cost:.2f} s, planned in {self.planning_time:.3f} s")
        return "\n".join(lines)
