"""Bringing the simulated world up in its own ROS master (``launch/world.launch``) and talking to its
``wam_driver`` with wall-clock timeouts: used by ``scripts/demo`` and ``make bench-sim``."""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
from pathlib import Path
from typing import Dict, Iterator, Optional, Sequence

import actionlib
import numpy as np
import rospy
from sensor_msgs.msg import Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from dual_arm_htn.msg import ExecuteTrajectoryAction, ExecuteTrajectoryGoal
from dual_arm_htn.ros.calls import CallError, Service, wait_until
from dual_arm_htn.ros.launching import free_port, launch_file, ros_env, stop_launch
from dual_arm_htn.ros.sim_conversions import image_to_array
from dual_arm_htn.srv import Dwell, Gripper, ResetSim, WorldState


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


class SimClient:
    """Client of the wam_driver: action and services, every wait bounded in wall seconds.

    Call after ``rospy.init_node``.
    """

    def __init__(self, timeout: float = 60.0):
        self.timeout = timeout
        self.gripper = Service("picker/gripper", Gripper, timeout=timeout)
        self.reset = Service("sim/reset", ResetSim, timeout=timeout)
        self.world_state = Service("sim/world_state", WorldState, timeout=timeout)
        self.dwell = Service("sim/dwell", Dwell, timeout=timeout)
        for s in (self.gripper, self.reset, self.world_state, self.dwell):
            s.wait(timeout)
        self.action = actionlib.SimpleActionClient("execute_trajectory", ExecuteTrajectoryAction)
        if not wait_until(lambda: self.action.wait_for_server(rospy.Duration(0.05)), timeout):
            raise CallError("execute_trajectory: action server not available")
        self._lock = threading.Lock()
        self.joints: Dict[str, np.ndarray] = {}
        self.images: Dict[str, object] = {}
        self._subs = [
            rospy.Subscriber(f"{arm}/joint_states", JointState, self._on_js, arm)
            for arm in ("picker", "catcher")
        ] + [rospy.Subscriber("kinect/rgb/image_raw", Image, self._on_image, "rgb")]
        if not wait_until(lambda: len(self.joints) == 2, timeout):
            raise CallError("no joint states from the driver")

    def _on_js(self, msg, arm):
        with self._lock:
            self.joints[arm] = np.array(msg.position)

    def _on_image(self, msg, key):
        with self._lock:
            self.images[key] = msg

    def q(self, arm: str) -> np.ndarray:
        """The last joint state of an arm."""
        with self._lock:
            return self.joints[arm].copy()

    def execute(self, joint_names: Sequence[str], points) -> "object":
        """Send a trajectory (``(t, q, qd)`` points) and wait for the result (wall timeout).

        :returns: the ExecuteTrajectoryResult.
        :raises CallError: no result in time.
        """
        traj = JointTrajectory(joint_names=list(joint_names))
        for t, q, v in points:
            traj.points.append(
                JointTrajectoryPoint(
                    positions=[float(x) for x in q],
                    velocities=[] if v is None else [float(x) for x in v],
                    time_from_start=rospy.Duration.from_sec(float(t)),
                )
            )
        self.action.send_goal(ExecuteTrajectoryGoal(trajectory=traj))
        active = (actionlib.GoalStatus.PENDING, actionlib.GoalStatus.ACTIVE)
        if not wait_until(
            lambda: self.action.get_state() not in active and self.action.get_result() is not None,
            self.timeout + float(points[-1][0]),
        ):
            self.action.cancel_goal()
            raise CallError("execute_trajectory: no result in time")
        return self.action.get_result()

    def latest_rgb(self) -> Optional[np.ndarray]:
        """The last Kinect colour image as HxWx3 uint8 (None before the first)."""
        with self._lock:
            msg = self.images.get("rgb")
        return None if msg is None else image_to_array(msg).copy()
