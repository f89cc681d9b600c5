"""Roslaunch subprocess helpers (dual_arm_htn.ros.launching) and the shared motion profile."""

import os
import socket
import subprocess
import sys
import time

import pytest

from dual_arm_htn.config import share_dir
from dual_arm_htn.profiles import trapezoidal_profile
from dual_arm_htn.ros.launching import (
    LOOPBACK_BIND_LIBRARY,
    free_port,
    launch_file,
    ros_env,
    stop_launch,
)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return False


def test_free_port_can_be_bound():
    port = free_port()
    assert 1024 <= port < 65536
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))


def test_launch_files_are_in_the_share_folder():
    for name in ("system.launch", "world.launch"):
        assert launch_file(name).is_file()
        assert launch_file(name).parent == share_dir() / "launch"


def test_ros_env_defaults_to_loopback():
    """Nothing set: the nodes listen on 127.0.0.1 and look for a master there."""
    env = ros_env(base={"PATH": "/usr/bin"})
    assert env == {
        "PATH": "/usr/bin",
        "ROS_IP": "127.0.0.1",
        "ROS_MASTER_URI": "http://127.0.0.1:11311",
    }
    assert ros_env(12345, base={})["ROS_MASTER_URI"] == "http://127.0.0.1:12345"
    # An empty value is no choice (a `export ROS_IP=` left over in a shell).
    assert ros_env(base={"ROS_IP": ""})["ROS_IP"] == "127.0.0.1"


def test_ros_env_preloads_the_loopback_bind_library_only_for_loopback(tmp_path):
    """rosout and the other roscpp processes of a launch get the library, found in the workspace's
    library folder, when the address is the loopback interface, and not otherwise."""
    library = tmp_path / LOOPBACK_BIND_LIBRARY
    library.write_bytes(b"")
    base = {"LD_LIBRARY_PATH": f"/nonexistent:{tmp_path}", "LD_PRELOAD": "libother.so"}
    env = ros_env(4000, base=base)
    assert env["LD_PRELOAD"] == f"{library} libother.so"
    assert ros_env(4000, base=env)["LD_PRELOAD"] == env["LD_PRELOAD"]  # added once
    assert ros_env(base=dict(base, ROS_IP="10.0.0.5"))["LD_PRELOAD"] == "libother.so"
    assert "LD_PRELOAD" not in ros_env(base={"LD_LIBRARY_PATH": "/nonexistent"})


def _bound_address(env, host):
    code = f"import socket; s = socket.socket(); s.bind(({host!r}, 0)); print(s.getsockname()[0])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_the_loopback_bind_library_keeps_any_address_binds_on_loopback():
    """The workspace's library (LD_LIBRARY_PATH of the sourced devel space) rewrites a bind to
    0.0.0.0 into 127.0.0.1 while ROS_IP is loopback, and leaves every other bind alone."""
    env = ros_env(base={k: v for k, v in os.environ.items() if k not in ("ROS_IP", "ROS_HOSTNAME")})
    assert LOOPBACK_BIND_LIBRARY in env.get("LD_PRELOAD", ""), "library not built or not found"
    assert _bound_address(env, "0.0.0.0") == "127.0.0.1"
    assert _bound_address(dict(env, ROS_IP="10.0.0.5"), "0.0.0.0") == "0.0.0.0"
    assert _bound_address(dict(env, ROS_HOSTNAME="localhost"), "0.0.0.0") == "127.0.0.1"
    without = dict(env, LD_PRELOAD="")
    assert _bound_address(without, "0.0.0.0") == "0.0.0.0"  # the library is what does it


def test_ros_env_keeps_what_the_user_set():
    """A user who runs across machines sets ROS_IP (or ROS_HOSTNAME) and ROS_MASTER_URI."""
    user = {"ROS_IP": "10.0.0.5", "ROS_MASTER_URI": "http://10.0.0.2:11311"}
    assert ros_env(base=user) == user
    # A private master started here is on the user's address.
    assert ros_env(4000, base=user)["ROS_MASTER_URI"] == "http://10.0.0.5:4000"
    # ROS_HOSTNAME wins over ROS_IP in rospy and roscpp: no ROS_IP is added beside it.
    env = ros_env(4000, base={"ROS_HOSTNAME": "cell-pc"})
    assert "ROS_IP" not in env
    assert env["ROS_MASTER_URI"] == "http://cell-pc:4000"


def test_stop_launch_stops_the_whole_process_group():
    """The parent and a child of its session both end (roslaunch's nodes are its children)."""
    code = (
        "import subprocess, sys, time\n"
        "c = subprocess.Popen(['sleep', '60'])\n"
        "print(c.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    child = int(proc.stdout.readline())
    assert _alive(child)
    stop_launch(proc, grace=5.0)
    assert proc.returncode is not None
    # The child is not ours to reap: gone or a zombie both mean it was stopped.
    for _ in range(100):
        if not _alive(child) or _zombie(child):
            break
        time.sleep(0.02)
    else:
        pytest.fail("the child of the stopped process group is still running")
    stop_launch(proc)  # already ended: a no-op


@pytest.mark.parametrize("dist", [0.0, 0.2, 1.0, 3.0])
def test_profile_respects_limits_and_ends_at_rest(dist):
    vmax, amax, dt = 1.0, 0.5, 0.05
    total, samples = trapezoidal_profile(dist, vmax, amax, dt)
    assert samples[0] == (0.0, 0.0, 0.0)
    assert samples[-1][1:] == (dist, 0.0) and samples[-1][0] == pytest.approx(total)
    assert len(samples) >= 3
    for (t0, s0, v0), (t1, s1, v1) in zip(samples, samples[1:]):
        assert t1 >= t0 and s1 >= s0 - 1e-12
        assert 0.0 <= v1 <= vmax + 1e-12
        if t1 > t0:
            # Mean speed over a step never exceeds the limit; speed changes within the acceleration.
            assert (s1 - s0) / (t1 - t0) <= vmax + 1e-9
            assert abs(v1 - v0) <= amax * (t1 - t0) + 1e-9
    if dist >= vmax * vmax / amax:
        assert total == pytest.approx(dist / vmax + vmax / amax)
    else:
        assert total == pytest.approx(2.0 * (dist / amax) ** 0.5)
