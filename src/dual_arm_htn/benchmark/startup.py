"""``make bench-startup``: where a run's wall time goes before and after the robot's work.

One run of the system (:func:`.runs.run_system`), its processes watched through ``/proc`` (every
process whose environment has the run's ``ROS_HOME``) every ``--period`` s: when each appeared
(wall s from the command), its CPU seconds when the executive reported its first observation (the
system is up) and at the final record. Prints one JSON line last: ``{"up_s", "record_s", "stopped_s",
"processes": [{"name", "pid", "seen_s", "cpu_up_s", "cpu_s"}], "cpu_up_s", "cpu_s", ...}``.
Wall-clock figures: run it alone on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Dict, Optional

from dual_arm_htn.benchmark.runs import run_system, wait_stopped
from dual_arm_htn.ros.launching import environ_has

_TICK = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> Optional[float]:
    """User + system CPU seconds of a process (its children not counted), None once gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rpartition(")")[2].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / _TICK


def _name(pid: int) -> str:
    """A node's name (its ``__name:=``), else its program's."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return "?"
    for a in argv:
        if a.startswith("__name:="):
            return a.split(":=", 1)[1]
    prog = [os.path.basename(a) for a in argv[:3] if not os.path.basename(a).startswith("python")]
    return prog[0] if prog else "?"


class Watcher:
    """Samples the processes of one run (environment ``ROS_HOME=<ros_home>``) in a thread."""

    def __init__(self, ros_home: Path, period: float, t0: float):
        self.needle = f"ROS_HOME={ros_home}".encode()
        self.period = period
        self.t0 = t0
        self.procs: Dict[int, dict] = {}
        self.rejected: set = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> None:
        """Start sampling."""
        self._thread.start()

    def stop(self) -> None:
        """Stop sampling (after one last sample)."""
        self._stop.set()
        self._thread.join()

    def mark(self, key: str) -> None:
        """Record every process's CPU seconds now under ``key``."""
        self.sample()
        for p in self.procs.values():
            p[key] = p["cpu_s"]

    def sample(self) -> None:
        """One look at /proc."""
        now = time.monotonic() - self.t0
        for entry in os.scandir("/proc"):
            if not entry.name.isdigit():
                continue
            pid = int(entry.name)
            if pid in self.rejected:
                continue
            if pid not in self.procs:
                ours = environ_has(pid, self.needle)
                if not ours:
                    if ours is False:  # another process for good (None: look again next time)
                        self.rejected.add(pid)
                    continue
                self.procs[pid] = {"name": _name(pid), "pid": pid, "seen_s": round(now, 2)}
            cpu = _cpu_s(pid)
            if cpu is not None:
                self.procs[pid]["cpu_s"] = cpu
                # A child first seen between fork and exec bears its parent's command line.
                self.procs[pid]["name"] = _name(pid)

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.period)
        self.sample()


def main(argv=None) -> int:
    """One watched run; 0 when it solved its puzzle."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="s1_five_pieces")
    ap.add_argument("--strategy", default="F")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="", help="the run's folder (default: a temporary one)")
    ap.add_argument("--period", type=float, default=0.05, help="sampling period (wall s)")
    args = ap.parse_args(argv)
    out = Path(args.out or tempfile.mkdtemp(prefix="dual_arm_htn_startup_")).resolve()
    t0 = time.monotonic()
    watcher = Watcher(out / "ros_home", args.period, t0)
    times: Dict[str, float] = {}

    def on_line(line: str) -> None:
        if line.startswith("[progress]") and "up_s" not in times:
            times["up_s"] = round(time.monotonic() - t0, 2)
            watcher.mark("cpu_up_s")

    watcher.start()
    try:
        record = run_system(args.scenario, args.strategy, args.seed, out, on_line=on_line)
        times["record_s"] = round(time.monotonic() - t0, 2)
        watcher.mark("cpu_record_s")
    finally:
        wait_stopped()  # the shutdown watched to its end: the processes' last CPU seconds
        watcher.stop()
    procs = sorted(watcher.procs.values(), key=lambda p: p["seen_s"])
    for p in procs:
        for k in ("cpu_s", "cpu_up_s", "cpu_record_s"):
            if k in p:
                p[k] = round(p[k], 2)
    summary = {
        "scenario": args.scenario,
        "strategy": args.strategy,
        "seed": args.seed,
        "solved": bool(record.get("completed")),
        "exec_s": record.get("exec_s"),
        "wall_s": record.get("wall_s"),
        "stopped_s": round(time.monotonic() - t0, 2),
        **times,
        "cpu_up_s": round(sum(p.get("cpu_up_s", 0.0) for p in procs), 2),
        "cpu_record_s": round(sum(p.get("cpu_record_s", 0.0) for p in procs), 2),
        "cpu_s": round(sum(p.get("cpu_s", 0.0) for p in procs), 2),
        "processes": procs,
        "out": str(out),
    }
    print(json.dumps(summary), flush=True)
    return 0 if summary["solved"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
