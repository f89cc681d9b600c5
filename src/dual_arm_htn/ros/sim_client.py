"""Bringing the simulated world up in its own ROS master (``launch/world.launch``) and talking to its
``wam_driver`` with wall-clock timeouts: used by ``scripts/demo`` and ``make bench-sim``."""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import actionlib
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from sensor_msgs.msg import Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    GripperCommand,
    GripperCommandAction,
    GripperCommandGoal,
)
from dual_arm_htn.config import ARMS
from dual_arm_htn.ros.calls import CallError, Service, wait_until
from dual_arm_htn.ros.launching import free_port, launch_file, ros_env, stop_launch
from dual_arm_htn.ros.sim_controllers import ARM_ACTION, GRIPPER_ACTION
from dual_arm_htn.ros.sim_conversions import image_to_array
from dual_arm_htn.srv import ResetSim, WorldState
from dual_arm_htn.wam import joint_names


@contextlib.contextmanager
def world_launch(log: Path, scenario: str = "s1_five_pieces", seed: int = 0) -> Iterator[int]:
    """Run ``roslaunch launch/world.launch`` on a private master; yields the roslaunch process id
    and sets ROS_MASTER_URI in this process's environment (before
    ``rospy.init_node``). Stops it (SIGINT, then SIGKILL) on exit."""
    port = free_port()
    env = ros_env(port)  # a private master, on the loopback interface unless the user chose
    log = Path(log)
    log.parent.mkdir(parents=True, exist_ok=True)
    cmd = [
        "roslaunch",
        "-p",
        str(port),
        str(launch_file("world.launch")),
        f"scenario:={scenario}",
        f"seed:={seed}",
        "output:=log",
    ]
    with open(log, "w") as f:
        proc = subprocess.Popen(
            cmd, stdout=f, stderr=subprocess.STDOUT, start_new_session=True, env=env
        )
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP") if k in env})
    try:
        yield proc.pid
    finally:
        stop_launch(proc)


