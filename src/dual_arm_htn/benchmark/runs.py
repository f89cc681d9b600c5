"""Running the whole system (launch/system.launch) once per (scenario, strategy, seed) and reading
its record; shared by ``make bench``, ``make bench-plan``, the demo and the sweeps.

Every run is independent of every other: its own ROS master on a port of its own, its own
``ROS_HOME`` (logs) inside its folder, its own output folder. So runs may go side by side on one
machine or on the workers of a cluster (:mod:`.sweep`).

A run's record is the system's metrics line (``metrics.json``). In simulation the driver, as the run's
referee, finishes it with the simulator's mistake count; :func:`run` waits for that final record and, for a run that
produced none (it crashed, hung or timed out), makes one that says so (:func:`failed_record`), so
that a sweep never drops a run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from dual_arm_htn.ros.launching import (
    LAUNCH_MARK,
    core_env,
    free_port,
    marked,
    ros_env,
    stop_launch,
)
from dual_arm_htn.sim import scenarios

# The keys of a run's metrics line (metrics.json, as the referee finishes it), in its order.
from dual_arm_htn.sim.referee import KEYS as METRIC_KEYS

#: How long a stopped launch may take to end by itself before it is killed (wall seconds): the
#: record is on disk by then, and a slow shutdown only holds up the next run.
STOP_GRACE = 3.0


#: Ports handed to the runs of this process: two runs started at once must not draw the same one.
_PORTS_LOCK = threading.Lock()
_PORTS_TAKEN: set = set()


def _private_port() -> int:
    """A free loopback port no other run of this process was given."""
    with _PORTS_LOCK:
        while True:
            port = free_port()
            if port not in _PORTS_TAKEN:
                _PORTS_TAKEN.add(port)
                return port


class RunFailed(RuntimeError):
    """The system run produced no final record (the message says why and where the log is)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of the system.

    :param scenario: a scenario of config/scenarios (or a file, or ``random``).
    :param strategy: ``"A"`` .. ``"F"``.
    :param seed: the run's seed (camera noise, random layouts, A/B's choices, the motion planner).
    :param args: further ``system.launch`` arguments as (name, value) pairs (e.g. the executive's
        fixed piece order of the best-order evaluation).
    :param tag: what the run is for, when it is not a plain Table I run (part of its folder name).
    :param kind: ``"run"`` (the executive runs the strategy) or ``"orders"`` (the system is
        brought up without the executive and the cost of every order of the pieces is asked of
        the HTN planner: :mod:`.orders`).
    """

    scenario: str
    strategy: str
    seed: int
    args: Tuple[Tuple[str, str], ...] = field(default_factory=tuple)
    tag: str = ""
    kind: str = "run"

    @property
    def name(self) -> str:
        """The run's folder name: ``<scenario>_<strategy>_<seed>[_<tag>]``."""
        base = f"{self.scenario}_{self.strategy}_{self.seed}"
        return f"{base}_{self.tag}" if self.tag else base

    def as_dict(self) -> dict:
        """Plain data (JSON), e.g. for a record's ``run`` field."""
        d = asdict(self)
        d["args"] = [list(a) for a in self.args]
        return d


def failed_record(spec: RunSpec, error: str, run_s: Optional[float] = None) -> dict:
    """The record of a run that ended without a metrics line of its own: every key of the metrics
    line, the figures null, ``completed`` false and ``error`` saying why."""
    rec: Dict[str, object] = {k: None for k in METRIC_KEYS}
    rec.update(
        scenario=spec.scenario,
        strategy=spec.strategy,
        seed=spec.seed,
        inserted=0,
        completed=False,
        error=error,
    )
    if run_s is not None:
        rec["run_s"] = round(run_s, 2)
    if spec.tag:
        rec["tag"] = spec.tag
    return rec


def solved(record: dict) -> bool:
    """Whether a record is of a run that inserted every piece."""
    if record.get("completed") is not None:
        return bool(record["completed"])
    return bool(record.get("pieces")) and record.get("inserted") == record.get("pieces")


