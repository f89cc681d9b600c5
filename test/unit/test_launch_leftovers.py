"""A stopped launch leaves no process behind, though roslaunch starts each node in a session of its
own (dual_arm_htn.ros.launching.stop_launch, benchmark.runs.Launch). No master: a small script
plays roslaunch (a session leader that starts "nodes" with ``os.setsid`` and is slow to end)."""

import os
import signal
import subprocess
import sys
import time

from dual_arm_htn.benchmark import runs
from dual_arm_htn.ros.launching import LAUNCH_MARK, marked, marked_processes, stop_launch

#: A stand-in for roslaunch: two "nodes" in sessions of their own that ignore SIGINT (as a node busy
#: in a physics step or a master still closing does for a while) and write their pids once up (a
#: line in one write: atomic on the pipe they share); it ignores SIGINT itself (roslaunch waits for
#: its nodes), so only the SIGKILL after the grace ends it, which leaves its nodes to init.
FAKE_LAUNCH = """
import signal, subprocess, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
node = (
    "import os, signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "os.write(1, str(os.getpid()).encode() + bytes([10])); time.sleep(60)"
)
kids = [subprocess.Popen([sys.executable, "-c", node], start_new_session=True) for _ in range(2)]
time.sleep(60)
"""


def _running(pid):
    """Alive and not a zombie (an orphan's zombie may wait for a init that does not reap)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rpartition(")")[2].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def _fake_launch(env):
    proc = subprocess.Popen(
        [sys.executable, "-c", FAKE_LAUNCH],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=env,
    )
    nodes = [int(proc.stdout.readline()) for _ in range(2)]
    assert len(nodes) == 2 and all(_running(p) for p in nodes)
    return proc, nodes


def _kill(pids):
    for p in pids:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_the_nodes_of_a_killed_launch_are_ended():
    env = marked(os.environ)
    proc, nodes = _fake_launch(env)
    try:
        assert sorted(marked_processes(env[LAUNCH_MARK])) == sorted([proc.pid] + nodes)
        t0 = time.monotonic()
        stop_launch(proc, grace=0.3, mark=env[LAUNCH_MARK])
        assert proc.returncode == -signal.SIGKILL  # the grace ran out: roslaunch was killed
        assert [p for p in nodes if _running(p)] == []
        assert marked_processes(env[LAUNCH_MARK]) == []
        assert time.monotonic() - t0 < 5.0  # SIGTERM was enough: no long wait for SIGKILL
    finally:
        _kill(nodes)


def test_without_its_mark_a_killed_launch_leaves_its_nodes():
    # What the mark is for: the process group alone does not reach a node's own session.
    proc, nodes = _fake_launch(dict(os.environ))
    try:
        stop_launch(proc, grace=0.3)
        assert all(_running(p) for p in nodes)
    finally:
        _kill(nodes)


def test_the_nodes_left_by_a_launch_that_ended_by_itself_are_ended():
    env = marked(os.environ)
    proc, nodes = _fake_launch(env)
    try:
        proc.kill()  # roslaunch crashed (or was killed by someone else) before the stop
        proc.wait()
        assert all(_running(p) for p in nodes)
        stop_launch(proc, grace=0.3, mark=env[LAUNCH_MARK])
        assert [p for p in nodes if _running(p)] == []
    finally:
        _kill(nodes)


def test_the_marks_are_distinct_and_a_marked_launch_finds_only_its_own():
    a, b = marked({}), marked({})
    assert a[LAUNCH_MARK] != b[LAUNCH_MARK]
    proc, nodes = _fake_launch({**os.environ, **a})
    try:
        assert marked_processes(b[LAUNCH_MARK]) == []
    finally:
        stop_launch(proc, grace=0.3, mark=a[LAUNCH_MARK])
        _kill(nodes)


def _runs_launch(tmp_path, monkeypatch):
    """A :class:`runs.Launch` of the stand-in, started; with its nodes' pids."""
    monkeypatch.setattr(runs, "STOP_GRACE", 0.3)
    system = runs.Launch(tmp_path / "run", "system.launch", [])
    system.cmd = [sys.executable, "-c", FAKE_LAUNCH]
    system.__enter__()
    try:
        lines = system.lines()
        return system, [int(next(lines)) for _ in range(2)]
    except (StopIteration, ValueError):
        system.__exit__(None, None, None)
        raise


def test_a_runs_launch_is_stopped_with_its_nodes(tmp_path, monkeypatch):
    # benchmark.runs.Launch (a sweep's run) starts its launch marked and ends its nodes at the
    # stop; its clients' environment (Launch.env) carries no mark.
    system, nodes = _runs_launch(tmp_path, monkeypatch)
    try:
        assert LAUNCH_MARK not in system.env
        assert sorted(marked_processes(system.mark)) == sorted([system.proc.pid] + nodes)
        system.__exit__(None, None, None)
        assert [p for p in nodes if _running(p)] == []
    finally:
        _kill(nodes)


def test_a_run_stopped_in_the_background_leaves_nothing(tmp_path, monkeypatch):
    # The sweep's stop after the final record (runs.stop_later) ends the nodes too.
    system, nodes = _runs_launch(tmp_path, monkeypatch)
    try:
        runs.stop_later(system)
        assert runs.wait_stopped(10.0)
        assert [p for p in nodes if _running(p)] == []
    finally:
        _kill(nodes)
