"""Following joint trajectories: checking a trajectory against the robot, its reference (a cubic
Hermite spline through the points, sampled at the physics rate) and the loop that drives the
position-control motors along it in simulated time."""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Callable, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb

from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.robot import Robot

if TYPE_CHECKING:  # the world drives this module; only its type is named here
    from dual_arm_htn.sim.world import World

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


def hermite_coeffs(t0, t1, q0, q1, v0, v1):
    """Polynomial coefficients in s = (t - t0) / h of the cubic Hermite segment between two points:
    (a, b, c, d, t0, h) with q(s) = a + b s + c s^2 + d s^3."""
    h = t1 - t0
    m0, m1 = v0 * h, v1 * h
    a = q0
    b = m0
    c = -3.0 * q0 - 2.0 * m0 + 3.0 * q1 - m1
    d = 2.0 * q0 + m0 - 2.0 * q1 + m1
    return a, b, c, d, t0, h


def sample_reference(times: np.ndarray, qs, vs, dt: float) -> Tuple[np.ndarray, np.ndarray]:
    """The reference (positions, velocities), (ticks, joints) each, at every physics tick after the
    start (t = dt, 2 dt, ... up to the last point, the last tick clamped to it): the whole Hermite
    spline at once, so that a tick only indexes it."""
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
    return ref_q, ref_qd


def follow(
    world: "World",
    joint_names: Sequence[str],
    points: Sequence[Point],
    on_tick: Optional[Callable[[float], None]] = None,
    should_stop: Optional[Callable[[], bool]] = None,
) -> Tuple[bool, str, float]:
    """:meth:`World.execute <dual_arm_htn.sim.world.World.execute>`: follow a trajectory in
    simulated time with position control at the physics rate."""
    robot, dt = world.robot, world.dt
    c = world.params["control"]
    t_start = world.sim_time
    try:
        names, times, qs, vs = check_trajectory(
            robot, joint_names, points, float(c["start_tolerance"]), dt
        )
    except SimError as e:
        return False, str(e), 0.0
    arms = arms_of(names)
    idx = [robot.joint_index[n] for n in names]
    # Per-arm ordering of the commanded columns.
    cols = {a: [names.index(n) for n in robot.arm_joints[a]] for a in arms}
    ref_q, ref_qd = sample_reference(times, qs, vs, dt)
    n_ticks = len(ref_q)
    # Every commanded arm in one motor call a tick (columns in the motors' order).
    motor_idx, forces, kp, kd = robot.motor_args
    order = [c for a in arms for c in cols[a]]
    joints = [j for a in arms for j in motor_idx[a]]
    ql, qdl = ref_q[:, order].tolist(), ref_qd[:, order].tolist()
    motor = functools.partial(
        robot.pb_motor,
        robot.id,
        joints,
        pb.POSITION_CONTROL,
        forces=forces * len(arms),
        positionGains=kp * len(arms),
        velocityGains=kd * len(arms),
    )
    poll = int(c["cancel_check_every"])
    step = world.step
    for k in range(1, n_ticks + 1):
        motor(targetPositions=ql[k - 1], targetVelocities=qdl[k - 1])
        hit = step(k)
        if on_tick:
            on_tick(world.sim_time)
        if hit:
            robot.stop_here(arms)
            return (
                False,
                f"{hit} at t={world.sim_time - t_start:.2f} s of the trajectory",
                world.sim_time - t_start,
            )
        if should_stop and k % poll == 0 and should_stop():
            robot.stop_here(arms)
            return False, "cancelled", world.sim_time - t_start
    goal = qs[-1]
    for a in arms:
        robot.hold[a] = goal[cols[a]]
        robot.command(a, goal[cols[a]], np.zeros(N_JOINTS))
    tol = float(c["arrival_tolerance"])
    extra = int(round(float(c["settle_time"]) / dt))
    for k in range(extra + 1):
        cur = np.array([s[0] for s in robot.pb_states(robot.id, idx)])
        err = np.abs(cur - goal)
        if err.max() <= tol:
            return True, "", world.sim_time - t_start
        if k == extra:
            break
        hit = step(n_ticks + k + 1)
        if on_tick:
            on_tick(world.sim_time)
        if hit:
            robot.stop_here(arms)
            return False, f"{hit} while settling", world.sim_time - t_start
    worst = int(np.argmax(err))
    return (
        False,
        f"did not arrive: {names[worst]} is {err[worst]:.4f} rad from its goal after settling",
        world.sim_time - t_start,
    )
