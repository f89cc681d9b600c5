"""Lint of every launch and rostest file, as roslaunch_add_file_check would do it, with no master.

Each file is parsed by roslaunch's own XmlLoader into a ROSLaunchConfig (substitutions resolved,
includes followed, rosparam and textfile files read); then the node and test types are checked
against the package's programs. Files are named from the repository root (the tests live in the
source tree only).
"""

import os
import re
import xml.dom.minidom
from pathlib import Path

import pytest

pytest.importorskip("roslaunch")
import roslaunch.config  # noqa: E402
import roslaunch.xmlloader  # noqa: E402
import roslib.packages  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PKG = "dual_arm_htn"

LAUNCH_FILES = sorted(ROOT.glob("launch/*.launch")) + sorted(ROOT.glob("launch/inc/*.launch.xml"))
TEST_FILES = sorted(ROOT.glob("test/rostest/*.test")) + sorted(
    ROOT.glob("test/rostest/inc/*.launch.xml")
)
ALL_FILES = LAUNCH_FILES + TEST_FILES

# Values for the args an include file requires from its includer (no default), so that the file
# loads on its own; anything else gets a neutral string.
PLACEHOLDER_ARGS = {"strategy": "F", "scenario": "s1_five_pieces", "out": "/tmp/dual_arm_htn_lint"}

SYSTEM_NODES = {
    "robot_state_publisher",
    "wam_driver",
    "motion_planner",
    "perception",
    "htn_planner",
    "executive",
}
#: Packages other than ours whose nodes the launch files may start.
OTHER_PACKAGES = {"robot_state_publisher", "rviz"}


def _rel(path):
    return str(Path(path).relative_to(ROOT))


def _dom(path):
    return xml.dom.minidom.parse(str(path))


def _required_args(path):
    """Args declared in the file itself with neither default nor value (its includer sets them)."""
    return [
        a.getAttribute("name")
        for a in _dom(path).getElementsByTagName("arg")
        if a.parentNode.tagName == "launch"
        and not a.hasAttribute("default")
        and not a.hasAttribute("value")
    ]


def _load(path, argv=None):
    """The file loaded by roslaunch's XML loader (unset args are an error, as in roslaunch)."""
    loader = roslaunch.xmlloader.XmlLoader()
    loader.ignore_unset_args = False  # set by load_config_default, read by load()
    config = roslaunch.config.ROSLaunchConfig()
    args = [f"{n}:={PLACEHOLDER_ARGS.get(n, 'x')}" for n in _required_args(path)]
    loader.load(str(path), config, argv=(argv or []) + args, verbose=False)
    return config


def _catkin_targets():
    """Executables built by src/motion_planner/motion_planner.cmake."""
    text = (ROOT / "src/motion_planner/motion_planner.cmake").read_text()
    return set(re.findall(r"add_executable\(\s*([A-Za-z0-9_]+)", text))


def _is_program(path):
    return path.is_file() and os.access(path, os.X_OK)


def _node_ok(node_type, test_node):
    if test_node:
        # rostest finds test programs in the package; ours live in test/rostest/.
        return _is_program(ROOT / "test/rostest" / node_type)
    return _is_program(ROOT / "scripts" / node_type) or node_type in _catkin_targets()


def test_the_files_are_found():
    """The globs see the files (a lint over nothing would pass vacuously)."""
    names = {_rel(p) for p in ALL_FILES}
    assert "launch/system.launch" in names
    assert "launch/inc/executive.launch.xml" in names
    assert "test/rostest/inc/system_case.launch.xml" in names
    assert len([p for p in TEST_FILES if p.suffix == ".test"]) >= 5


@pytest.mark.parametrize("path", ALL_FILES, ids=_rel)
def test_loads_with_roslaunch_and_types_exist(path):
    """Loads with no error or config error; every node and test of ours names a program we have."""
    config = _load(path)
    assert not config.config_errors, config.config_errors
    for item in list(config.nodes) + list(config.tests):
        if item.package in OTHER_PACKAGES:
            # Another package's node (Debian's): its program is where roslaunch will look.
            assert roslib.packages.find_node(item.package, item.type), f"{item.package}/{item.type}"
            continue
        assert item.package == PKG, f"{_rel(path)}: {item.name} is from package {item.package}"
        test_node = item in config.tests
        assert _node_ok(item.type, test_node), (
            f"{_rel(path)}: {'test' if test_node else 'node'} {item.name} has type {item.type}, "
            "which is neither a program in scripts/ (test/rostest/ for tests) nor a target of "
            "src/motion_planner/motion_planner.cmake"
        )


def test_system_launch_brings_up_the_five_nodes():
    """launch/system.launch with its default args declares exactly the system's nodes."""
    config = _load(ROOT / "launch/system.launch")
    names = {n.name for n in config.nodes}
    assert names == SYSTEM_NODES
    assert config.params["/use_sim_time"].value is True
    assert "<robot" in config.params["/robot_description"].value
    # The executive gets its strategy from the launch args.
    assert config.params["/executive/strategy"].value == "F"
    # The driver referees the run (its record in out), and the executive's end ends the launch.
    assert config.params["/wam_driver/referee/out"].value == config.params["/executive/out"].value
    assert config.params["/wam_driver/referee/strategy"].value == "F"
    (executive,) = [n for n in config.nodes if n.name == "executive"]
    assert executive.required
    assert not config.tests


