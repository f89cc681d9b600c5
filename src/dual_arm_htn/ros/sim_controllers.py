"""The simulated robot's controllers as a real cell's: one ``control_msgs/FollowJointTrajectory``
action server per arm (``<arm>/arm_controller/follow_joint_trajectory``) and the picker's
``control_msgs/GripperCommand`` (``picker/gripper_controller/gripper_cmd``).

actionlib calls the goal and cancel callbacks in its own threads; they only queue the work for the
driver's main thread, which alone touches the :class:`~dual_arm_htn.sim.world.World` (PyBullet is
not thread-safe) and answers the goal handles (:meth:`ArmController.on_goal` ...).

Follow joint trajectory, as joint_trajectory_controller does: a goal names the arm's 7 joints in any
order; ``trajectory.header.stamp`` 0 starts it on arrival, a stamp in the future at that simulated
time (the arm holds still until then; goals with the same stamp start in the same physics step), a
stamp in the past from its beginning at once, or with the other arm's goal of the same stamp that
started at most ``driver/sync_window`` before
(:class:`~dual_arm_htn.sim.trajectory.StampedStarts`: no jump; a real controller, whose time is
the wall's, would start it where it should be by now); a later partner, or a stamp older than the
trajectory's duration, is refused (``OLD_HEADER_TIMESTAMP``, the error string says which). A trajectory starts from the positions the arm's
motors hold, its desired state, not from the measured joints (a loaded joint rests a little short of
its target; :meth:`~dual_arm_htn.sim.trajectory.Motion.begin`). A new goal preempts the arm's
current one. Tolerances follow control_msgs (0: the driver's default of config/sim.yaml, -1:
unchecked); acceleration tolerances are not checked (the simulation gives no joint
accelerations). A collision stops the arm and aborts with ``PATH_TOLERANCE_VIOLATED``.

Gripper command: ``position`` is the gap between the fingers (m). Narrower than the piece between
the fingers, the gripper holds it: the goal succeeds with ``stalled`` true, ``reached_goal`` false,
``position`` the gap it stalled at and ``effort`` the effort it presses with. Otherwise the fingers
go to the gap (at most the open gap; a held piece is let go): ``reached_goal`` true. The result says
nothing about what a release did with the piece.
"""

from __future__ import annotations

import math
from typing import Callable, Dict, Optional, Tuple

import actionlib
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from trajectory_msgs.msg import JointTrajectoryPoint

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryFeedback,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandResult,
)
from dual_arm_htn.sim import trajectory as tr
from dual_arm_htn.sim.gripper import GripperResult
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.world import World

#: The action namespaces (relative names).
ARM_ACTION = "{arm}/arm_controller/follow_joint_trajectory"
GRIPPER_ACTION = "picker/gripper_controller/gripper_cmd"

_R = FollowJointTrajectoryResult
#: How a motion's end is reported: (goal handle method, error code).
_ENDS = {
    tr.SUCCEEDED: ("set_succeeded", _R.SUCCESSFUL),
    tr.PATH_TOLERANCE: ("set_aborted", _R.PATH_TOLERANCE_VIOLATED),
    tr.GOAL_TOLERANCE: ("set_aborted", _R.GOAL_TOLERANCE_VIOLATED),
    tr.CANCELLED: ("set_canceled", _R.SUCCESSFUL),
}


def _server(name: str, spec, queue: Callable, owner) -> actionlib.ActionServer:
    """An action server whose callbacks queue ``owner.on_goal`` / ``owner.on_cancel`` for the main
    thread. Its status timer runs on simulated time (hundreds of ticks a wall second while the
    simulation runs fast): it is stopped, the driver publishes the status at a wall rate."""
    server = actionlib.ActionServer(
        name,
        spec,
        goal_cb=lambda gh: queue(lambda: owner.on_goal(gh)),
        cancel_cb=lambda gh: queue(lambda: owner.on_cancel(gh)),
        auto_start=False,
    )
    server.start()
    timer = getattr(server, "status_timer", None)
    if timer is not None:
        timer.shutdown()
    return server


