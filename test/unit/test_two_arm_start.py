"""A two-arm motion's two goals start together at the robot's time, without a lead: the shipped
executive parameters stamp both goals with the robot's clock now, and the driver starts the partner
that arrives a few milliseconds later with the goal of its stamp (in step, from the stamp), as a
joint_trajectory_controller would (it starts a goal where it should be by now)."""

from pathlib import Path

import pytest

from dual_arm_htn.config import parse_yaml
from dual_arm_htn.htn.plan import Trajectory, TrajectoryPoint
from dual_arm_htn.ros import executive_clients as clients
from dual_arm_htn.ros import executive_node
from dual_arm_htn.sim.trajectory import StampedStarts
from dual_arm_htn.wam import joint_names

CONFIG = Path(__file__).resolve().parents[2] / "config" / "executive.yaml"
NOW = 41.25  # s: the robot's time when the motion is sent


class _Controller:
    """A trajectory client whose goal has ended as soon as it is sent."""

    def send(self, goal):
        self.goal = goal

    def ended(self):
        return True

    def result(self, deadline):
        return ""

    def result_stamp(self):
        return NOW


def _params(monkeypatch):
    given = dict(parse_yaml(CONFIG.read_text()))
    given.update(strategy="F", scenario="s1_five_pieces", seed=0, out="/nonexistent", order="")
    monkeypatch.setattr(executive_node.rospy, "has_param", lambda n: n.lstrip("~") in given)
    monkeypatch.setattr(executive_node.rospy, "get_param", lambda n: given[n.lstrip("~")])
    return executive_node.read_params()


def test_the_shipped_parameters_stamp_both_goals_with_the_robots_time(monkeypatch):
    params = _params(monkeypatch)
    monkeypatch.setattr(clients.rospy, "get_time", lambda: NOW)
    monkeypatch.setattr(clients.rospy, "Subscriber", lambda *a, **k: None)
    ctl = {"picker": _Controller(), "catcher": _Controller()}
    robot = clients.RosRobot(params, controllers=ctl, gripper=object())
    robot._stamp = NOW
    q0, q1 = (0.0,) * 14, (0.2,) * 14
    both = Trajectory(
        joint_names("both"), (TrajectoryPoint(q0, (), 0.0), TrajectoryPoint(q1, (), 2.0))
    )
    ok, err = robot.execute(both)
    assert ok, err
    stamps = [c.goal.trajectory.header.stamp.to_sec() for c in ctl.values()]
    # One stamp for both, and no lead over the robot's time: no simulated time waits for it.
    assert stamps == pytest.approx([NOW, NOW])


def test_a_negative_lead_is_refused(monkeypatch):
    given = dict(parse_yaml(CONFIG.read_text()), start_delay=-0.01)
    given.update(strategy="F", scenario="s1_five_pieces", seed=0, out="/nonexistent", order="")
    monkeypatch.setattr(executive_node.rospy, "has_param", lambda n: n.lstrip("~") in given)
    monkeypatch.setattr(executive_node.rospy, "get_param", lambda n: given[n.lstrip("~")])
    with pytest.raises(executive_node.ParamError, match="start_delay"):
        executive_node.read_params()


def test_goals_stamped_now_start_together_at_the_stamp():
    starts = StampedStarts(0.05)
    # The first arrives at its stamp, the second 4 ms later (paced at the wall rate meanwhile):
    # both start at the stamp, the second in step with the first.
    assert starts.start(NOW, NOW, 2.0, "picker") == NOW
    assert starts.start(NOW, NOW + 0.004, 2.0, "catcher") == NOW
