"""Helpers for running ``roslaunch`` as a child process on a private ROS master (no rospy here: the
callers set ROS_MASTER_URI before they import or initialise it).

Every node of a launch started here talks on the loopback interface only, unless the user chose an
address: ROS 1 has no authentication, so a node listening on every interface would offer its topics
and services to the whole network.
"""

from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import time
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, List, Mapping, Optional

from dual_arm_htn.config import share_dir

#: The address the system listens on unless ``ROS_IP`` or ``ROS_HOSTNAME`` says otherwise.
LOOPBACK = "127.0.0.1"

#: The port of a ROS master that nobody chose (roscore's).
DEFAULT_MASTER_PORT = 11311

#: Preloaded into roscpp processes (src/loopback_bind): their XML-RPC server would otherwise listen
#: on every interface whatever ROS_IP says. The launch files preload it into the roscpp nodes they
#: start; :func:`ros_env` into a launch's own processes (rosout among them).
LOOPBACK_BIND_LIBRARY = "libdual_arm_htn_loopback_bind.so"

#: An environment variable that marks every process of one launch started here (:func:`marked`):
#: roslaunch starts each node, the master too, in a session of its own (``os.setsid``), so neither
#: its process group nor, once it has gone, its process tree still finds them; an environment is
#: inherited by every child and stays in ``/proc/<pid>/environ`` whoever its parent becomes.
LAUNCH_MARK = "DUAL_ARM_HTN_LAUNCH"

#: How long the processes of a launch left after roslaunch ended get for SIGTERM before SIGKILL (s).
LEFTOVER_GRACE = 1.0


