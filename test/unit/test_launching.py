"""Roslaunch subprocess helpers (dual_arm_htn.ros.launching) and the shared motion profile."""

import os
import socket
import subprocess
import sys
import time

import pytest

from dual_arm_htn.profiles import trapezoidal_profile
from dual_arm_htn.ros.launching import free_port, launch_file, stop_launch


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
        s.bind(("localhost", port))


def test_launch_files_by_path():
    for name in ("system.launch", "world.launch"):
        assert launch_file(name).is_file()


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
