"""The world's blocking calls, for the tests, the benchmarks and the world demo: each runs the
physics until it is done (a component of :class:`~dual_arm_htn.sim.world.World`, whose ``dwell``,
``execute`` and ``gripper`` are these). The driver does not use them: it steps the world itself
(:meth:`World.tick <dual_arm_htn.sim.world.World.tick>`), one physics step at a time between its
ROS work.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Optional, Sequence, Tuple

from dual_arm_htn.sim import trajectory
from dual_arm_htn.sim.gripper import GripperResult
from dual_arm_htn.sim.params import SimError

if TYPE_CHECKING:  # the world holds this component: a type only, no import cycle at run time
    from dual_arm_htn.sim.world import World


class BlockingCalls:
    """Dwell, execute a trajectory, work the gripper: each until it is done, through the world's
    stepping (``busy``, ``tick``, ``advance``, ``add_motion``, ``cancel``, ``start_gripper``).

    :param world: the world they step.
    """

    def __init__(self, world: "World"):
        self.world = world

    @staticmethod
    def _busy_error() -> str:
        return "the robot is busy (a trajectory or a gripper command is under way)"

    def dwell(self, seconds: float, on_tick: Optional[Callable[[float], None]] = None) -> float:
        """Let simulated time pass with the robot holding still.

        :raises SimError: seconds not in [0, 60], or the robot is busy.
        :returns: the simulated seconds that passed.
        """
        if not (math.isfinite(seconds) and 0.0 <= seconds <= 60.0):
            raise SimError(f"dwell seconds must be in [0, 60], got {seconds}")
        w = self.world
        if w.busy():
            raise SimError(self._busy_error())
        t0 = w.sim_time
        w.robot.hold_still()
        for _ in range(int(round(seconds / w.dt))):
            w.advance()
            if on_tick:
                on_tick(w.sim_time)
        return w.sim_time - t0

    def execute(
        self,
        joint_names: Sequence[str],
        points: Sequence[trajectory.Point],
        on_tick: Optional[Callable[[float], None]] = None,
        should_stop: Optional[Callable[[], bool]] = None,
    ) -> Tuple[bool, str, float]:
        """Follow a joint trajectory now, in simulated time, with position control at the physics
        rate (each arm's part as a :class:`~dual_arm_htn.sim.trajectory.Motion` with the default
        tolerances); a failure of one arm stops the other.

        :param joint_names: the 7 joints of one arm or the 14 of both, any order.
        :param points: ``(time_from_start, positions, velocities or None)`` with strictly increasing
            times; between points the reference is a cubic Hermite spline (velocities estimated when
            absent). If the first point is at t=0 it may differ from the current state by up to
            ``start_tolerance`` and is replaced by it; a first point at t>0 is reached from the
            current state.
        :param on_tick: called with the sim time after every step (the driver publishes /clock).
        :param should_stop: polled every ``cancel_check_every`` steps; True cancels (the arms stop
            where they are).
        :returns: (success, error, duration in simulated seconds).
        """
        w = self.world
        if w.busy():
            return False, self._busy_error(), 0.0
        control = w.params["control"]
        try:
            checked = trajectory.check_trajectory(
                w.robot, joint_names, points, float(control["start_tolerance"]), w.dt
            )
        except SimError as e:
            return False, str(e), 0.0
        t0 = w.sim_time
        for arm in trajectory.arms_of(checked[0]):
            w.add_motion(arm, checked, t0)
        error, k, poll = "", 0, int(control["cancel_check_every"])
        while w.motions:
            k += 1
            for out in w.tick():
                if out.status != trajectory.SUCCEEDED and not error:
                    error = out.error
                    for arm in list(w.motions):
                        w.cancel(arm)
            if on_tick:
                on_tick(w.sim_time)
            if should_stop and w.motions and k % poll == 0 and should_stop():
                for arm in list(w.motions):
                    w.cancel(arm)
                error = error or "cancelled"
        return not error, error, w.sim_time - t0

    def gripper(
        self, command: str, on_tick: Optional[Callable[[float], None]] = None
    ) -> GripperResult:
        """Open or close the picker's gripper now and wait (``gripper.time`` simulated seconds).

        Close: grasps the piece whose centre is within ``grasp_radius`` of picker_tool (a fixed
        constraint keeping the relative pose). Open: releases the held piece by the insertion rule
        (:meth:`Gripper.release <dual_arm_htn.sim.gripper.Gripper.release>`): inserted at its own
        cavity, aligned; a mistake at another shape's (counted; back where it was picked up); does
        not fit elsewhere near the sphere (back, success False); over the table put down under the
        TCP, upright with its yaw kept.
        """
        w = self.world
        if w.busy():
            return GripperResult(False, self._busy_error(), w.held, "", False, 0.0)
        try:
            w.start_gripper(command)
        except SimError as e:
            return GripperResult(False, str(e), w.held, "", False, 0.0)
        w.robot.hold_still()
        while True:
            ended = w.tick()
            if on_tick:
                on_tick(w.sim_time)
            if ended:
                return ended[0]