def free_port() -> int:
    """A TCP port free on the loopback interface now (for a private ROS master)."""
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def ros_env(port: Optional[int] = None, base: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """The environment of a ROS process: ``base`` (default: this process's) with the loopback
    defaults filled in.

    ``ROS_IP`` becomes 127.0.0.1 unless ``ROS_IP`` or ``ROS_HOSTNAME`` is set (ROS_HOSTNAME wins
    over ROS_IP in rospy and roscpp, so one set by the user is left alone). ``ROS_MASTER_URI``
    becomes ``http://<host>:<port>`` for a private master on ``port`` (the host: the user's
    ROS_HOSTNAME or ROS_IP, else 127.0.0.1); without ``port`` a ``ROS_MASTER_URI`` the user set
    stays, else it is roscore's port on 127.0.0.1.

    When that address is the loopback interface, the loopback-bind library (found on
    ``LD_LIBRARY_PATH``, i.e. in the sourced workspace) is added to ``LD_PRELOAD``, so that the
    roscpp processes roslaunch starts itself (rosout) stay on it too.

    :param port: the port of a private master this process will start (``roslaunch -p``).
    :param base: the environment to start from.
    """
    env = dict(os.environ if base is None else base)
    if not env.get("ROS_IP") and not env.get("ROS_HOSTNAME"):
        env["ROS_IP"] = LOOPBACK
    host = env.get("ROS_HOSTNAME") or env["ROS_IP"]
    if port is not None:
        env["ROS_MASTER_URI"] = f"http://{host}:{port}"
    elif not env.get("ROS_MASTER_URI"):
        env["ROS_MASTER_URI"] = f"http://{LOOPBACK}:{DEFAULT_MASTER_PORT}"
    library = _loopback_bind_library(env)
    preload = env.get("LD_PRELOAD", "").split()
    if _is_loopback(host) and library and library not in preload:
        env["LD_PRELOAD"] = " ".join([library] + preload)
    return env


def _is_loopback(host: str) -> bool:
    """Whether a ROS_IP / ROS_HOSTNAME value names the loopback interface."""
    return host.startswith("127.") or host in ("localhost", "::1")


def _loopback_bind_library(env: Mapping[str, str]) -> Optional[str]:
    """The loopback-bind library's path in the environment's ``LD_LIBRARY_PATH``, or None."""
    for folder in env.get("LD_LIBRARY_PATH", "").split(os.pathsep):
        if folder and (Path(folder) / LOOPBACK_BIND_LIBRARY).is_file():
            return str(Path(folder) / LOOPBACK_BIND_LIBRARY)
    return None


def core_env(folder: Path, base: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """``ROS_ETC_DIR`` for a roslaunch that loads roscore's launch file without running its
    commands: ``folder`` becomes a copy of the ROS configuration folder (``ROS_ETC_DIR``, else
    /etc/ros: roscore.xml and rospy's logging configuration) in which each ``<param command=...>``
    of roscore.xml has the value the command printed here (``rosversion roslaunch``, ``rosversion
    -d``: two Python starts, ~0.2 s, on every launch's way up before any node starts; the same
    values for every launch on this machine). The master, its parameters and rosout come up as
    before.

    Written once per folder (a launch started meanwhile never reads half a file); {} when roscore's
    file cannot be read or a command fails (the launch then does as it always did).

    :param folder: where the copy goes (e.g. beside a sweep's runs).
    :param base: the environment to start from (default: this process's).
    """
    env = os.environ if base is None else base
    etc = Path(env.get("ROS_ETC_DIR", "/etc/ros"))
    folder = Path(folder)
    target = folder / "roscore.xml"
    if target.is_file():
        return {"ROS_ETC_DIR": str(folder)}
    source = etc / "roscore.xml"
    if not source.is_file():
        source = Path("/usr/share/roslaunch/resources/roscore.xml")
    try:
        tree = ET.parse(source)
        for param in tree.iter("param"):
            command = param.attrib.pop("command", None)
            if command is not None:
                printed = subprocess.run(
                    shlex.split(command), capture_output=True, text=True, check=True, timeout=30
                ).stdout
                param.set("value", printed.strip())
        folder.mkdir(parents=True, exist_ok=True)
        for conf in ("python_logging.conf", "python_logging.yaml"):
            if (etc / conf).is_file():
                _write_whole(folder / conf, (etc / conf).read_bytes())
        _write_whole(target, ET.tostring(tree.getroot()))
    except (OSError, ET.ParseError, subprocess.SubprocessError):
        return {}
    return {"ROS_ETC_DIR": str(folder)}


def _write_whole(path: Path, data: bytes) -> None:
    """Write a file under another name first, then rename it: readers never see half of it."""
    part = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}")
    part.write_bytes(data)
    part.replace(path)


def launch_file(name: str) -> Path:
    """The package's ``launch/<name>`` by path (in the share folder of the sourced workspace)."""
    return share_dir() / "launch" / name


def marked(env: Mapping[str, str]) -> Dict[str, str]:
    """``env`` with a new :data:`LAUNCH_MARK` of its own: start a launch with it and pass
    ``env[LAUNCH_MARK]`` to :func:`stop_launch`, which then ends every process of that launch."""
    return {**env, LAUNCH_MARK: uuid.uuid4().hex}


def marked_processes(mark: str) -> List[int]:
    """The live processes (not zombies) whose environment carries :data:`LAUNCH_MARK` ``mark``
    (Linux /proc; only processes this user may read), this process excluded."""
    needle = f"{LAUNCH_MARK}={mark}".encode()
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        if not environ_has(int(entry.name), needle):
            continue
        try:
            if _zombie(int(entry.name)):
                continue
        except OSError:  # gone meanwhile
            continue
        found.append(int(entry.name))
    return found


def environ_has(pid: int, needle: bytes) -> Optional[bool]:
    """Whether a process's environment holds the entry ``needle`` (``b"NAME=value"``); None while
    it cannot tell (gone, another user's, or empty: a process in the middle of its exec has no
    environment yet)."""
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            env = f.read()
    except OSError:
        return None
    return (needle in env.split(b"\0")) if env else None


def _zombie(pid: int) -> bool:
    """Whether a process has exited and waits to be reaped (state Z in /proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rpartition(")")[2].split()[0] in ("Z", "X")


def end_processes(pids: List[int], grace: float = LEFTOVER_GRACE) -> None:
    """SIGTERM to each process, SIGKILL to those still there after ``grace`` s."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 0.0)):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        while pids and time.monotonic() < deadline:
            pids = [p for p in pids if _running(p)]
            time.sleep(0.02)
        pids = [p for p in pids if _running(p)]


def _running(pid: int) -> bool:
    try:
        return not _zombie(pid)
    except OSError:
        return False


def stop_launch(proc: subprocess.Popen, grace: float = 20.0, mark: Optional[str] = None) -> None:
    """Stop a roslaunch started with ``start_new_session=True`` and its nodes: SIGINT to its process
    group (roslaunch then shuts its nodes down), SIGKILL if it is still there after ``grace`` s.

    With ``mark`` (the launch's :data:`LAUNCH_MARK`, :func:`marked`), every process of the launch
    still alive once roslaunch has ended is ended too (:func:`end_processes`): roslaunch killed
    before it stopped its nodes, or ended by itself, leaves them running in their own sessions
    (a master and a driver that would hold their ports and a CPU for good)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    # Looked for again after each ending: a process in the middle of its exec (a node roslaunch
    # was respawning) shows no environment yet.
    for _ in range(3 if mark else 0):
        left = marked_processes(mark)
        if not left:
            break
        end_processes(left)