def read_final(path: Path, sim: bool = True) -> Optional[dict]:
    """``metrics.json`` once it is a run's final record, else None: in simulation the referee's
    (``mistakes`` set), on a real cell the executive's (no referee, ``mistakes`` stays null)."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or "exec_s" not in record:
        return None
    if sim and record.get("mistakes") is None:
        return None
    return record


def _metrics_line(line: str) -> Optional[dict]:
    """A printed metrics line (the executive's or the referee's), or None."""
    if not line.startswith('{"scenario"'):
        return None
    try:
        return json.loads(line)
    except ValueError:
        return None


class Launch:
    """``roslaunch dual_arm_htn <launch>`` as a child process on a private master (a port of its
    own, ``ROS_HOME`` in the run's folder), its output copied into ``<out>/roslaunch.log``.

    Use as a context manager; leaving it stops the launch (SIGINT to its process group, SIGKILL
    after :data:`STOP_GRACE`, then every process of the launch still there: its nodes live in
    sessions of their own). :attr:`env` is the environment of a client of that master.

    :param out: the run's folder.
    :param launch: the launch file of the package (of the sourced workspace).
    :param args: launch arguments, (name, value) pairs.
    """

    def __init__(self, out: Path, launch: str, args: Sequence[Tuple[str, str]]):
        self.out = Path(out).resolve()
        self.out.mkdir(parents=True, exist_ok=True)
        self.log_path = self.out / "roslaunch.log"
        self.port = _private_port()
        # A private master on the loopback interface (unless the user set ROS_IP or ROS_HOSTNAME),
        # its logs in the run's own ROS_HOME.
        self.env = ros_env(self.port)
        self.env["ROS_HOME"] = str(self.out / "ros_home")
        self.env.pop("ROS_LOG_DIR", None)
        # Every Python process of a run (roslaunch, five nodes) would otherwise compile the
        # package's modules afresh at each start (PYTHONDONTWRITEBYTECODE keeps the source tree
        # free of __pycache__; a quarter of a CPU second a node): their bytecode goes to one cache
        # beside the runs instead, so a sweep compiles them once (Python writes each file
        # atomically: runs side by side may share it).
        self.env.pop("PYTHONDONTWRITEBYTECODE", None)
        self.env.setdefault("PYTHONPYCACHEPREFIX", str(self.out.parent / ".pycache"))
        # roscore's launch file with its two commands run once for every run beside this one.
        self.env.update(core_env(self.out.parent / ".ros_etc", self.env))
        # The log folder is the run's own, new: no need to measure its size first.
        self.cmd = ["roslaunch", "-p", str(self.port), "--screen", "--skip-log-check"]
        self.cmd += ["dual_arm_htn", launch]
        self.cmd += [f"{k}:={v}" for k, v in args]
        self.proc: Optional[subprocess.Popen] = None
        self.mark: Optional[str] = None
        self._log = None
        self._drained: Optional[threading.Thread] = None

    def __enter__(self) -> "Launch":
        self._log = open(self.log_path, "w")
        # The launch's processes carry a mark of their own (not its clients): its stop finds them.
        env = marked(self.env)
        self.mark = env[LAUNCH_MARK]
        self.proc = subprocess.Popen(
            self.cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env=env,
        )
        return self

    def lines(self):
        """The launch's output, line by line (each also written to the log), until it ends."""
        for line in self.proc.stdout:
            self._log.write(line)
            yield line.strip()

    def drain(self) -> threading.Thread:
        """Copy the output to the log in a thread (when nobody reads :meth:`lines`); once."""
        if self._drained is not None:
            return self._drained
        t = threading.Thread(target=lambda: all(True for _ in self.lines()), daemon=True)
        t.start()
        self._drained = t
        return t

    def interrupt(self) -> None:
        """SIGINT to the launch's process group (as Ctrl-C would)."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass

    def __exit__(self, *exc) -> None:
        stop_launch(self.proc, STOP_GRACE, self.mark)
        if self._drained is not None:
            self._drained.join(STOP_GRACE)  # the output's end (the process is gone) is in the log
        self._log.close()


#: Launches being stopped in the background (:func:`stop_later`).
_STOPPING: List[threading.Thread] = []
_STOPPING_LOCK = threading.Lock()


def stop_later(system: "Launch") -> None:
    """Stop a launch whose record is final in a thread of its own: its shutdown (roslaunch's SIGINT
    to every node, their exits, the master's) takes about 2 s of mostly waiting, which the next run
    of a sweep need not wait for. :func:`wait_stopped` waits for every such stop."""
    t = threading.Thread(target=lambda: (system.drain(), system.__exit__(None, None, None)))
    with _STOPPING_LOCK:
        _STOPPING[:] = [x for x in _STOPPING if x.is_alive()]
        _STOPPING.append(t)
    t.start()


def wait_stopped(timeout: float = 3 * STOP_GRACE + 10.0) -> bool:
    """Wait until every launch :func:`stop_later` is stopping has ended; False if one is left."""
    deadline = time.monotonic() + timeout
    with _STOPPING_LOCK:
        threads = list(_STOPPING)
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    return not any(t.is_alive() for t in threads)


def run_system(
    scenario: str,
    strategy: str,
    seed: int,
    out: Path,
    timeout: float = 600.0,
    on_line: Optional[Callable[[str], None]] = None,
    launch: str = "system.launch",
    args: Sequence[Tuple[str, str]] = (),
    to_the_end: bool = False,
) -> dict:
    """One run of ``roslaunch dual_arm_htn <launch>`` (:class:`Launch`); returns its final record.

    The launch is stopped as soon as the final record is on disk (the referee has written it), so a
    slow shutdown does not hold up a sweep.

    :param out: the run's folder (metrics.json, plan.txt, pictures, roslaunch.log, ros_home/).
    :param timeout: wall seconds before the run is stopped.
    :param on_line: called with every progress line and metrics line printed.
    :param launch: the launch file of the package.
    :param args: further launch arguments, (name, value) pairs.
    :param to_the_end: let the launch end by itself (a required node of its own ends it, e.g.
        demo_rviz.launch's last screenshot) rather than stop it at the final record.
    :raises RunFailed: no final record within the time limit (the message says why).
    """
    out = Path(out).resolve()
    metrics_file = out / "metrics.json"
    if metrics_file.exists():
        metrics_file.unlink()
    sim = dict(args).get("sim", "true") != "false"
    base = [("scenario", scenario), ("strategy", strategy), ("seed", str(seed)), ("out", str(out))]
    if sim and "kit" not in dict(args):
        base += _kit_arg(scenario, seed)
    t0 = time.monotonic()
    for _attempt in (0, 1):
        system = Launch(out, launch, base + list(args))
        busy = done = False
        system.__enter__()
        timer = threading.Timer(max(0.0, t0 + timeout - time.monotonic()), system.interrupt)
        timer.daemon = True
        timer.start()
        try:
            for s in system.lines():
                if "Address already in use" in s:
                    busy = True
                if on_line and (s.startswith("[progress]") or s.startswith('{"scenario"')):
                    on_line(s)
                m = _metrics_line(s)
                final = m is not None and (not sim or m.get("mistakes") is not None)
                if final and not to_the_end and read_final(metrics_file, sim) is not None:
                    done = True
                    break
        finally:
            timer.cancel()
            if done:
                stop_later(system)
            else:
                system.__exit__(None, None, None)
        # Another process took the port between choosing it and the master's bind: once more.
        if not (busy and read_final(metrics_file, sim) is None):
            break
    record = read_final(metrics_file, sim)
    if record is None and sim:
        record = _without_simulator(read_final(metrics_file, sim=False))
    if record is None:
        why = "timed out" if time.monotonic() - t0 > timeout else "ended"
        raise RunFailed(
            f"{scenario}/{strategy}/seed {seed}: {why} without a final record after "
            f"{time.monotonic() - t0:.0f} s; see {out / 'roslaunch.log'}"
        )
    return record


#: The error a record gets when the simulator's side of it never came.
NO_SIMULATOR = "the simulator's side of the record is missing (the driver ended before the run)"


def _without_simulator(record: Optional[dict]) -> Optional[dict]:
    """The executive's record of a simulated run that ended without the simulator's side (its
    driver died: the executive's record names it), as a failed run: nobody counted its mistakes."""
    if record is None:
        return None
    record = dict(record)
    record["completed"] = False
    record["error"] = "; ".join(e for e in (record.get("error") or "", NO_SIMULATOR) if e)
    return record


def _kit_arg(scenario: str, seed: int) -> List[Tuple[str, str]]:
    """The scenario's kit as a launch argument (the sweep tells the robot which puzzle it faces,
    as a user would), so that roslaunch need not run scripts/scenario_kit for it (a Python start
    of half a second on every run's way up); none when the scenario cannot be read here (the
    launch then says why)."""
    try:
        return [("kit", scenarios.kit_text(scenarios.load(scenario, seed)))]
    except scenarios.ScenarioError:
        return []


def run(spec: RunSpec, root: Path, timeout: float = 900.0) -> dict:
    """One run of a sweep, in ``<root>/<spec.name>``; its record, never an exception: a run that
    produced no record gets :func:`failed_record`. ``run_s`` is the run's wall time from its
    start to its final record (start-up included; the shutdown goes on in the background)."""
    t0 = time.monotonic()
    try:
        record = run_system(
            spec.scenario, spec.strategy, spec.seed, Path(root) / spec.name, timeout, args=spec.args
        )
    except (RunFailed, OSError) as e:
        return failed_record(spec, str(e), time.monotonic() - t0)
    record = dict(record)
    record["run_s"] = round(time.monotonic() - t0, 2)
    if spec.tag:
        record["tag"] = spec.tag
    return record
