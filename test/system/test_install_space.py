"""The install space on its own: ``catkin_make install`` of the workspace into a temporary folder,
then the system run from there, with nothing of the source tree or the devel space on any path.

Needs a built workspace (``make build``; its folder in ``DUAL_ARM_HTN_WS``, else the sourced devel
space's) and brings the whole system up: run it under the system lock, as the rostests.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PKG = "dual_arm_htn"
#: Wall seconds for the whole s1/F run (it takes about 30 s on an idle 2-core machine).
RUN_TIMEOUT = 300.0


def _workspace() -> Path:
    """The catkin workspace whose build folder is installed."""
    if os.environ.get("DUAL_ARM_HTN_WS"):
        return Path(os.environ["DUAL_ARM_HTN_WS"])
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep):
        if prefix.endswith("/devel") and (Path(prefix).parent / "build").is_dir():
            return Path(prefix).parent
    pytest.fail("no catkin workspace: set DUAL_ARM_HTN_WS or source a devel space")


def _clean_env(install: Path, home: Path) -> dict:
    """The environment of a user who sourced only ``install/setup.bash``: the venv's python first
    (PyBullet and OpenCV come from it), no source tree, no devel space."""
    base = {
        "HOME": os.environ.get("HOME", str(home)),
        "PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin",
        "ROS_HOME": str(home),
        "ROS_IP": "127.0.0.1",
        "PYTHONDONTWRITEBYTECODE": "1",
    }
    out = subprocess.run(
        ["bash", "-c", f"source {install}/setup.bash && env -0"],
        env=base,
        check=True,
        capture_output=True,
    ).stdout
    return dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)


def _run(cmd, env, timeout=60.0, cwd=None) -> str:
    proc = subprocess.run(
        cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False
    )
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    """(install folder, its environment, a scratch folder): the workspace installed with
    ``make install DESTDIR=...`` (the build is reused) and moved to a folder of its own, which also
    shows that it does not depend on where it was meant to go."""
    ws = _workspace()
    tmp = tmp_path_factory.mktemp("install_space")
    dest = tmp / "destdir"
    log = tmp / "install.log"
    with open(log, "w") as f:
        rc = subprocess.run(
            ["make", "-C", str(ws / "build"), "install", f"DESTDIR={dest}"],
            stdout=f,
            stderr=subprocess.STDOUT,
            timeout=600,
        ).returncode
    assert rc == 0, f"make install failed: {log.read_text()[-3000:]}"
    prefixes = [p.parent for p in dest.glob("**/.catkin")]
    assert len(prefixes) == 1, f"one install space expected under {dest}: {prefixes}"
    space = tmp / "install"
    shutil.move(str(prefixes[0]), space)
    shutil.rmtree(dest)
    home = tmp / "ros_home"
    home.mkdir()
    return space, _clean_env(space, home), tmp


def test_the_environment_names_nothing_of_the_source_or_devel_space(install):
    space, env, _ = install
    for key in ("ROS_PACKAGE_PATH", "PYTHONPATH", "CMAKE_PREFIX_PATH", "LD_LIBRARY_PATH"):
        for entry in env.get(key, "").split(os.pathsep):
            assert not entry or entry.startswith(str(space)), f"{key} has {entry}"
    assert _run(["rospack", "find", PKG], env).strip() == str(space / "share" / PKG)


def test_every_python_subpackage_and_program_is_installed(install):
    space, env, tmp = install
    src = ROOT / "src"
    packages = sorted(".".join(p.parent.relative_to(src).parts) for p in src.rglob("__init__.py"))
    assert len(packages) >= 7  # dual_arm_htn and its subpackages: a search that found them
    code = (
        "import importlib, sys\n"
        "for name in sys.argv[1:]:\n"
        "    print(importlib.import_module(name).__file__)\n"
        "import dual_arm_htn.config as c\n"
        "print(c.share_dir())\n"
    )
    lines = _run([sys.executable, "-c", code, *packages], env, cwd=tmp).split()
    assert lines[-1] == str(space / "share" / PKG)
    for path in lines:
        assert path.startswith(str(space)), f"{path} is not in the install space"
    programs = sorted(p.name for p in (ROOT / "scripts").iterdir() if os.access(p, os.X_OK))
    for name in programs + ["motion_planner"]:
        assert os.access(space / "lib" / PKG / name, os.X_OK), f"{name} is not installed"
    for sub in (
        "config/puzzle.yaml",
        "config/scenarios",
        "urdf/dual_arm_setup.urdf",
        "package.xml",
    ):
        assert (space / "share" / PKG / sub).exists(), f"{sub} is not installed"


def test_the_messages_of_both_packages_are_installed(install):
    _, env, _ = install
    out = _run(["rosmsg", "md5", "control_msgs/FollowJointTrajectoryAction"], env)
    assert out.strip() == "bc4f9b743838566551c0390c65f1a248"
    for srv in ("HtnPlan", "PlanMotion", "Observe"):
        assert _run(["rossrv", "md5", f"{PKG}/{srv}"], env).strip()


def test_roslaunch_finds_each_launch_file_once_in_the_share_folder(install):
    space, env, tmp = install
    files = _run(["roslaunch", "--files", PKG, "system.launch"], env, cwd=tmp).split()
    assert str(space / "share" / PKG / "launch" / "system.launch") in files
    for f in files:
        assert f.startswith(str(space / "share" / PKG)), f
    assert len(files) == len(set(files))


def test_s1_strategy_F_runs_to_completion_from_the_install_space(install):
    """``rosrun dual_arm_htn demo`` (roslaunch dual_arm_htn system.launch underneath) solves s1."""
    space, env, tmp = install
    out = tmp / "run"
    proc = subprocess.run(
        ["rosrun", PKG, "demo", "--out", str(out), "--timeout", str(RUN_TIMEOUT - 30)],
        env=env,
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT,
        check=False,
    )
    log = out / "roslaunch.log"
    where = f"\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}\nlog: {log}"
    assert proc.returncode == 0, f"the demo failed ({proc.returncode}){where}"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "s1_five_pieces" and metrics["strategy"] == "F"
    assert metrics["inserted"] == metrics["pieces"] == 5, metrics
    assert metrics["mistakes"] == 0, metrics
    # The nodes ran from the install space: roslaunch's own log names each node's program.
    programs = {}
    # The run's ROS_HOME is its own folder (benchmark/runs.py's Launch), or the caller's.
    logs = [Path(env["ROS_HOME"]) / "log", out / "ros_home" / "log"]
    for f in (g for d in logs for g in d.glob("*/roslaunch-*.log")):
        for node, program in re.findall(
            r"process\[([a-z_]+)-\d+\]: args\[\['([^']+)'", f.read_text()
        ):
            programs[node] = program
    assert {"wam_driver", "motion_planner", "perception", "htn_planner", "executive"} <= set(
        programs
    ), programs
    for node, program in programs.items():
        # Debian's nodes (rosout, robot_state_publisher) from /usr, every other from the install.
        ours = program.startswith(str(space / "lib" / PKG))
        assert ours or program.startswith("/usr/"), f"{node} ran {program}"
