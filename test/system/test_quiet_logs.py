"""A whole s1 run logs no repeating warning: every log the run leaves (the launch's screen output and
every node's log file in its ROS_HOME) is read, the numbers in each warning or error line are
masked, and no such line may occur three times or more; TF_REPEATED_DATA not once. Brings the
whole system up: run it under the system lock, as the rostests.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

from dual_arm_htn.benchmark.runs import RunSpec, run, solved

#: Lines that say something is wrong (roslaunch's screen, rospy's and roscpp's log formats).
_BAD = re.compile(r"\[(WARN|WARNING|ERROR)\]|\bWARN(ING)?\b|\bERROR\b|TF_REPEATED_DATA")
#: Numbers (times, stamps, pids, addresses) differ between repeats of one warning.
_NUMBER = re.compile(r"[0-9]+(\.[0-9]+)?")
#: A warning this often is a repeating one.
REPEATS = 3
#: The master's thread pool logs a traceback for each publisher update it could not deliver to a
#: node that had already exited: the launch's teardown, after the run, not the system's behaviour.
_TEARDOWN = re.compile(r"^\[rosmaster\.threadpool\]")


def warnings_of(folder: Path) -> tuple[Counter, int]:
    """Each warning or error line of the run's logs (numbers masked) with how often it occurs, and
    how many log files were read."""
    seen: Counter = Counter()
    files = sorted(folder.rglob("*.log"))
    for path in files:
        for line in path.read_text(errors="replace").splitlines():
            if _BAD.search(line) and not _TEARDOWN.search(line):
                # A log file's own prefix ("[rosout][WARNING] <date> <time>:") is masked with it.
                seen[_NUMBER.sub("#", line.strip())] += 1
    return seen, len(files)


def test_an_s1_run_repeats_no_warning(tmp_path):
    spec = RunSpec("s1_five_pieces", "F", 0, tag="quiet")
    record = run(spec, tmp_path, timeout=300.0)
    assert solved(record), record.get("error")
    seen, files = warnings_of(tmp_path / spec.name)
    assert files >= 6, f"only {files} log files: the nodes' logs were not found"
    assert not [w for w in seen if "TF_REPEATED_DATA" in w]
    repeated = {w: n for w, n in seen.items() if n >= REPEATS}
    assert not repeated, "\n".join(f"{n}x {w[:200]}" for w, n in repeated.items())
