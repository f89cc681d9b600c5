#!/usr/bin/env python3
"""Run every test tier (pytest unit tests, C++ gtests, rostests, whole-system tests) and print one
summary line.

The last line reads ``N passed, N failed, N skipped`` over all tiers; the exit status is non-zero when
any test failed or a tier could not run. The rostests are the ones ``catkin_make run_tests`` runs
(each registered with ``add_rostest``), one rostest call per file so that each has its own log. The
whole-system tests (``test/system``) bring the system up themselves, as a user or the launch helpers
do: from an install space, and with the default network settings.
"""

from __future__ import annotations

import argparse
import glob
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def count_junit(path: Path):
    """(passed, failed, skipped) in one JUnit XML file."""
    tree = ET.parse(path)
    passed = failed = skipped = 0
    for case in tree.iter("testcase"):
        kinds = {child.tag for child in case}
        if "failure" in kinds or "error" in kinds:
            failed += 1
        elif "skipped" in kinds:
            skipped += 1
        else:
            passed += 1
    return passed, failed, skipped


def run(cmd, log: Path, timeout: float) -> int:
    """Run a command, its output to the console and to ``log``; the exit code (124 on time-out)."""
    print("$", " ".join(str(c) for c in cmd), flush=True)
    with open(log, "w") as f:
        try:
            proc = subprocess.run(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout, cwd=ROOT
            )
        except subprocess.TimeoutExpired as e:
            f.write((e.stdout or b"").decode(errors="replace"))
            print(f"TIMEOUT after {timeout:.0f} s: {cmd}")
            return 124
        out = proc.stdout.decode(errors="replace")
        f.write(out)
    tail = out.strip().splitlines()[-15:]
    print("\n".join("    " + line for line in tail), flush=True)
    return proc.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ws", required=True, help="catkin workspace")
    ap.add_argument("--results", required=True, help="folder for the JUnit XML files")
    ap.add_argument("--only", choices=["unit", "gtest", "rostest", "system"], help="run one tier")
    args = ap.parse_args()
    res = Path(args.results)
    for old in res.glob("**/*.xml"):
        old.unlink()
    res.mkdir(parents=True, exist_ok=True)
    totals = [0, 0, 0]
    broken = []  # tiers or files whose runner failed without a result file

    def add(xml: Path, what: str, rc: int):
        if xml.exists():
            p, f, s = count_junit(xml)
            if rc != 0 and f == 0:
                f = 1  # the runner failed although no case did (a crash or a time-out)
                broken.append(what)
        else:
            p, f, s = 0, 1, 0
            broken.append(what)
        totals[0] += p
        totals[1] += f
        totals[2] += s

    def pytest(tier: str, folder: str, timeout: float):
        xml = res / f"{tier}.xml"
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", folder]
        rc = run(cmd + [f"--junitxml={xml}"], res / f"{tier}.log", timeout)
        add(xml, f"pytest {folder}", rc if rc != 5 else 0)

    t0 = time.time()
    if args.only in (None, "unit"):
        pytest("unit", "test/unit", 900)
    if args.only in (None, "gtest"):
        bins = sorted(glob.glob(os.path.join(args.ws, "devel/lib/dual_arm_htn/test_*")))
        for b in bins:
            xml = res / f"gtest-{Path(b).name}.xml"
            rc = run([b, f"--gtest_output=xml:{xml}"], res / f"gtest-{Path(b).name}.log", 900)
            add(xml, b, rc)
    if args.only in (None, "rostest"):
        for t in sorted((ROOT / "test/rostest").glob("*.test")):
            d = res / "rostest" / t.stem  # one folder per file: its results are all in it
            rc = run(
                ["rostest", "--results-base-dir", str(d), "dual_arm_htn", t.name],
                res / f"rostest-{t.stem}.log",
                900,
            )
            xmls = list(d.glob("**/*.xml"))
            # rostest writes one summary file and one per test node; count the node files.
            nodes = [x for x in xmls if not x.name.startswith("rostest-")] or xmls
            if not nodes:
                add(d / "missing.xml", t.name, rc)
            for x in nodes:
                add(x, t.name, rc)
                rc = 0  # a failed run is charged once
    if args.only in (None, "system"):
        # The install-space test installs this workspace's build into a temporary folder.
        os.environ["DUAL_ARM_HTN_WS"] = str(Path(args.ws).resolve())
        pytest("system", "test/system", 900)
    if broken:
        print("runners that failed without a passing result:", ", ".join(broken))
    print(f"total {time.time() - t0:.0f} s")
    print(f"{totals[0]} passed, {totals[1]} failed, {totals[2]} skipped")
    return 1 if totals[1] else 0


if __name__ == "__main__":
    sys.exit(main())
