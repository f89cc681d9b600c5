"""The safety invariants of a run, checked on what the robot really did (no ROS).

A :class:`SafetyMonitor` is fed the joint states the driver published (stamp, names, positions,
velocities) and checks every sample against the WAM's joint limits: positions within the URDF's
limits (:data:`dual_arm_htn.wam.WAM_LIMITS`, which the URDF is generated from), velocities and the
accelerations between samples within ``config/joint_limits.yaml``'s limits; and every published
configuration against a contact check (in simulation: the simulator's own collision test, an arm
against the other arm or the fixed set-up, of the world it publishes: :func:`live_contact_check`). Collisions the controllers reported (a goal aborted because the
physics saw a contact between two published samples) are counted too. The verdict
(:meth:`SafetyMonitor.verdict`) also says whether the run made a mistake it must not make: a
strategy that reasons about perception (C-F) never releases a piece at another shape's cavity.

The margins (``config/referee.yaml``, section ``safety``) are the tracking error of the
position-controlled joints, not a licence to exceed the limits: a trajectory timed within the
limits is followed by motors whose measured velocity overshoots the reference by a little.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS
from dual_arm_htn.wam import WAM_LIMITS, joint_limits, joint_names

#: Strategies whose every release must be right (§VI: A and B do not reason about perception).
CAREFUL_STRATEGIES = ("C", "D", "E", "F")
#: At most this many violations are described in the verdict (all are counted).
MAX_DETAILS = 10

#: A contact check: arm -> its 7 joint positions (rad) -> the collision as text, or None.
ContactCheck = Callable[[Mapping[str, Sequence[float]]], Optional[str]]


@dataclass(frozen=True)
class JointLimits:
    """Per joint (by name): position range (rad), velocity (rad/s) and acceleration (rad/s^2)."""

    lower: Dict[str, float]
    upper: Dict[str, float]
    velocity: Dict[str, float]
    acceleration: Dict[str, float]


@dataclass(frozen=True)
class Margins:
    """How far a measured value may pass a limit before it counts as a violation.

    :param position: rad beyond a position limit.
    :param velocity: fraction of the velocity limit (0.02: 2 % above it).
    :param acceleration: fraction of the acceleration limit.
    :param acceleration_window: s of simulated time over which an acceleration is measured (the
        change of the measured velocity over at least this long; shorter gaps between samples would
        turn the motors' step-to-step jitter into accelerations no joint had).
    """

    position: float = 1e-3
    velocity: float = 0.02
    acceleration: float = 0.1
    acceleration_window: float = 0.05

    @classmethod
    def from_params(cls, params: Mapping[str, float]) -> "Margins":
        """From ``config/referee.yaml``'s ``safety`` section (missing keys: the defaults).

        :raises ValueError: a margin that is negative, not finite, or a window that is not > 0.
        """
        m = cls(**{k: float(v) for k, v in params.items() if k in cls.__dataclass_fields__})
        for name in cls.__dataclass_fields__:
            v = getattr(m, name)
            if not np.isfinite(v) or v < 0 or (name == "acceleration_window" and v <= 0):
                raise ValueError(f"safety margin {name} must be >= 0 (window > 0), got {v}")
        return m


def load_limits() -> JointLimits:
    """Both arms' limits: positions from :data:`WAM_LIMITS`, velocity and acceleration from
    :func:`~dual_arm_htn.wam.joint_limits` (config/joint_limits.yaml, which the planner reads)."""
    limits = joint_limits()
    lower, upper, vel, acc = {}, {}, {}, {}
    for arm in ARMS:
        for name, (lo, hi) in zip(joint_names(arm), WAM_LIMITS):
            lower[name], upper[name] = float(lo), float(hi)
            vel[name], acc[name] = limits[name]
    return JointLimits(lower, upper, vel, acc)


@dataclass
class _Episode:
    """A violation that lasts over consecutive samples counts once."""

    active: bool = False
    count: int = 0


@dataclass
class SafetyMonitor:
    """Checks a run's published joint states; see the module's docstring.

    :param limits: the joint limits.
    :param margins: the measurement margins.
    :param contact: the contact check of a configuration (None: contacts are not checked).
    """

    limits: JointLimits
    margins: Margins = field(default_factory=Margins)
    contact: Optional[ContactCheck] = None
    samples: int = 0
    details: List[str] = field(default_factory=list)
    reported_collisions: int = 0
    _episodes: Dict[Tuple[str, str], _Episode] = field(default_factory=dict)
    _joints: Dict[str, float] = field(default_factory=dict)
    #: joint -> (stamp, velocity) of the sample an acceleration is measured from.
    _anchor: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    _last_stamp: Optional[float] = None

    def _note(self, key: Tuple[str, str], violated: bool, text: str, *args) -> None:
        """``text.format(*args)`` describes a new episode; it is only formatted for one (most
        samples violate nothing: formatting every check's text would cost more than the check)."""
        ep = self._episodes.get(key)
        if ep is None:
            ep = self._episodes[key] = _Episode()
        if violated and not ep.active:
            ep.count += 1
            if len(self.details) < MAX_DETAILS:
                self.details.append(text.format(*args))
        ep.active = violated

    def sample(
        self,
        stamp: float,
        names: Sequence[str],
        positions: Sequence[float],
        velocities: Sequence[float] = (),
    ) -> None:
        """One published joint state (stamp in simulated s). A stamp that does not advance adds
        nothing (the same state again); one that goes back (a reset of the world) starts the
        acceleration measurement afresh."""
        stamp = float(stamp)
        if self._last_stamp is not None and stamp <= self._last_stamp:
            if stamp < self._last_stamp:
                self._anchor.clear()
                self._last_stamp = stamp
            return
        self._last_stamp = stamp
        self.samples += 1
        lim, m = self.limits, self.margins
        qd = list(velocities) if len(velocities) == len(names) else [None] * len(names)
        for name, q, v in zip(names, positions, qd):
            if name not in lim.lower:
                continue  # not a WAM joint (a gripper's)
            q = float(q)
            self._joints[name] = q
            bad = not np.isfinite(q) or not (
                lim.lower[name] - m.position <= q <= lim.upper[name] + m.position
            )
            self._note(
                (name, "position"),
                bad,
                "t={:.3f} s: {} at {:.4f} rad, outside [{}, {}]",
                stamp,
                name,
                q,
                lim.lower[name],
                lim.upper[name],
            )
            if v is None:
                continue
            v = float(v)
            vmax = lim.velocity[name] * (1.0 + m.velocity)
            self._note(
                (name, "velocity"),
                not np.isfinite(v) or abs(v) > vmax,
                "t={:.3f} s: {} at {:.3f} rad/s, limit {}",
                stamp,
                name,
                v,
                lim.velocity[name],
            )
            self._check_acceleration(name, stamp, v)
        if self.contact is not None:
            joints = {
                arm: [self._joints[n] for n in joint_names(arm)]
                for arm in ARMS
                if all(n in self._joints for n in joint_names(arm))
            }
            hit = self.contact(joints) if len(joints) == len(ARMS) else None
            self._note(("robot", "contact"), hit is not None, "t={:.3f} s: {}", stamp, hit)

    def _check_acceleration(self, name: str, stamp: float, v: float) -> None:
        anchor = self._anchor.get(name)
        if anchor is None:
            self._anchor[name] = (stamp, v)
            return
        t0, v0 = anchor
        dt = stamp - t0
        if dt < self.margins.acceleration_window:
            return
        a = (v - v0) / dt
        amax = self.limits.acceleration[name] * (1.0 + self.margins.acceleration)
        self._note(
            (name, "acceleration"),
            abs(a) > amax,
            "t={:.3f} s: {} accelerated at {:.3f} rad/s^2 over {:.3f} s, limit {}",
            stamp,
            name,
            a,
            dt,
            self.limits.acceleration[name],
        )
        self._anchor[name] = (stamp, v)

    def reported_collision(self, text: str) -> None:
        """A collision a controller reported (its goal aborted because of it)."""
        self.reported_collisions += 1
        if len(self.details) < MAX_DETAILS:
            self.details.append(f"controller: {text}")

    def counts(self) -> Tuple[int, int]:
        """(collisions, limit violations) so far."""
        contacts = sum(ep.count for (_, kind), ep in self._episodes.items() if kind == "contact")
        limits = sum(ep.count for (_, kind), ep in self._episodes.items() if kind != "contact")
        return contacts + self.reported_collisions, limits

    def verdict(self, strategy: str, mistakes: Optional[int]) -> dict:
        """The run's safety record: ``ok`` (no collision, no limit violation, no mistake a careful
        strategy must not make, and joint states were heard at all), the counts, the samples
        checked and the first violations described."""
        collisions, violations = self.counts()
        careful = strategy in CAREFUL_STRATEGIES
        bad_mistakes = int(mistakes or 0) if careful else 0
        details = list(self.details)
        if bad_mistakes:
            details.append(f"strategy {strategy}: {bad_mistakes} piece(s) at another's cavity")
        if self.samples == 0:
            details.append("no joint states heard: nothing was checked")
        return {
            "ok": collisions == 0 and violations == 0 and bad_mistakes == 0 and self.samples > 0,
            "collisions": collisions,
            "limit_violations": violations,
            "forbidden_mistakes": bad_mistakes,
            "samples": self.samples,
            "contacts_checked": self.contact is not None,
            "violations": details,
        }


def live_contact_check(world) -> ContactCheck:
    """The contact check of the :class:`~dual_arm_htn.sim.world.World` whose joint states are
    checked, in the state it publishes (the joints given are where it is):
    :meth:`~dual_arm_htn.sim.world.World.contact`, the collision test its physics stops an arm with
    (an arm against the other, the fixed set-up or its own shoulder; contacts with pieces are
    grasps, not collisions). Not thread-safe: call it where the world is stepped."""

    def check(_joints: Mapping[str, Sequence[float]]) -> Optional[str]:
        return world.contact()

    return check
