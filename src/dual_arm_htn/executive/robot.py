"""The robot and the perception as the executive drives them (no ROS): small interfaces that the
ROS clients (:mod:`dual_arm_htn.ros.executive_node`) and the fakes of the unit tests implement.

They are what a real cell offers, nothing more: the arms' joint states and trajectory controllers,
a gripper that says whether it closed on something, the camera through perception, and the clock.
Whether a release inserted a piece is not something the gripper knows: the executive sees it at
the next observation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Protocol, Sequence, Tuple

from dual_arm_htn.htn.plan import Trajectory
from dual_arm_htn.perception.book import Observation


@dataclass
class GripperOutcome:
    """What the gripper reported (as control_msgs/GripperCommand's result says it).

    :param success: the command ran.
    :param error: why not.
    :param holding: after a close: the fingers stalled on something (a piece is held).
    """

    success: bool
    error: str = ""
    holding: bool = False


class Robot(Protocol):
    """The two arms, the picker's gripper and the clock."""

    def now(self) -> float:
        """The robot's (simulated) time, s."""

    def joints(self) -> Dict[str, Tuple[float, ...]]:
        """arm -> current 7 joint values (rad)."""

    def execute(self, trajectory: Trajectory) -> Tuple[bool, str]:
        """Follow a trajectory of one arm (7 joints) or both (14, picker first, the two arms
        started together): (success, error)."""

    def gripper(self, command: str) -> GripperOutcome:
        """Open or close the picker's gripper."""


class Perception(Protocol):
    """perception/observe and perception/examine."""

    def observe(self) -> Observation:
        """The ceiling view: blobs and S over all shapes of the colours seen."""

    def in_view(self, spot: Tuple[float, float, float]) -> bool:
        """Whether the last observation's view shows the table at ``spot`` (world xyz, m): no arm
        stands between the camera and it."""

    def hidden_by(
        self, joints: Dict[str, Sequence[float]], spots: Sequence[Sequence[float]]
    ) -> Optional[Dict[str, List[int]]]:
        """Optional: which of the ``spots`` (world xyz, m) each arm would hide from the camera in
        the configuration ``joints``, predicted (``{"picker": [0, 2], "catcher": []}``); None when
        it cannot tell. Without it the executive sends both arms home to see what they hide."""

    def examine(self, blob: str) -> Tuple[Dict[str, float], float]:
        """The close view of the held blob: shape -> similarity over its colour's shapes, and the
        held piece's yaw in the close view (srv/Examine.srv ``yaw``: the mirrored footprint's yaw
        about world z, rad; NaN when unknown). A bare dict (no yaw) is accepted too."""
