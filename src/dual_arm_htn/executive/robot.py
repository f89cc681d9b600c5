"""The robot and the perception as the executive drives them (no ROS): small interfaces that the
ROS clients (:mod:`dual_arm_htn.ros.executive_node`) and the fakes of the unit tests implement."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Protocol, Tuple

from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.perception.book import Observation


@dataclass
class GripperOutcome:
    """What the gripper reported.

    :param success: the command ran.
    :param error: why not.
    :param held: the piece held afterwards ("" none).
    :param inserted: the piece a release inserted ("" none).
    :param mistake: the release was at a cavity of another shape.
    :param duration: simulated seconds the command took.
    """

    success: bool
    error: str = ""
    held: str = ""
    inserted: str = ""
    mistake: bool = False
    duration: float = 0.0


class Robot(Protocol):
    """The two arms and the picker's gripper."""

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