def _cancel_requested(gh) -> bool:
    return gh.get_goal_status().status in (GoalStatus.RECALLING, GoalStatus.PREEMPTING)


class ArmController:
    """``<arm>/arm_controller/follow_joint_trajectory`` of one arm.

    :param arm: the arm.
    :param world: the world (main thread only).
    :param queue: hands a callable to the main thread.
    :param clock_offset: gives the ROS time (s) of world time 0 (the driver's /clock runs on
        across resets).
    :param starts: when stamped goals start, shared by both arms' controllers.
    """

    def __init__(
        self,
        arm: str,
        world: World,
        queue: Callable,
        clock_offset: Callable[[], float],
        starts: tr.StampedStarts,
    ):
        self.arm = arm
        self.world = world
        self._offset = clock_offset
        self.starts = starts
        self.active = None  # the goal handle whose motion runs or waits
        self.server = _server(ARM_ACTION.format(arm=arm), FollowJointTrajectoryAction, queue, self)

    # --- main thread --------------------------------------------------------------------------------
    def on_goal(self, gh) -> None:
        """Check a new goal and start its motion (preempting the current one), or refuse it."""
        if _cancel_requested(gh):
            gh.set_canceled(_R(error_code=_R.SUCCESSFUL, error_string="cancelled"), "cancelled")
            return
        goal = gh.get_goal()
        traj = goal.trajectory
        names = list(traj.joint_names)
        points = [
            (
                p.time_from_start.to_sec(),
                list(p.positions),
                list(p.velocities) if p.velocities else None,
            )
            for p in traj.points
        ]
        offset = self._offset()
        try:
            if sorted(names) != sorted(self.world.arm_joints[self.arm]):
                raise tr.JointNamesError(
                    f"a goal of {ARM_ACTION.format(arm=self.arm)} names the {self.arm}'s 7 joints "
                    f"{self.world.arm_joints[self.arm]} (any order), got {names}"
                )
            duration = points[-1][0] if points else 0.0
            stamp = traj.header.stamp.to_sec()
            start = self.starts.start(
                stamp - offset if stamp else 0.0, self.world.sim_time, duration, self.arm
            )
            tolerances = tr.Tolerances.defaults(self.world.params["control"]).overridden(
                self.world.arm_joints[self.arm],
                {t.name: (t.position, t.velocity) for t in goal.path_tolerance},
                {t.name: (t.position, t.velocity) for t in goal.goal_tolerance},
                goal.goal_time_tolerance.to_sec(),
            )
            old = self.world.start_motion(self.arm, names, points, start, tolerances)
        except tr.JointNamesError as e:
            return self._refuse(gh, _R.INVALID_JOINTS, str(e))
        except tr.StampError as e:
            return self._refuse(gh, _R.OLD_HEADER_TIMESTAMP, str(e))
        except SimError as e:
            return self._refuse(gh, _R.INVALID_GOAL, str(e))
        gh.set_accepted()
        if old is not None and self.active is not None:
            self.ended(old)
        self.active = gh

    def _refuse(self, gh, code: int, why: str) -> None:
        rospy.logwarn("%s: goal refused: %s", ARM_ACTION.format(arm=self.arm), why)
        gh.set_rejected(_R(error_code=code, error_string=why), why)

    def on_cancel(self, gh) -> None:
        """Stop the arm if ``gh`` is its current goal (a goal not yet started is cancelled by
        :meth:`on_goal`)."""
        if self.active is not None and gh == self.active:
            out = self.world.cancel(self.arm, "cancelled")
            if out is not None:
                self.ended(out)

    def ended(self, out: tr.Outcome) -> None:
        """Report the end of the current goal's motion."""
        gh, self.active = self.active, None
        if gh is None:
            return
        method, code = _ENDS[out.status]
        if out.status != tr.SUCCEEDED:
            rospy.loginfo("%s: %s", ARM_ACTION.format(arm=self.arm), out.error)
        getattr(gh, method)(_R(error_code=code, error_string=out.error), out.error)

    def feedback(self, stamp: rospy.Time) -> None:
        """Publish desired / actual / error of the current goal's running motion."""
        m = self.world.motions.get(self.arm)
        if self.active is None or m is None or m.phase == tr.WAITING:
            return
        want_q, want_qd = m.desired()
        q, qd = self.world.joint_positions(self.arm), self.world.joint_velocities(self.arm)
        fb = FollowJointTrajectoryFeedback(joint_names=list(m.joints))
        fb.header.stamp = stamp
        t = rospy.Duration.from_sec(max(0.0, self.world.sim_time - m.start))
        fb.desired = _point(want_q, want_qd, t)
        fb.actual = _point(q, qd, t)
        fb.error = _point(np.subtract(want_q, q), np.subtract(want_qd, qd), t)
        self.active.publish_feedback(fb)


