"""RViz is optional: system.launch starts it only with rviz:=true, with the package's display
configuration, whose displays look at the topics the system publishes."""

from pathlib import Path

import pytest
import yaml

pytest.importorskip("roslaunch")
import roslaunch.config  # noqa: E402
import roslaunch.xmlloader  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def nodes(*argv):
    loader = roslaunch.xmlloader.XmlLoader()
    config = roslaunch.config.ROSLaunchConfig()
    loader.load(str(ROOT / "launch/system.launch"), config, argv=list(argv), verbose=False)
    return {n.name: n for n in config.nodes}


def test_rviz_comes_only_when_asked_for_with_the_package_config():
    assert "rviz" not in nodes()
    rviz = nodes("rviz:=true")["rviz"]
    assert (rviz.package, rviz.type, rviz.required) == ("rviz", "rviz", False)
    flag, config = rviz.args.split()
    # The package's file, through $(find) (the workspace may reach the source by a link).
    assert flag == "-d" and Path(config).resolve() == (ROOT / "config/dual_arm_htn.rviz").resolve()


def test_the_config_shows_the_cell_the_markers_and_the_camera_from_world():
    doc = yaml.safe_load((ROOT / "config/dual_arm_htn.rviz").read_text())
    vm = doc["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "world"
    displays = {d["Class"]: d for d in vm["Displays"]}
    assert displays["rviz/RobotModel"]["Robot Description"] == "robot_description"
    assert displays["rviz/RobotModel"]["Enabled"]
    assert not displays["rviz/TF"]["Enabled"]  # off by default, one click away
    assert displays["rviz/MarkerArray"]["Marker Topic"] == "viz/markers"
    assert displays["rviz/Image"]["Image Topic"] == "perception/debug_image"
    view = vm["Views"]["Current"]
    assert view["Class"] == "rviz/Orbit"
    # The orbit looks at the space between the arms, above the table (config/world.yaml).
    focal = view["Focal Point"]
    assert 0.1 < focal["X"] < 0.9 and abs(focal["Y"]) < 0.3 and 0.7 < focal["Z"] < 1.3
