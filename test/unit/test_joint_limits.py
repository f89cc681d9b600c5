"""One source for the WAM's joint velocity and acceleration limits: config/joint_limits.yaml, read
through dual_arm_htn.wam.joint_limits. Every reader must agree with it: the URDF (generated from
it, committed), the motion planner (which loads the file as its parameters), the simulator's safety
check (the referee's verdict) and the executive's wrist turn."""

import xml.etree.ElementTree as ET

import pytest
import yaml

from dual_arm_htn.config import share_dir
from dual_arm_htn.executive.inhand import InHandParams
from dual_arm_htn.sim import safety
from dual_arm_htn.sim.urdf_model import generate
from dual_arm_htn.wam import joint_limits, joint_names, parse_joint_limits

ROOT = share_dir()
YAML = yaml.safe_load((ROOT / "config" / "joint_limits.yaml").read_text())


def _file_limits():
    """(velocity, acceleration) of every joint as the file says, read here on its own."""
    return {
        name: (float(s["max_velocity"]), float(s["max_acceleration"]))
        for name, s in YAML["joint_limits"].items()
    }


def test_the_wam_reads_every_joints_limits_from_the_file():
    assert {n: tuple(v) for n, v in joint_limits().items()} == _file_limits()
    assert set(joint_limits()) == set(joint_names("both"))


@pytest.mark.parametrize("urdf", ["committed", "generated"])
def test_the_urdf_velocity_limits_are_the_files(urdf):
    text = (
        (ROOT / "urdf" / "dual_arm_setup.urdf").read_text() if urdf == "committed" else generate()
    )
    joints = {j.get("name"): j for j in ET.fromstring(text).iter("joint")}
    for name, (velocity, _) in _file_limits().items():
        assert float(joints[name].find("limit").get("velocity")) == pytest.approx(velocity), name


def test_the_motion_planner_loads_the_file_as_its_parameters():
    launch = ET.parse(ROOT / "launch" / "inc" / "motion_planner.launch.xml").getroot()
    node = [n for n in launch.iter("node") if n.get("type") == "motion_planner"][0]
    files = [r.get("file", "") for r in node.iter("rosparam") if r.get("command") == "load"]
    assert any(
        f.endswith("/config/joint_limits.yaml") and "$(find dual_arm_htn)" in f for f in files
    ), files


def test_the_safety_check_and_the_wrist_turn_use_the_files_limits():
    lim = safety.load_limits()
    for name, (velocity, acceleration) in _file_limits().items():
        assert (lim.velocity[name], lim.acceleration[name]) == (velocity, acceleration), name
    p = InHandParams()
    assert (p.max_velocity, p.max_acceleration) == _file_limits()["picker_joint_7"]


def _table(**changes):
    table = {"joint_limits": {n: dict(s) for n, s in YAML["joint_limits"].items()}}
    for name, spec in changes.items():
        if spec is None:
            del table["joint_limits"][name]
        else:
            table["joint_limits"][name] = spec
    return table


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(picker_joint_3=None), "no limits for picker_joint_3"),
        (
            dict(catcher_joint_7=dict(has_velocity_limits=False, max_velocity=1.0)),
            "catcher_joint_7 needs has_velocity_limits",
        ),
        (
            dict(
                picker_joint_1=dict(
                    has_velocity_limits=True,
                    max_velocity=0.0,
                    has_acceleration_limits=True,
                    max_acceleration=1.0,
                )
            ),
            "picker_joint_1 max_velocity must be > 0",
        ),
        (
            dict(
                picker_joint_2=dict(
                    has_velocity_limits=True,
                    max_velocity=1.0,
                    has_acceleration_limits=True,
                    max_acceleration="fast",
                )
            ),
            "picker_joint_2 max_acceleration missing or not a number",
        ),
        (dict(picker_joint_8=dict(YAML["joint_limits"]["picker_joint_1"])), "unknown joints"),
    ],
)
def test_a_file_that_leaves_a_joint_unlimited_or_wrong_is_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        parse_joint_limits(_table(**changes))
    assert parse_joint_limits(_table()) == joint_limits()