def process_cpu_seconds(parent: int, name: str) -> float:
    """User + system CPU seconds used so far by the child processes of ``parent`` (the roslaunch
    of :func:`world_launch`: its nodes are its children, each in a session of its own) whose command
    line contains ``name`` (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[1]) == parent and name in cmd:  # fields[1]: the parent pid (field 4)
            total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime (fields 14, 15)
    return total


@dataclass
class Motion:
    """What a trajectory sent through the arms' controllers did.

    :param success: every goal succeeded.
    :param error: the first goal's ``error_string`` that was not a success ("" none).
    :param codes: arm -> its result's ``error_code``.
    :param start: the goals' shared ``trajectory.header.stamp`` (simulated s).
    :param duration: simulated seconds from the stamp to the last result.
    """

    success: bool
    error: str
    codes: Dict[str, int]
    start: float
    duration: float


class SimClient:
    """Client of the wam_driver through a real cell's interfaces (the arms' FollowJointTrajectory
    controllers, the GripperCommand, ``joint_states``) plus its ``sim/`` services; every wait is
    bounded in wall seconds. Call after ``rospy.init_node``.

    :param timeout: wall seconds for every wait.
    :param start_delay: how far in the future (simulated s) the goals of one move are stamped, so
        that both arms' start together.
    """

    def __init__(self, timeout: float = 60.0, start_delay: float = 0.05):
        self.timeout = timeout
        self.start_delay = start_delay
        self.reset = Service("sim/reset", ResetSim, timeout=timeout)
        self.world_state = Service("sim/world_state", WorldState, timeout=timeout)
        for s in (self.reset, self.world_state):
            s.wait(timeout)
        self.arms = {
            arm: actionlib.SimpleActionClient(
                ARM_ACTION.format(arm=arm), FollowJointTrajectoryAction
            )
            for arm in ARMS
        }
        self.hand = actionlib.SimpleActionClient(GRIPPER_ACTION, GripperCommandAction)
        # wait_for_server counts simulated time, which stands still: poll with a wall deadline.
        for name, client in [*self.arms.items(), ("gripper", self.hand)]:
            if not wait_until(lambda c=client: c.wait_for_server(rospy.Duration(0.02)), timeout):
                raise CallError(f"{name}: action server not available")
        self._lock = threading.Lock()
        self.joints: Dict[str, np.ndarray] = {}
        self.stamp = 0.0  # of the last joint states
        self.images: Dict[str, object] = {}
        self._subs = [
            rospy.Subscriber("joint_states", JointState, self._on_js),
            rospy.Subscriber("kinect/rgb/image_raw", Image, self._on_image, "rgb"),
        ]
        if not wait_until(lambda: len(self.joints) == len(ARMS), timeout):
            raise CallError("no joint_states from the driver")

    def _on_js(self, msg):
        q = dict(zip(msg.name, msg.position))
        with self._lock:
            for arm in ARMS:
                names = joint_names(arm)
                if all(n in q for n in names):
                    self.joints[arm] = np.array([q[n] for n in names])
            self.stamp = msg.header.stamp.to_sec()

    def _on_image(self, msg, key):
        with self._lock:
            self.images[key] = msg

    def q(self, arm: str) -> np.ndarray:
        """The last joint state of an arm."""
        with self._lock:
            return self.joints[arm].copy()

    def current(self, timeout: float = 2.0) -> bool:
        """Wait until the last joint states are as new as /clock (the driver publishes both before
        a result, so after one this is the state at its end)."""
        return wait_until(lambda: self.stamp >= rospy.Time.now().to_sec() - 1e-6, timeout)

    def send(
        self, joint_names_: Sequence[str], points, stamp: Optional[float] = None
    ) -> Tuple[float, List[str]]:
        """Send a trajectory (``(t, q, qd)`` points over one arm's 7 joints or both arms' 14) as
        one goal per arm, all stamped ``stamp`` (default: now + ``start_delay``).

        :returns: (the stamp, the arms sent a goal).
        """
        names = list(joint_names_)
        start = rospy.Time.now().to_sec() + self.start_delay if stamp is None else stamp
        arms = []
        for arm in ARMS:
            cols = [i for i, n in enumerate(names) if n.startswith(arm + "_")]
            if not cols:
                continue
            traj = JointTrajectory(joint_names=[names[i] for i in cols])
            traj.header.stamp = rospy.Time.from_sec(start)
            for t, q, v in points:
                traj.points.append(
                    JointTrajectoryPoint(
                        positions=[float(q[i]) for i in cols],
                        velocities=[] if v is None else [float(v[i]) for i in cols],
                        time_from_start=rospy.Duration.from_sec(float(t)),
                    )
                )
            self.arms[arm].send_goal(FollowJointTrajectoryGoal(trajectory=traj))
            arms.append(arm)
        return start, arms

    def execute(self, joint_names_: Sequence[str], points) -> Motion:
        """:meth:`send` and wait for every goal's result (wall timeout).

        :raises CallError: no result in time.
        """
        start, arms = self.send(joint_names_, points)
        limit = self.timeout + float(points[-1][0])
        if not wait_until(lambda: all(_done(self.arms[a]) for a in arms), limit):
            for a in arms:
                self.arms[a].cancel_goal()
            raise CallError("follow_joint_trajectory: no result in time")
        # The driver publishes /clock before a result: now is the end of the motion.
        end = rospy.Time.now().to_sec()
        self.current()
        results = {a: self.arms[a].get_result() for a in arms}
        errors = [r.error_string for r in results.values() if r.error_code != 0]
        failed = [a for a in arms if self.arms[a].get_state() != GoalStatus.SUCCEEDED]
        if failed and not errors:
            errors = [f"{a}: {self.arms[a].get_goal_status_text()}" for a in failed]
        return Motion(
            not failed,
            errors[0] if errors else "",
            {a: r.error_code for a, r in results.items()},
            start,
            end - start,
        )

    def gripper(self, position: float, max_effort: float = 0.0):
        """Send a GripperCommand (the gap between the fingers, m) and wait for its result.

        :returns: the GripperCommandResult (None when the goal was refused).
        :raises CallError: no result in time.
        """
        self.hand.send_goal(
            GripperCommandGoal(command=GripperCommand(position=position, max_effort=max_effort))
        )
        if not wait_until(lambda: _done(self.hand), self.timeout):
            self.hand.cancel_goal()
            raise CallError("gripper_cmd: no result in time")
        return self.hand.get_result()

    def latest_rgb(self) -> Optional[np.ndarray]:
        """The last Kinect colour image as HxWx3 uint8 (None before the first)."""
        with self._lock:
            msg = self.images.get("rgb")
        return None if msg is None else image_to_array(msg).copy()


def _done(client: actionlib.SimpleActionClient) -> bool:
    """The goal is over and its result is in (the status can arrive before the result)."""
    return (
        client.get_state()
        not in (GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING, GoalStatus.RECALLING)
        and client.get_result() is not None
    )
