"""Running the whole system (launch/system.launch) once per (scenario, strategy, seed) and reading
its metrics line; shared by ``make bench-plan``, ``make bench-table`` and the demo."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path
from typing import Callable, Optional

from dual_arm_htn.ros.launching import free_port, ros_env, stop_launch


class RunFailed(RuntimeError):
    """The system run produced no metrics (the message says why and where the log is)."""


def run_system(
    scenario: str,
    strategy: str,
    seed: int,
    out: Path,
    timeout: float = 600.0,
    on_line: Optional[Callable[[str], None]] = None,
) -> dict:
    """``roslaunch dual_arm_htn system.launch`` for one run, on a private master; returns its
    metrics dict. The package is the one of the sourced workspace (devel or install space).

    :param out: the run's folder (metrics.json, plan.txt, pictures, roslaunch.log).
    :param timeout: wall seconds before the run is stopped.
    :param on_line: called with every line the executive prints (progress lines and the metrics).
    :raises RunFailed: no metrics within the time limit.
    """
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    metrics_file = out / "metrics.json"
    if metrics_file.exists():
        metrics_file.unlink()
    log = out / "roslaunch.log"
    port = free_port()
    # A private master on the loopback interface (unless the user set ROS_IP or ROS_HOSTNAME).
    env = ros_env(port)
    cmd = [
        "roslaunch",
        "-p",
        str(port),
        "--screen",
        "dual_arm_htn",
        "system.launch",
        f"scenario:={scenario}",
        f"strategy:={strategy}",
        f"seed:={seed}",
        f"out:={out}",
    ]
    t0 = time.monotonic()
    with open(log, "w") as f:
        proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env=env,
        )
        try:
            for line in proc.stdout:
                f.write(line)
                s = line.strip()
                if on_line and (s.startswith("[progress]") or s.startswith('{"scenario"')):
                    on_line(s)
                if time.monotonic() - t0 > timeout:
                    break
        finally:
            stop_launch(proc)
    if not metrics_file.exists():
        raise RunFailed(
            f"{scenario}/{strategy}/seed {seed}: no metrics after "
            f"{time.monotonic() - t0:.0f} s; see {log}"
        )
    return json.loads(metrics_file.read_text())
