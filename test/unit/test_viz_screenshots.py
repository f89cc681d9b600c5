"""make demo-rviz's moments, recognised from what the run publishes (dual_arm_htn.ros.screenshots)."""

from visualization_msgs.msg import Marker, MarkerArray

from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.screenshots import moment_of_markers, moment_of_progress


def array(*markers):
    return MarkerArray(markers=[Marker(ns=ns, id=i, text=text) for ns, i, text in markers])


def test_each_moment_comes_from_what_the_run_publishes_once():
    cavities = array(("cavities", 0, ""), ("status", 0, "observing\ninserted 0/5"))
    observed = array(("pieces", 3, ""), ("status", 0, "planning\ninserted 0/5"))
    one_arm = array(
        ("plan_current", 0, ""), ("status", 0, "step 1/7: move_j_one(picker, pre-grasp 3) 4.0 s")
    )
    both = array(
        ("plan_current", 0, ""),
        ("plan_current", 1, ""),
        ("status", 0, "step 2/7: move_j_both(pre-grasp 3, show-cavity square) 5.1 s\ninserted 0/5"),
    )
    assert moment_of_markers(cavities, []) is None
    assert moment_of_markers(observed, []) == "first_observation"
    assert moment_of_markers(observed, ["first_observation"]) is None
    taken = ["first_observation"]
    assert moment_of_markers(one_arm, taken) is None
    assert moment_of_markers(both, taken) == "dual_arm_move"
    assert moment_of_markers(both, taken + ["dual_arm_move"]) is None


def test_a_close_look_and_the_end_come_from_the_progress():
    assert moment_of_progress(Progress(phase="execute"), []) is None
    assert moment_of_progress(Progress(phase="examine"), []) == "close_examination"
    failed = Progress(
        phase="replan", message="examined 2: not a octagram (close view says hexagon)"
    )
    assert moment_of_progress(failed, []) == "close_examination"
    assert moment_of_progress(Progress(phase="replan", message="wam_driver: ..."), []) is None
    assert moment_of_progress(Progress(phase="examine"), ["close_examination"]) is None
    assert moment_of_progress(Progress(phase="finished"), []) == "end"
    assert moment_of_progress(Progress(phase="stopped"), []) == "end"
    assert moment_of_progress(Progress(phase="stopped"), ["end"]) is None
