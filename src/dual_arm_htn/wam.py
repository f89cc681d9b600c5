"""The Barrett WAM's kinematic description, read by both the planner and the simulator: its DH table,
joint position limits and motor efforts, the joint names of the two arms, and (from
``config/joint_limits.yaml``, their one source) the joints' velocity and acceleration limits.

The URDF (``urdf/dual_arm_setup.urdf``, written by :mod:`dual_arm_htn.sim.urdf_model`) is generated
from these values; the C++ motion planner reads that URDF and ``config/joint_limits.yaml`` (its
parameters); the simulator's safety check and the executive's wrist turn read :func:`joint_limits`.
"""

from __future__ import annotations

import functools
import math
from typing import Dict, Mapping, NamedTuple

from dual_arm_htn.config import ARMS, N_JOINTS, load_yaml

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
#: Joint position limits (rad), WAM manual (velocity and acceleration: :func:`joint_limits`).
WAM_LIMITS = (
    (-2.6, 2.6),
    (-2.0, 2.0),
    (-2.8, 2.8),
    (-0.9, 3.1),
    (-4.76, 1.24),
    (-1.6, 1.6),
    (-3.0, 3.0),
)
#: Motor effort limits per joint (N m), the URDF's <limit effort>.
WAM_EFFORT = (30.0, 30.0, 15.0, 15.0, 5.0, 5.0, 2.0)


def joint_names(arm: str) -> tuple[str, ...]:
    """The joint names of one arm (``picker``, ``catcher``), or of ``both`` (picker first)."""
    if arm == "both":
        return tuple(n for a in ARMS for n in joint_names(a))
    if arm not in ARMS:
        raise ValueError(f"unknown arm {arm!r}; use {', '.join(ARMS)} or both")
    return tuple(f"{arm}_joint_{i}" for i in range(1, N_JOINTS + 1))


class JointLimit(NamedTuple):
    """A joint's velocity (rad/s) and acceleration (rad/s^2) limits."""

    velocity: float
    acceleration: float


def parse_joint_limits(table: Mapping) -> Dict[str, JointLimit]:
    """Every joint's limits from a ``joint_limits.yaml`` table (MoveIt's layout: ``joint_limits``:
    name -> ``has_velocity_limits``, ``max_velocity``, ``has_acceleration_limits``,
    ``max_acceleration``).

    :raises ValueError: a joint of either arm is missing or unlimited, or a limit is not a positive
        number (the planner, the driver's safety check and the executive would disagree on it).
    """
    joints = (table or {}).get("joint_limits")
    if not isinstance(joints, Mapping):
        raise ValueError("joint_limits.yaml: no joint_limits table")
    out = {}
    for name in joint_names("both"):
        spec = joints.get(name)
        if not isinstance(spec, Mapping):
            raise ValueError(f"joint_limits.yaml: no limits for {name}")
        values = []
        for kind in ("velocity", "acceleration"):
            if spec.get(f"has_{kind}_limits") is not True:
                raise ValueError(f"joint_limits.yaml: {name} needs has_{kind}_limits: true")
            try:
                v = float(spec[f"max_{kind}"])
            except (KeyError, TypeError, ValueError):
                raise ValueError(
                    f"joint_limits.yaml: {name} max_{kind} missing or not a number"
                ) from None
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"joint_limits.yaml: {name} max_{kind} must be > 0, not {v}")
            values.append(v)
        out[name] = JointLimit(*values)
    unknown = sorted(set(joints) - set(out))
    if unknown:
        raise ValueError(f"joint_limits.yaml: unknown joints {', '.join(unknown)}")
    return out


@functools.lru_cache(maxsize=1)
def joint_limits() -> Dict[str, JointLimit]:
    """Every joint's velocity and acceleration limits, both arms, from ``config/joint_limits.yaml``
    (see :func:`parse_joint_limits`; read once)."""
    return parse_joint_limits(load_yaml("joint_limits.yaml"))
