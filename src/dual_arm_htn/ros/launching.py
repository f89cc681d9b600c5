"""Helpers for running ``roslaunch`` as a child process on a private ROS master (no rospy here: the
callers set ROS_MASTER_URI before they import or initialise it)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path

PKG_ROOT = Path(__file__).resolve().parents[3]


def free_port() -> int:
    """A TCP port free on localhost now (for a private ROS master)."""
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def launch_file(name: str) -> Path:
    """The package's ``launch/<name>`` by path.

    ``roslaunch dual_arm_htn <name>`` would search the package folder, which contains the catkin
    workspace's link back to it, and find every file twice.
    """
    return PKG_ROOT / "launch" / name


def stop_launch(proc: subprocess.Popen, grace: float = 20.0) -> None:
    """Stop a roslaunch started with ``start_new_session=True`` and its nodes: SIGINT to its process
    group (roslaunch then shuts its nodes down), SIGKILL if it is still there after ``grace`` s."""
    if proc.poll() is not None:
        return
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(grace)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
