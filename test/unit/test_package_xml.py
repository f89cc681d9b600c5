"""package.xml declares what the package really uses, and nothing else: every module the Python
imports, every header family the C++ includes, every type the interfaces name and every package
whose node a launch file starts, mapped to its rosdep key (rosdistro's Noetic names)."""

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Python modules that are not ROS packages -> their rosdep key.
PYTHON_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "cv2": "python3-opencv",
    "pybullet": "python3-pybullet-pip",
    "pybullet_utils": "python3-pybullet-pip",
    "matplotlib": "python3-matplotlib",
    "rospkg": "python3-rospkg",
    "pytest": "python3-pytest",
    "PyKDL": "python3-pykdl",
}
#: Imported only where present, by a benchmark that installs it itself (make bench-motion), or
#: only by a sweep sent to a Dask cluster (make bench SCHEDULER=...; PyPI, requirements.txt).
OPTIONAL_MODULES = {"trac_ik", "distributed"}
#: Header folders of the C++ -> rosdep key (the C++ standard library's headers have no folder).
CXX_KEYS = {
    "sys": None,  # the C library's (the loopback-bind library)
    "netinet": None,
    "ros": "roscpp",
    "kdl_parser": "kdl_parser",
    "kdl": "liborocos-kdl-dev",
    "urdf_parser": "liburdfdom-dev",
    "urdf_model": "liburdfdom-dev",
    "ompl": "ompl",
    "fcl": "libfcl-dev",
    "Eigen": "eigen",
    "gtest": "gtest",
}
#: Packages the package needs at run time without importing them: programs it runs.
PROGRAMS = {"roslaunch": "src/dual_arm_htn/benchmark/runs.py"}
#: Keys the build itself needs (catkin, the message generators and their run-time half).
BUILD_KEYS = {"catkin", "message_generation", "message_runtime"}
#: Test-side packages used without an import: rostest runs the .test files, rosgraph comes in by
#: test_loopback's import (a ROS package, found below).
TEST_PROGRAMS = {"rostest"}


def _declared():
    root = ET.parse(ROOT / "package.xml").getroot()
    kinds = {}
    for tag in ("depend", "build_depend", "build_export_depend", "exec_depend", "test_depend"):
        for e in root.findall(tag):
            kinds.setdefault(e.text.strip(), set()).add(tag)
    return kinds


def _imports(paths):
    """Top-level module names imported by the Python files."""
    names = set()
    for path in paths:
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif (  # pytest.importorskip("X"): a test that needs X
                isinstance(node, ast.Call)
                and getattr(node.func, "attr", None) == "importorskip"
                and node.args
                and isinstance(node.args[0], ast.Constant)
            ):
                names.add(str(node.args[0].value).split(".")[0])
    return names


def _python_files(*folders):
    files = []
    for folder in folders:
        for p in (ROOT / folder).rglob("*"):
            if p.is_file() and (
                p.suffix == ".py" or p.read_bytes()[:20].startswith(b"#!/usr/bin/env python")
            ):
                files.append(p)
    return files


def _keys_of_modules(modules, local):
    """rosdep keys of imported modules (ROS packages are their own key); unknown names fail."""
    keys = set()
    for name in sorted(modules - set(sys.stdlib_module_names) - local - OPTIONAL_MODULES):
        if name in PYTHON_KEYS:
            keys.add(PYTHON_KEYS[name])
        else:
            keys.add(name)  # a ROS package: rospy, actionlib, sensor_msgs, ...
    return keys


def _cxx_keys(paths):
    """rosdep keys of the header folders the C++ files include (an unknown folder fails)."""
    keys = set()
    for path in paths:
        for folder in re.findall(r"#include <([A-Za-z_0-9]+)/", path.read_text()):
            keys.add(CXX_KEYS[folder])
    return keys - {None}


def _interface_keys():
    """Packages of the field types of msg/, srv/, action/ (an action also needs actionlib_msgs
    and std_msgs for the messages generated around it)."""
    keys = set()
    for path in list((ROOT / "msg").glob("*.msg")) + list((ROOT / "srv").glob("*.srv")):
        keys.update(re.findall(r"^\s*([a-z_]+)/[A-Za-z]", path.read_text(), re.M))
    actions = list((ROOT / "action").glob("*.action"))
    for path in actions:
        keys.update(re.findall(r"^\s*([a-z_]+)/[A-Za-z]", path.read_text(), re.M))
    if actions:
        keys.update({"actionlib_msgs", "std_msgs"})
    return keys - {"dual_arm_htn"}


def _launch_keys():
    keys = set()
    for path in list((ROOT / "launch").rglob("*.launch")) + list((ROOT / "launch").rglob("*.xml")):
        keys.update(re.findall(r'<node[^>]*\bpkg="([^"]+)"', path.read_text()))
    return keys - {"dual_arm_htn"}


#: the package and the tests' own helper modules (test/unit/_*.py, e.g. _htn_fixtures)
LOCAL = {"dual_arm_htn"} | {p.stem for p in (ROOT / "test").rglob("_*.py") if p.stem != "__init__"}


def _run_keys():
    py = _keys_of_modules(_imports(_python_files("src", "scripts")), LOCAL)
    cxx = _cxx_keys(list((ROOT / "src").rglob("*.cpp")) + list((ROOT / "include").rglob("*.h")))
    return py | cxx | _interface_keys() | _launch_keys() | set(PROGRAMS)


def _test_keys():
    py = _keys_of_modules(_imports(_python_files("test")), LOCAL)
    return (py | _cxx_keys((ROOT / "test").rglob("*.cpp")) | TEST_PROGRAMS) - _run_keys()


def test_the_maps_see_what_the_code_uses():
    """The scans find the package's main dependencies (a scan that found nothing would pass)."""
    run = _run_keys()
    assert {"rospy", "roscpp", "ompl", "python3-numpy", "geometry_msgs"} <= run
    for program, user in PROGRAMS.items():
        assert f'"{program}"' in (ROOT / user).read_text(), f"{user} no longer runs {program}"


def test_everything_used_is_declared():
    declared = _declared()
    missing = sorted(
        k for k in _run_keys() if not declared.get(k, set()) - {"test_depend", "build_depend"}
    )
    assert not missing, f"used at run time but not declared (exec_depend or depend): {missing}"
    missing = sorted(k for k in _test_keys() if k not in declared)
    assert not missing, f"used by the tests but not declared (test_depend): {missing}"


def test_nothing_declared_is_unused():
    used = _run_keys() | _test_keys() | BUILD_KEYS
    unused = sorted(set(_declared()) - used)
    assert not unused, f"declared in package.xml but used nowhere: {unused}"


def test_test_only_keys_are_test_depends():
    declared = _declared()
    for key in _test_keys():
        kinds = declared.get(key, set())
        assert kinds == {"test_depend"}, f"{key} is used by tests only, declared as {kinds}"


@pytest.mark.parametrize("key", ["orocos_kdl", "opencv", "pybullet", "python-numpy", "urdf"])
def test_no_key_that_rosdistro_does_not_define_for_noetic(key):
    assert key not in _declared()
