"""The executive's robot client after a controller's result, without a master: the result may be
read before the ``/clock`` and ``joint_states`` messages the driver sent ahead of it (other
connections, other threads), so the client must wait for the joint states of the result's moment
and take its time from them; a goal refused while its partner moves stops the partner at once.

The transport is faked: a controller whose result is in while the node's clock and joint states
still say a moment 0.6 s before the motion's end (the failed run's figures: 0.189 rad from the end
pose), the end state delivered a little later, as the joint_states thread would."""

import threading
import time
from types import SimpleNamespace

import pytest
import rospy

from dual_arm_htn.executive.segments import Outcome, PlanContext, SegmentHandlers
from dual_arm_htn.htn.plan import Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.ros import executive_clients as clients
from dual_arm_htn.wam import joint_names

PARAMS = {
    "timeouts": {"trajectory_base": 5.0, "trajectory_factor": 1.0, "gripper": 5.0},
    "start_delay": 0.05,
    "gripper": {"action": "picker/gripper_controller/gripper_cmd"},
}
#: The motion's end (s) and how far behind it the node's clock and joint states still are.
END, LAG = 32.7333, 0.6167
MID = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
FINAL = tuple(v + 0.189 for v in MID)


class FakeController:
    """A trajectory client whose goal ends ``run_s`` wall s after it is sent (None: only when
    cancelled), with ``error`` ("" success) and a result stamped ``stamp``; ``then`` runs in the
    result's thread right after (the joint_states thread, late)."""

    def __init__(self, stamp, run_s=0.0, error="", then=None):
        self.stamp, self.run_s, self.error, self.then = stamp, run_s, error, then
        self.done = threading.Event()
        self.cancelled_running = False

    def send(self, goal):
        self.goal = goal
        if self.run_s is not None:
            threading.Thread(target=self._finish, daemon=True).start()

    def _finish(self):
        time.sleep(self.run_s)
        self.done.set()
        if self.then is not None:
            time.sleep(0.05)
            self.then()

    def ended(self):
        return self.done.is_set()

    def result(self, deadline):
        self.done.wait(max(0.0, deadline - time.monotonic()))
        return self.error if self.done.is_set() else "no result in time"

    def cancel(self):
        if not self.done.is_set():
            self.cancelled_running = True
            self.stamp = END - LAG  # it stopped at once, where the node's joint states say
            self.done.set()
            self.error = "cancelled"

    def result_stamp(self):
        return self.stamp if self.done.is_set() else 0.0


def _joint_state(stamp, picker, catcher=(0.0,) * 7):
    return SimpleNamespace(
        name=list(joint_names("picker")) + list(joint_names("catcher")),
        position=list(picker) + list(catcher),
        header=SimpleNamespace(stamp=rospy.Time.from_sec(stamp)),
    )


@pytest.fixture
def clock(monkeypatch):
    """The node's /clock (s), as its subscription last set it."""
    now = [END - LAG]
    monkeypatch.setattr(clients.rospy, "get_time", lambda: now[0])
    return now


def _robot(controllers):
    robot = clients.RosRobot(PARAMS, controllers=controllers, gripper=object())
    robot._on_joints(_joint_state(END - LAG, MID))  # what the node had read when the result came
    return robot


def _move(arm, q0, q1, duration=2.7355):
    names = joint_names(arm)
    still = (0.0,) * 7
    return Trajectory(
        names, (TrajectoryPoint(q0, still, 0.0), TrajectoryPoint(q1, still, duration))
    )


def test_after_a_result_the_joints_and_the_time_are_those_of_its_end(clock):
    robot = None

    def late_state():  # the driver sent it before the result; this node reads it after
        robot._on_joints(_joint_state(END, FINAL))

    picker = FakeController(END, then=late_state)
    robot = _robot({"picker": picker, "catcher": FakeController(END)})
    ok, err = robot.execute(_move("picker", MID, FINAL))
    assert ok, err
    # The next motion (the examination's dwell) starts from these: the end pose, not a state
    # 0.189 rad before it, which the controller refuses (> 0.05 rad from the arm).
    assert robot.joints()["picker"] == pytest.approx(FINAL)
    # The step's end time is the motion's end, though /clock has not caught up yet.
    assert robot.now() == pytest.approx(END)


def test_the_time_is_the_newest_stamp_the_robot_sent_when_the_clock_lags(clock):
    clock[0] = 0.0  # no /clock read yet (a run's first seconds)
    robot = _robot({"picker": FakeController(END), "catcher": FakeController(END)})
    robot._on_joints(_joint_state(7.85, MID))
    # A two-arm goal stamped from it starts 0.05 s from now, not 7.8 s in the past (refused).
    assert robot.now() == pytest.approx(7.85)
    clock[0] = 9.0  # the clock ahead of the joint states: the clock
    assert robot.now() == pytest.approx(9.0)


def test_a_refused_goal_stops_its_partner_at_once(clock):
    picker = FakeController(END, run_s=3.0)  # moves for 3 wall s unless stopped
    catcher = FakeController(END - LAG, error="catcher: OLD_HEADER_TIMESTAMP: too late")
    robot = _robot({"picker": picker, "catcher": catcher})
    start = [0.0] * 14
    end = [0.3] * 14
    both = Trajectory(
        joint_names("both"),
        (TrajectoryPoint(tuple(start), (), 0.0), TrajectoryPoint(tuple(end), (), 2.0)),
    )
    ok, err = robot.execute(both)
    assert not ok and "OLD_HEADER_TIMESTAMP" in err
    # The picker was stopped while it moved, not left to run its trajectory alone.
    assert picker.cancelled_running
    # Both goals carried one stamp, start_delay after the robot's time.
    stamps = [c.goal.trajectory.header.stamp.to_sec() for c in (picker, catcher)]
    assert stamps == pytest.approx([END - LAG + 0.05] * 2)


class _RefusingRobot:
    """A robot whose controller refuses the dwell (the arm is not where the joints said)."""

    def joints(self):
        return {"picker": MID, "catcher": (0.0,) * 7}

    def execute(self, trajectory):
        return False, "INVALID_GOAL: the first point differs from the current state by 0.189 rad"


def test_a_refused_dwell_means_a_replan_not_the_end_of_the_run():
    handlers = SegmentHandlers(_RefusingRobot(), None, None, lambda *a: None, lambda *a: None, len)
    ctx = PlanContext(plan=None, state=None, book=None, metrics=None, holding="2")
    step = Step("examine", ("2", "hexagon"), "", 2.0, piece="2")
    out = handlers.run(ctx, step, Segment("dwell", seconds=1.0))
    assert isinstance(out, Outcome)
    assert out.kind == "replan" and "INVALID_GOAL" in out.message
    assert out.holding == "2"  # the piece is still in the hand for the new plan