def test_system_launch_without_executive():
    """executive:=false leaves the executive out (htn_planner.test relies on it)."""
    config = _load(ROOT / "launch/system.launch", argv=["executive:=false"])
    assert {n.name for n in config.nodes} == SYSTEM_NODES - {"executive"}
    assert config.params["/wam_driver/referee/out"].value == ""  # no run: nothing to referee


def test_robot_state_publisher_publishes_the_description_on_loopback():
    """Debian's robot_state_publisher turns robot_description and joint_states into TF; as a
    roscpp node it gets the loopback-bind library (its XML-RPC server would listen everywhere)."""
    for argv in ([], ["sim:=false"]):
        config = _load(ROOT / "launch/system.launch", argv=argv)
        (rsp,) = [n for n in config.nodes if n.name == "robot_state_publisher"]
        assert (rsp.package, rsp.type) == ("robot_state_publisher", "robot_state_publisher")
        assert dict(rsp.env_args)["LD_PRELOAD"].split()[0] == "libdual_arm_htn_loopback_bind.so"
        assert not rsp.remap_args  # joint_states and robot_description by their standard names


def test_system_launch_on_a_real_cell():
    """sim:=false starts no simulator (nothing provides sim/ services), runs on the wall clock and
    points perception at the camera driver's namespace and depth image."""
    argv = ["sim:=false", "camera:=camera", "depth:=depth_registered"]
    config = _load(ROOT / "launch/system.launch", argv=argv)
    assert {n.name for n in config.nodes} == SYSTEM_NODES - {"wam_driver"}
    assert config.params["/use_sim_time"].value is False
    assert "<robot" in config.params["/robot_description"].value
    (perception,) = [n for n in config.nodes if n.name == "perception"]
    assert dict(perception.remap_args) == {
        "kinect/rgb/image_raw": "camera/rgb/image_raw",
        "kinect/rgb/camera_info": "camera/rgb/camera_info",
        "kinect/depth/image_raw": "camera/depth_registered/image_raw",
    }
    # In simulation the camera is the driver's own kinect namespace.
    sim = _load(ROOT / "launch/system.launch")
    (perception,) = [n for n in sim.nodes if n.name == "perception"]
    assert all(to == src for src, to in perception.remap_args), perception.remap_args


@pytest.mark.parametrize(
    "kit, value",
    [("[circle, hexagon]", ["circle", "hexagon"]), ("circle,hexagon", "circle,hexagon")],
)
def test_system_launch_sets_the_kit_a_user_gives(kit, value):
    """kit:= becomes the kit parameter of the launch namespace, as YAML: a list stays a list, a
    comma-separated string a string (ros/kit.py reads both)."""
    config = _load(ROOT / "launch/system.launch", argv=["sim:=false", f"kit:={kit}"])
    assert config.params["/kit"].value == value


def test_system_launch_writes_its_run_where_the_user_may(monkeypatch):
    """The default output folder is under ROS_HOME, not in the package (an install space's share
    folder is usually read-only)."""
    monkeypatch.setenv("ROS_HOME", "/tmp/dual_arm_htn_lint_home")
    config = _load(ROOT / "launch/system.launch")
    assert config.params["/executive/out"].value == "/tmp/dual_arm_htn_lint_home/dual_arm_htn/run"


def test_an_unset_arg_is_an_error():
    """The loader really checks: an include file loaded without its required args fails."""
    path = ROOT / "launch/inc/executive.launch.xml"
    assert _required_args(path)
    loader = roslaunch.xmlloader.XmlLoader()
    loader.ignore_unset_args = False
    with pytest.raises(roslaunch.xmlloader.XmlParseException, match="requires the"):
        loader.load(str(path), roslaunch.config.ROSLaunchConfig(), argv=[], verbose=False)


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=_rel)
def test_every_arg_is_documented(path):
    """Each <arg> of a launch file has a doc= text (roslaunch --ros-args shows it)."""
    undocumented = [
        a.getAttribute("name")
        for a in _dom(path).getElementsByTagName("arg")
        if a.parentNode.tagName == "launch" and not a.getAttribute("doc").strip()
    ]
    assert not undocumented, f"{_rel(path)}: args without doc=: {undocumented}"


@pytest.mark.parametrize("path", TEST_FILES, ids=_rel)
def test_every_test_has_a_time_limit(path):
    """Each <test> sets time-limit (rostest's default of 60 s is not a choice anybody made)."""
    for t in _dom(path).getElementsByTagName("test"):
        limit = t.getAttribute("time-limit")
        assert limit, f"{_rel(path)}: test {t.getAttribute('test-name')} has no time-limit"
        assert float(limit) > 0.0


def test_the_rostests_run_tests():
    """Every .test file declares at least one <test>, directly or through its include."""
    for path in (p for p in TEST_FILES if p.suffix == ".test"):
        assert _load(path).tests, f"{_rel(path)} runs no test"
