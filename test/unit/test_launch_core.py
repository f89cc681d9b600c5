"""roscore's launch file for a sweep's launches (dual_arm_htn.ros.launching.core_env): its
commands run once, its master and rosout kept. No master needed."""

import xml.etree.ElementTree as ET

from dual_arm_htn.ros.launching import core_env

ROSCORE = """<launch>
  <group ns="/">
    <param name="rosversion" command="echo 1.2.3" />
    <param name="rosdistro" command="printf 'tiny'" />
    <node pkg="rosout" type="rosout" name="rosout" respawn="true"/>
  </group>
</launch>
"""


def test_the_commands_of_roscore_become_values_once(tmp_path):
    etc = tmp_path / "etc"
    etc.mkdir()
    (etc / "roscore.xml").write_text(ROSCORE)
    (etc / "python_logging.conf").write_text("[loggers]\n")
    env = core_env(tmp_path / "copy", {"ROS_ETC_DIR": str(etc)})
    assert env == {"ROS_ETC_DIR": str(tmp_path / "copy")}
    root = ET.parse(tmp_path / "copy" / "roscore.xml").getroot()
    params = {p.get("name"): p.attrib for p in root.iter("param")}
    assert params == {
        "rosversion": {"name": "rosversion", "value": "1.2.3"},
        "rosdistro": {"name": "rosdistro", "value": "tiny"},
    }
    assert [n.attrib for n in root.iter("node")] == [
        {"pkg": "rosout", "type": "rosout", "name": "rosout", "respawn": "true"}
    ]
    # rospy's logging configuration, which it looks for in the same folder, goes with it.
    assert (tmp_path / "copy" / "python_logging.conf").read_text() == "[loggers]\n"
    # Once written, later launches use it as it is (the commands do not run again).
    (etc / "roscore.xml").write_text(ROSCORE.replace("echo 1.2.3", "false"))
    assert core_env(tmp_path / "copy", {"ROS_ETC_DIR": str(etc)}) == env
    assert "1.2.3" in (tmp_path / "copy" / "roscore.xml").read_text()


def test_a_failing_command_leaves_the_launch_as_it_was(tmp_path):
    etc = tmp_path / "etc"
    etc.mkdir()
    (etc / "roscore.xml").write_text(ROSCORE.replace("echo 1.2.3", "false"))
    assert core_env(tmp_path / "copy", {"ROS_ETC_DIR": str(etc)}) == {}
    assert not (tmp_path / "copy" / "roscore.xml").exists()


def test_without_ros_etc_dir_the_systems_file_is_copied(tmp_path):
    env = core_env(tmp_path / "copy", {})
    assert env == {"ROS_ETC_DIR": str(tmp_path / "copy")}
    root = ET.parse(tmp_path / "copy" / "roscore.xml").getroot()
    assert [n.get("name") for n in root.iter("node")] == ["rosout"]
    assert all("command" not in p.attrib for p in root.iter("param"))