def _point(q, qd, t: rospy.Duration) -> JointTrajectoryPoint:
    return JointTrajectoryPoint(
        positions=[float(v) for v in q], velocities=[float(v) for v in qd], time_from_start=t
    )


class GripperController:
    """``picker/gripper_controller/gripper_cmd``.

    :param world: the world (main thread only).
    :param queue: hands a callable to the main thread.
    """

    def __init__(self, world: World, queue: Callable):
        self.world = world
        g = world.params["gripper"]
        self.open_gap = float(g["open_gap"])
        self.default_effort = float(g["max_effort"])
        self.active: Optional[Tuple[object, float, float]] = None  # (handle, gap, effort)
        self.server = _server(GRIPPER_ACTION, GripperCommandAction, queue, self)

    def on_goal(self, gh) -> None:
        """Start the command, or refuse it (a bad gap, a command still under way)."""
        if _cancel_requested(gh):
            gh.set_canceled(self._result(0.0, 0.0, False, False), "cancelled")
            return
        cmd = gh.get_goal().command
        gap, effort = float(cmd.position), float(cmd.max_effort)
        why = ""
        if not (math.isfinite(gap) and gap >= 0.0):
            why = f"position must be a finite gap >= 0 m, got {gap}"
        elif not math.isfinite(effort):
            why = f"max_effort must be finite, got {effort}"
        elif self.world.hand.busy:
            why = "the gripper is still carrying out its last command"
        if why:
            rospy.logwarn("%s: goal refused: %s", GRIPPER_ACTION, why)
            gh.set_rejected(self._result(0.0, 0.0, False, False), why)
            return
        gap = min(gap, self.open_gap)
        self.world.start_gripper(self.world.hand.command_for_gap(gap))
        gh.set_accepted()
        self.active = (gh, gap, effort if effort > 0 else self.default_effort)

    def on_cancel(self, gh) -> None:
        """A started command runs to its end (the fingers take their time either way)."""

    def ended(self, done: GripperResult) -> None:
        """Report the command's end: held (stalled at the piece's gap) or at the gap."""
        if self.active is None:
            return
        (gh, gap, effort), self.active = self.active, None
        if done.held:
            res = self._result(self.world.hand.finger_gap(done.held), effort, True, False)
        else:
            res = self._result(gap, 0.0, False, True)
        gh.set_succeeded(res)

    def abandon(self, why: str) -> None:
        """The command under way will not end (the world was reset): abort its goal."""
        if self.active is not None:
            (gh, _, _), self.active = self.active, None
            gh.set_aborted(self._result(0.0, 0.0, False, False), why)

    @staticmethod
    def _result(position: float, effort: float, stalled: bool, reached: bool):
        return GripperCommandResult(
            position=position, effort=effort, stalled=stalled, reached_goal=reached
        )


def controllers(
    world: World, queue: Callable, clock_offset: Callable[[], float], starts: tr.StampedStarts
) -> Dict[str, object]:
    """Both arms' controllers (sharing ``starts``) and the gripper's, by arm name and
    ``"gripper"``."""
    out: Dict[str, object] = {
        arm: ArmController(arm, world, queue, clock_offset, starts) for arm in world.arm_joints
    }
    out["gripper"] = GripperController(world, queue)
    return out
