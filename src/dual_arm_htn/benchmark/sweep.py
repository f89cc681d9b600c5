"""Sweeps: many independent runs of the system (:mod:`.runs`), ``jobs`` at once on this machine or
on the workers of an existing Dask distributed cluster, every record appended to one JSON-lines
file as soon as its run ends.

Each run has its own master, port and ``ROS_HOME``, so runs share nothing but the CPU. On a cluster
each worker needs this repository built (the workspace sourced, the venv's Python first on PATH):
a run goes to the worker as a :class:`~.runs.RunSpec`, runs there in a folder of its own, and comes
back as its record plus the small files of its folder (plan.txt, metrics.json, the pictures), which
are written into the same run folder here as a local run would have left them. Start workers with
``make bench-worker SCHEDULER=tcp://host:port`` (README, "Benchmarks on a cluster").
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional, Sequence, TextIO

from dual_arm_htn.benchmark import orders
from dual_arm_htn.benchmark.runs import RunSpec, failed_record, run, solved, wait_stopped

#: Files of a run folder a worker sends back (the launch's own logs stay on the worker).
RETURNED = (
    "metrics.json",
    "plan.txt",
    "replans.json",
    "steps.jsonl",
    "roslaunch.log",
    "orders.json",
)
#: ... and every picture the run drew.
RETURNED_SUFFIXES = (".png",)
#: Larger files stay on the worker (a log of a run gone wrong can be big).
MAX_RETURNED_BYTES = 4_000_000


class Progress:
    """A progress bar of a sweep: on a terminal one line redrawn, elsewhere one line per run.

    :param total: runs in the sweep.
    :param stream: where it draws (default: stderr, so that stdout keeps only results).
    """

    def __init__(self, total: int, stream: Optional[TextIO] = None, width: int = 30):
        self.total = total
        self.done = 0
        self.failed = 0
        self.width = width
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self._lock = threading.Lock()

    def text(self, record: dict) -> str:
        """The bar after ``record``'s run, with a one-line account of that run."""
        elapsed = time.monotonic() - self.t0
        filled = int(self.width * self.done / max(1, self.total))
        left = elapsed / self.done * (self.total - self.done) if self.done else 0.0
        what = f"{record.get('scenario')} {record.get('strategy')} seed {record.get('seed')}"
        if record.get("tag"):
            what += f" {record['tag']}"
        if record.get("kind") == "orders" and record.get("completed"):
            how = f"{record.get('planned')}/{record.get('orders')} orders planned"
        elif solved(record):
            how = f"solved, exec {record.get('exec_s', 0) or 0:.1f} s"
        else:
            how = f"FAILED: {str(record.get('error') or 'not solved')[:80]}"
        return (
            f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} runs"
            f"{f', {self.failed} failed' if self.failed else ''}, {_clock(elapsed)} elapsed, "
            f"~{_clock(left)} left | {what}: {how}"
        )

    def update(self, record: dict) -> None:
        """One more run ended."""
        with self._lock:
            self.done += 1
            self.failed += 0 if solved(record) else 1
            line = self.text(record)
            if self.stream.isatty():
                self.stream.write("\r\033[K" + line + ("\n" if self.done == self.total else ""))
            else:
                self.stream.write(line + "\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


def perform(spec: RunSpec, root: Path, timeout: float) -> dict:
    """One job of a sweep in ``<root>/<spec.name>``: a run of the system, or an order computation
    (``spec.kind``); its record, never an exception."""
    if spec.kind == "orders":
        return orders.job(spec, root, timeout)
    return run(spec, root, timeout)


def remote_run(spec: RunSpec, timeout: float) -> Dict[str, object]:
    """A run on a cluster worker, in a temporary folder there: its record and the small files of
    its folder (name -> bytes). Runs in the worker's process (the function is imported there)."""
    root = Path(tempfile.mkdtemp(prefix="dual_arm_htn_run_"))
    try:
        record = perform(spec, root, timeout)
        wait_stopped()  # the launch's last log lines are in its folder, which goes with this call
        folder = root / spec.name
        files: Dict[str, bytes] = {}
        if folder.is_dir():
            for p in sorted(folder.iterdir()):
                wanted = p.name in RETURNED or p.suffix in RETURNED_SUFFIXES
                if wanted and p.is_file() and p.stat().st_size <= MAX_RETURNED_BYTES:
                    files[p.name] = p.read_bytes()
        return {"record": record, "files": files, "folder": str(folder)}
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _store(root: Path, spec: RunSpec, files: Dict[str, bytes]) -> None:
    """A worker's files of one run into the run's folder here."""
    folder = root / spec.name
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / Path(name).name).write_bytes(data)


