"""Following joint trajectories: checking a trajectory against the robot, its reference (a cubic
Hermite spline through the points, sampled at the physics rate), the tolerances it keeps to and one
arm's motion along it (:class:`Motion`: waiting for its start, running, settling), which the world
steps together with the other arm's."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.profiles import hermite_coeffs
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.robot import Robot

#: ``(time_from_start, positions, velocities or None)``
Point = Tuple[float, Sequence[float], Optional[Sequence[float]]]


def check_trajectory(
    robot: Robot,
    joint_names: Sequence[str],
    points: Sequence[Point],
    start_tolerance: float,
    dt: float,
):
    """A trajectory checked against the robot and completed from its current state.

    :param start_tolerance: how far (rad) a first point at t=0 may be from the current state.
    :param dt: the physics time step (a single point is held for one step).
    :returns: (names, times, positions, velocities): times from 0, the first point the current
        state, every velocity filled in (central differences where absent, 0 at both ends).
    :raises SimError: what is wrong with it.
    """
    names = list(joint_names)
    if len(names) not in (N_JOINTS, 2 * N_JOINTS) or len(set(names)) != len(names):
        raise SimError(
            f"a trajectory names 7 joints of one arm or 14 of both, got {len(names)} ({names})"
        )
    unknown = [n for n in names if n not in robot.joint_index]
    if unknown:
        raise SimError(f"unknown joint names {unknown}")
    arms = arms_of(names)
    if sorted(names) != sorted(n for a in arms for n in robot.arm_joints[a]):
        raise SimError(f"the joints must be all 7 of each moved arm, got {names}")
    if len(points) == 0:
        raise SimError("the trajectory has no points")
    cur = dict(
        zip(
            robot.arm_joints["picker"] + robot.arm_joints["catcher"],
            np.concatenate([robot.joint_positions(a) for a in ARMS]),
        )
    )
    cur = np.array([cur[n] for n in names])
    times, qs, vs = [], [], []
    for i, pt in enumerate(points):
        t, q, v = pt
        if not math.isfinite(t) or t < 0:
            raise SimError(f"point {i}: time_from_start {t} must be finite and >= 0")
        if times and t <= times[-1]:
            raise SimError(f"point {i}: times must increase strictly ({t} after {times[-1]})")
        try:
            q = robot.validate_positions(names, q)
        except SimError as e:
            raise SimError(f"point {i}: {e}") from None
        if v is not None and len(v) > 0:
            v = np.asarray(v, dtype=float)
            if v.shape != (len(names),) or not np.all(np.isfinite(v)):
                raise SimError(f"point {i}: velocities must be {len(names)} finite values or empty")
        else:
            v = None
        times.append(float(t))
        qs.append(q)
        vs.append(v)
    if times[0] < 1e-9:
        dev = np.abs(qs[0] - cur).max()
        if dev > start_tolerance:
            raise SimError(
                f"the first point differs from the current state by {dev:.3f} rad "
                f"(> {start_tolerance} rad)"
            )
        qs[0] = cur
        vs[0] = np.zeros(len(names))
    else:
        times.insert(0, 0.0)
        qs.insert(0, cur)
        vs.insert(0, np.zeros(len(names)))
    if len(times) < 2:
        # A single point at t=0: hold it for one step.
        times.append(dt)
        qs.append(qs[0])
        vs.append(np.zeros(len(names)))
    vs[-1] = np.zeros(len(names)) if vs[-1] is None else vs[-1]
    for i in range(1, len(times) - 1):
        if vs[i] is None:  # central difference of the neighbouring points
            vs[i] = (qs[i + 1] - qs[i - 1]) / (times[i + 1] - times[i - 1])
    return names, np.array(times), qs, vs


def arms_of(names: Sequence[str]) -> List[str]:
    """The arms whose joints ``names`` lists, in :data:`ARMS` order."""
    return [a for a in ARMS if any(n.startswith(a + "_") for n in names)]


#: The gap between where an arm's motors hold it and where its measured joints are (their
#: steady-state error under load, a few 1e-4 rad) is carried by a motion's reference at its start
#: and blended out over at least this long (s) ...
START_BLEND_MIN = 0.1
#: ... and over long enough that blending it out adds at most this acceleration (rad/s^2) to the
#: trajectory's own, or over the whole trajectory when it is shorter.
START_BLEND_ACCELERATION = 0.02
#: The largest second derivative of the quintic smoothstep 10 u^3 - 15 u^4 + 6 u^5 (10 / sqrt 3).
_SMOOTHSTEP_MAX_ACCEL = 10.0 / math.sqrt(3.0)


def start_blend(gap: np.ndarray, duration: float) -> float:
    """How long (s) a motion blends out the ``gap`` (rad, per joint) between its start and its
    trajectory's first point: at least :data:`START_BLEND_MIN`, long enough that the blend adds
    at most :data:`START_BLEND_ACCELERATION`, at most ``duration``."""
    worst = float(np.max(np.abs(gap))) if len(gap) else 0.0
    need = math.sqrt(_SMOOTHSTEP_MAX_ACCEL * worst / START_BLEND_ACCELERATION)
    return min(float(duration), max(START_BLEND_MIN, need))


def sample_reference(
    times: np.ndarray, qs, vs, dt: float, start: Optional[np.ndarray] = None
) -> Tuple[np.ndarray, np.ndarray]:
    """The reference (positions, velocities), (ticks, joints) each, at every physics tick after the
    start (t = dt, 2 dt, ... up to the last point, the last tick clamped to it): the whole Hermite
    spline at once, so that a tick only indexes it.

    :param start: where the motion starts (rad; default the first point): the difference from
        the first point is added to the spline and blended out with a quintic smoothstep over
        :func:`start_blend` seconds, so that the reference leaves ``start`` smoothly instead of
        the first segment taking up the difference (a short segment turns a tenth of a
        millimetre into an acceleration over the limit)."""
    n_ticks = int(math.ceil(times[-1] / dt - 1e-9))
    tk = np.minimum(np.arange(1, n_ticks + 1) * dt, times[-1])
    seg = np.clip(np.searchsorted(times, tk, side="left") - 1, 0, len(times) - 2)
    coeffs = [
        hermite_coeffs(times[i], times[i + 1], qs[i], qs[i + 1], vs[i], vs[i + 1])
        for i in range(len(times) - 1)
    ]
    a_, b_, c_, d_ = (np.array([cf[j] for cf in coeffs])[seg] for j in range(4))
    t0 = np.array([cf[4] for cf in coeffs])[seg][:, None]
    h = np.array([cf[5] for cf in coeffs])[seg][:, None]
    sv = (tk[:, None] - t0) / h
    ref_q = a_ + sv * (b_ + sv * (c_ + sv * d_))
    ref_qd = (b_ + sv * (2.0 * c_ + 3.0 * sv * d_)) / h
    if start is not None:
        gap = np.asarray(start, dtype=float) - np.asarray(qs[0], dtype=float)
        if np.any(gap != 0.0):
            span = start_blend(gap, float(times[-1]))
            u = np.minimum(tk / span, 1.0)[:, None]
            rest = 1.0 - u**3 * (10.0 - 15.0 * u + 6.0 * u**2)  # 1 at the start, 0 from span on
            ref_q = ref_q + gap * rest
            ref_qd = ref_qd - gap * (30.0 * u**2 * (1.0 - u) ** 2) / span
    return ref_q, ref_qd


# How a motion ended.
SUCCEEDED = "succeeded"
#: A collision or a path tolerance broken: the arm stopped where it was.
PATH_TOLERANCE = "path_tolerance"
#: Not at the goal within the goal tolerances by the end plus the goal time tolerance.
GOAL_TOLERANCE = "goal_tolerance"
#: Cancelled, or preempted by the arm's next motion: the arm stopped where it was.
CANCELLED = "cancelled"

# Where a motion is.
WAITING, RUNNING, SETTLING, DONE = "waiting", "running", "settling", "done"


class JointNamesError(SimError):
    """A trajectory names joints that are not those of the arm it is for."""


@dataclass
class Tolerances:
    """What a motion keeps to, per joint of its arm in joint order (inf: not checked).

    :param path_position: how far (rad) each joint may be from the reference while it runs.
    :param path_velocity: how far (rad/s) each joint's velocity may be from the reference's.
    :param goal_position: how far (rad) each joint may be from the last point to have arrived.
    :param goal_velocity: how fast (rad/s) each joint may still move to have arrived.
    :param goal_time: how long (s) after the last point's time the arm may take to arrive.
    """

    path_position: np.ndarray
    path_velocity: np.ndarray
    goal_position: np.ndarray
    goal_velocity: np.ndarray
    goal_time: float

    @classmethod
    def defaults(cls, control: dict) -> "Tolerances":
        """The defaults of ``config/sim.yaml``'s ``control`` section: ``path_tolerance`` (0: not
        checked), ``arrival_tolerance``, no velocity checks, ``settle_time``."""
        path = float(control["path_tolerance"])
        return cls(
            np.full(N_JOINTS, path if path > 0 else np.inf),
            np.full(N_JOINTS, np.inf),
            np.full(N_JOINTS, float(control["arrival_tolerance"])),
            np.full(N_JOINTS, np.inf),
            float(control["settle_time"]),
        )

    def overridden(
        self,
        joints: Sequence[str],
        path: Dict[str, Tuple[float, float]],
        goal: Dict[str, Tuple[float, float]],
        goal_time: float,
    ) -> "Tolerances":
        """These tolerances with a request's (control_msgs' conventions): ``path`` and ``goal`` map
        a joint name to (position, velocity); a value > 0 replaces the default, 0 keeps it, < 0
        removes the check; ``goal_time`` > 0 replaces the default, 0 keeps it.

        :param joints: the arm's joint names (the order of the arrays).
        :raises SimError: a name that is not one of ``joints``, a value that is NaN or infinite.
        """
        out = Tolerances(*(np.array(a, dtype=float) for a in self.as_tuple()[:4]), self.goal_time)
        arrays = {
            "path": (out.path_position, out.path_velocity),
            "goal": (out.goal_position, out.goal_velocity),
        }
        for kind, spec in (("path", path), ("goal", goal)):
            for name, values in spec.items():
                if name not in joints:
                    raise SimError(f"{kind} tolerance for {name!r}, not a joint of {list(joints)}")
                i = list(joints).index(name)
                for array, v in zip(arrays[kind], values):
                    if not math.isfinite(v):
                        raise SimError(f"{kind} tolerance of {name} must be finite, got {v}")
                    if v > 0:
                        array[i] = v
                    elif v < 0:
                        array[i] = np.inf
        if not (math.isfinite(goal_time) and goal_time >= 0):
            raise SimError(f"goal_time_tolerance must be finite and >= 0, got {goal_time}")
        if goal_time > 0:
            out.goal_time = float(goal_time)
        return out

    def as_tuple(self):
        """The five fields in order."""
        return (
            self.path_position,
            self.path_velocity,
            self.goal_position,
            self.goal_velocity,
            self.goal_time,
        )


@dataclass
class Outcome:
    """How an arm's motion ended.

    :param arm: the arm.
    :param status: :data:`SUCCEEDED`, :data:`PATH_TOLERANCE`, :data:`GOAL_TOLERANCE` or
        :data:`CANCELLED`.
    :param error: which check failed ("" on success).
    :param duration: simulated seconds from the motion's start to its end.
    """

    arm: str
    status: str
    error: str
    duration: float


class Motion:
    """One arm following one checked trajectory: waiting for its start time, running along its
    reference, then settling at its last point. The world steps it (:meth:`World.tick
    <dual_arm_htn.sim.world.World.tick>`).

    :param arm: the arm.
    :param times: the points' times from the start (s), the first 0.
    :param qs: the points' positions (rad), in the arm's joint order; the first is the arm's
        state when the trajectory was checked (:meth:`begin` starts from where it is held).
    :param vs: the points' velocities (rad/s), in the same order.
    :param start: simulated time of the start (s).
    :param tolerances: what it keeps to.
    :param dt: the physics time step (s).
    :param joints: the arm's joint names (for the messages).
    """

    def __init__(self, arm, times, qs, vs, start, tolerances: Tolerances, dt, joints):
        self.arm = arm
        self.start = float(start)
        self.tol = tolerances
        self.joints = list(joints)
        self.goal = np.asarray(qs[-1], dtype=float)
        self.duration = float(times[-1])
        self.phase = WAITING
        self._times, self._qs, self._vs, self._dt = times, list(qs), list(vs), dt
        self._start_q = np.asarray(qs[0], dtype=float)  # where it starts (begin: where held)
        #: a path tolerance is checked (every step: the joint states are read)
        self.check_path = bool(
            np.isfinite(tolerances.path_position).any()
            or np.isfinite(tolerances.path_velocity).any()
        )
        self._extra = int(round(tolerances.goal_time / dt))
        self.k = 0  # reference ticks commanded
        self._settled = 0  # ticks spent settling

    def begin(self, now: float, held: np.ndarray) -> None:
        """Start at simulated time ``now`` from ``held``, the positions the arm's motors hold (the
        last target they were given), as joint_trajectory_controller starts a trajectory from its
        desired state rather than the measured one: a loaded joint rests a little short of its
        target, and a reference that began where it was measured would move the motors' target
        by that error at once, a jolt the joint follows within a step. The difference from the
        trajectory's first point (the state when it was checked) is blended out
        (:func:`sample_reference`). The reference is sampled, and the ticks between the start
        time and ``now`` (a start in the past) are skipped, as a controller that receives a
        trajectory late starts it where it should be by then."""
        self._start_q = np.array(held, dtype=float)
        self.ref_q, self.ref_qd = sample_reference(
            self._times, self._qs, self._vs, self._dt, start=self._start_q
        )
        self.ql, self.qdl = self.ref_q.tolist(), self.ref_qd.tolist()
        self.n = len(self.ql)
        self.k = min(self.n, max(0, int(round((now - self.start) / self._dt))))
        self.phase = RUNNING if self.k < self.n else SETTLING

    def desired(self) -> Tuple[np.ndarray, np.ndarray]:
        """The reference (positions, velocities) commanded last, or the goal at rest."""
        if self.phase is RUNNING and self.k > 0:
            return self.ref_q[self.k - 1], self.ref_qd[self.k - 1]
        if self.phase is SETTLING:
            return self.goal, np.zeros(N_JOINTS)
        return self._start_q, np.zeros(N_JOINTS)

    def stepped(self, robot: Robot, now: float) -> Optional[Outcome]:
        """After a physics step of the running or settling motion (a running one's step counted
        in ``k`` already): its outcome, or None."""
        if self.phase is RUNNING:
            if self.check_path:
                broken = self._path_error(robot, self.k - 1, now)
                if broken:
                    return self.stop(robot, PATH_TOLERANCE, broken, now)
            if self.k < self.n:
                return None
            self.phase = SETTLING
            robot.hold[self.arm] = self.goal
            robot.command(self.arm, self.goal, np.zeros(N_JOINTS))
        else:
            self._settled += 1
        return self._arrival(robot, now)

    def _states(self, robot: Robot) -> Tuple[np.ndarray, np.ndarray]:
        states = robot.pb_states(robot.id, robot.motor_args[0][self.arm])
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _path_error(self, robot: Robot, k: int, now: float) -> str:
        q, qd = self._states(robot)
        for what, err, tol, unit in (
            ("", np.abs(q - self.ref_q[k]), self.tol.path_position, "rad"),
            (" velocity", np.abs(qd - self.ref_qd[k]), self.tol.path_velocity, "rad/s"),
        ):
            over = err - tol
            if (over > 0).any():
                i = int(np.argmax(over))
                return (
                    f"path tolerance: {self.joints[i]}{what} is {err[i]:.4f} {unit} from the "
                    f"reference (> {tol[i]:g}) at t={now - self.start:.2f} s of the trajectory"
                )
        return ""

    def _arrival(self, robot: Robot, now: float) -> Optional[Outcome]:
        q, qd = self._states(robot)
        err, speed = np.abs(q - self.goal), np.abs(qd)
        if (err <= self.tol.goal_position).all() and (speed <= self.tol.goal_velocity).all():
            return Outcome(self.arm, SUCCEEDED, "", now - self.start)
        if self._settled < self._extra:
            return None
        over = err - self.tol.goal_position
        if (over > 0).any():
            i = int(np.argmax(over))
            why = f"{self.joints[i]} is {err[i]:.4f} rad from its goal"
        else:
            i = int(np.argmax(speed - self.tol.goal_velocity))
            why = f"{self.joints[i]} still moves at {speed[i]:.4f} rad/s"
        return Outcome(
            self.arm, GOAL_TOLERANCE, f"did not arrive: {why} after settling", now - self.start
        )

    def stop(self, robot: Robot, status: str, error: str, now: float) -> Outcome:
        """End the motion here: the arm holds where it is."""
        robot.stop_here([self.arm])
        self.phase = DONE
        return Outcome(self.arm, status, error, max(0.0, now - self.start))


class StampError(SimError):
    """A trajectory stamped further in the past than its own duration."""


class StampedStarts:
    """When goals start (simulated s), so that the goals sent with one stamp, a two-arm motion's,
    start in one physics step without a jump, even when they arrive after it.

    A goal without a stamp starts at once; one stamped in the future at its stamp. One stamped in
    the past (its sender was slow, or read an older clock) starts from its beginning at once
    rather than where it should be by now (which would make the arm jump), unless a goal of the
    other arm with the same stamp has already started: then at that start, to stay in step with
    it, when that start is at most ``sync_window`` ago (the partner skips the ticks since, a
    reference a few milliseconds on). A partner that comes later than that is refused: joining
    would start it part-way along its trajectory (the arm would jump), and starting it from its
    beginning would leave it out of step with its partner (the two-arm motion was checked for
    collisions in step). A second goal of the same arm with a stamp it used is a new motion, not
    a partner. A goal stamped longer ago than its own duration is refused.

    After a stamped start, :attr:`sync_until` says until when simulated time must flow at the wall
    rate (``sync_window`` simulated s later): a second goal sent back to back with the first then
    arrives within a few simulated milliseconds of their start, not the tenths of a second the
    physics would run ahead meanwhile.

    :param sync_window: simulated s after a stamped start that time flows at the wall rate, and
        the latest a partner may join it.
    """

    #: simulated s after which a stamp's start is forgotten
    MEMORY = 60.0

    def __init__(self, sync_window: float):
        self.sync_window = float(sync_window)
        self.sync_until = -math.inf
        # stamp -> (start, the arms whose goals started with it)
        self._starts: Dict[float, Tuple[float, frozenset]] = {}

    def start(self, stamp: float, now: float, duration: float, arm: str) -> float:
        """The start of ``arm``'s goal stamped ``stamp`` (simulated s; 0: none) received at
        ``now``.

        :raises StampError: the stamp lies more than ``duration`` in the past, or its partner
            started more than ``sync_window`` ago.
        """
        if stamp == 0.0:
            return now
        if stamp < now - duration:
            raise StampError(
                f"the trajectory was to start at {stamp:.3f} s, {now - stamp:.3f} s ago: longer "
                f"ago than its duration ({duration:.3f} s)"
            )
        known = self._starts.get(stamp)
        if known is not None and arm not in known[1]:
            start, arms = known
            if now - start > self.sync_window + 1e-9:
                raise StampError(
                    f"the goal of the same stamp ({stamp:.3f} s) started {now - start:.3f} s ago "
                    f"(> {self.sync_window} s): joining it would start this one part-way along, "
                    f"starting it now would leave it out of step"
                )
            self._starts[stamp] = (start, arms | {arm})
        else:
            self._starts = {s: v for s, v in self._starts.items() if v[0] > now - self.MEMORY}
            start = max(stamp, now)
            self._starts[stamp] = (start, frozenset({arm}))
        self.sync_until = max(self.sync_until, start + self.sync_window)
        return start

    def clear(self) -> None:
        """Forget every start (the simulation was reset: its time starts again)."""
        self._starts.clear()
        self.sync_until = -math.inf
