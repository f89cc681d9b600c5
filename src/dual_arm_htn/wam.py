"""The Barrett WAM's kinematic description, read by both the planner and the simulator: its DH table,
joint limits, the velocity limit and the motor efforts, and the joint names of the two arms.

The URDF (``urdf/dual_arm_setup.urdf``, written by :mod:`dual_arm_htn.sim.urdf_model`) is generated
from these values; the C++ motion planner reads that URDF and ``config/joint_limits.yaml``.
"""

from __future__ import annotations

import math

from dual_arm_htn.config import ARMS, N_JOINTS

#: WAM standard DH (a, alpha, d) per joint, from the WAM arm manual (metres, radians).
WAM_DH = (
    (0.0, -math.pi / 2, 0.0),
    (0.0, math.pi / 2, 0.0),
    (0.045, -math.pi / 2, 0.55),
    (-0.045, math.pi / 2, 0.0),
    (0.0, -math.pi / 2, 0.3),
    (0.0, math.pi / 2, 0.0),
    (0.0, 0.0, 0.06),
)
#: Joint position limits (rad), WAM manual; velocity limit 1.0 rad/s as in the Kinetic-era WAM
#: MoveIt configuration (config/joint_limits.yaml also carries the acceleration limit).
WAM_LIMITS = (
    (-2.6, 2.6),
    (-2.0, 2.0),
    (-2.8, 2.8),
    (-0.9, 3.1),
    (-4.76, 1.24),
    (-1.6, 1.6),
    (-3.0, 3.0),
)
#: rad/s per joint (config/joint_limits.yaml).
WAM_VELOCITY = 1.0
#: Motor effort limits per joint (N m), the URDF's <limit effort>.
WAM_EFFORT = (30.0, 30.0, 15.0, 15.0, 5.0, 5.0, 2.0)


def joint_names(arm: str) -> tuple[str, ...]:
    """The joint names of one arm (``picker``, ``catcher``), or of ``both`` (picker first)."""
    if arm == "both":
        return tuple(n for a in ARMS for n in joint_names(a))
    if arm not in ARMS:
        raise ValueError(f"unknown arm {arm!r}; use {', '.join(ARMS)} or both")
    return tuple(f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1))