class Sweep:
    """Runs :class:`~.runs.RunSpec` s and streams their records into ``results`` (JSON lines).

    :param root: the run folders' parent.
    :param results: the JSON-lines file (appended to; one record per line, failed runs too).
    :param jobs: runs at once on this machine (ignored with a scheduler: the cluster's workers
        decide).
    :param scheduler: a Dask distributed scheduler's address (``tcp://host:port``), or None for
        this machine.
    :param timeout: wall seconds per run before it is stopped and recorded as failed.
    :param on_record: called with every record as it arrives (e.g. :meth:`Progress.update`).
    :param results_by_kind: another file for the records of another kind of job (e.g.
        ``{"orders": path}``: order computations are not runs of a strategy).
    """

    def __init__(
        self,
        root: Path,
        results: Path,
        jobs: int = 2,
        scheduler: Optional[str] = None,
        timeout: float = 900.0,
        on_record: Optional[Callable[[dict], None]] = None,
        results_by_kind: Optional[Dict[str, Path]] = None,
    ):
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, not {jobs}")
        self.root = Path(root)
        self.results = Path(results)
        self.jobs = jobs
        self.scheduler = scheduler
        self.timeout = timeout
        self.on_record = on_record
        self.results_by_kind = dict(results_by_kind or {})
        self._lock = threading.Lock()

    def _record(self, spec: RunSpec, record: dict) -> dict:
        record = dict(record)
        record["run"] = spec.as_dict()
        with self._lock:
            with open(self.results_by_kind.get(spec.kind, self.results), "a") as f:
                f.write(json.dumps(record) + "\n")
            if self.on_record:
                self.on_record(record)
        return record

    def run(
        self,
        specs: Sequence[RunSpec],
        more: Optional[Callable[[Dict[int, dict]], Sequence[RunSpec]]] = None,
    ) -> List[dict]:
        """Every run's record, in the order of ``specs`` and then of the runs ``more`` added (the
        file gets them as they end).

        :param more: called after each record with every record so far (index in that order ->
            record); the runs it returns join the sweep behind those still waiting. Runs that
            depend on others' results (the best orders, once every order is computed) then start
            while the rest still run, with no pause for the last ones to end.
        """
        self.root.mkdir(parents=True, exist_ok=True)
        for path in [self.results, *self.results_by_kind.values()]:
            path.parent.mkdir(parents=True, exist_ok=True)
        specs = list(specs)
        if not specs:
            return []
        if self.scheduler:
            done = self._on_cluster(specs, more)
        else:
            done = self._here(specs, more)
            wait_stopped()  # nothing a sweep started outlives it
        return [done[i] for i in range(len(specs))]

    def _here(self, specs: List[RunSpec], more) -> Dict[int, dict]:
        done: Dict[int, dict] = {}
        with ThreadPoolExecutor(max_workers=self.jobs) as pool:

            def submit(first: int) -> None:
                for i in range(first, len(specs)):
                    pending[pool.submit(perform, specs[i], self.root, self.timeout)] = i

            pending: Dict[object, int] = {}
            submit(0)
            while pending:
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in finished:
                    i = pending.pop(fut)
                    try:
                        record = fut.result()
                    except Exception as e:  # noqa: BLE001  (a bug in one run loses no other)
                        record = failed_record(specs[i], f"benchmark: {type(e).__name__}: {e}")
                    done[i] = self._record(specs[i], record)
                    n = len(specs)
                    specs.extend(more(done) if more else ())
                    submit(n)
        return done

    def _on_cluster(self, specs: List[RunSpec], more) -> Dict[int, dict]:
        # Optional dependency (PyPI distributed): only a sweep on a cluster needs it.
        from distributed import Client
        from distributed import as_completed as dask_completed

        done: Dict[int, dict] = {}
        with Client(self.scheduler, timeout=30) as client:
            index = {}
            arrived = dask_completed([])

            def submit(first: int) -> None:
                for i in range(first, len(specs)):
                    fut = client.submit(
                        remote_run,
                        specs[i],
                        self.timeout,
                        key=f"run-{i}-{specs[i].name}",
                        pure=False,
                    )
                    index[fut.key] = i
                    arrived.add(fut)

            submit(0)
            for fut in arrived:
                i = index[fut.key]
                try:
                    answer = fut.result()
                    _store(self.root, specs[i], answer["files"])
                    record = dict(answer["record"])
                    # The worker's folder is gone; its files are in the run's folder here.
                    here = str((self.root / specs[i].name).resolve())
                    record["error"] = str(record.get("error") or "").replace(answer["folder"], here)
                except Exception as e:  # noqa: BLE001  (a worker lost, a run's error: recorded)
                    record = failed_record(specs[i], f"cluster: {type(e).__name__}: {e}")
                done[i] = self._record(specs[i], record)
                n = len(specs)
                specs.extend(more(done) if more else ())
                submit(n)
        return done


def read_results(path: Path) -> List[dict]:
    """Every record of a JSON-lines results file (a line that is not JSON is skipped)."""
    out = []
    try:
        lines = Path(path).read_text().splitlines()
    except OSError:
        return out
    for line in lines:
        try:
            out.append(json.loads(line))
        except ValueError:
            continue
    return out


def longest_first(specs: Iterable[RunSpec], expected: Callable[[RunSpec], float]) -> List[RunSpec]:
    """The runs ordered by expected duration, longest first: with several at once, the sweep then
    does not end on one long run started last."""
    return sorted(specs, key=lambda s: -expected(s))
