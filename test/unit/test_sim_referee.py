"""The referee's record and pictures (no ROS)."""

import json

import cv2

from dual_arm_htn.sim import referee
from dual_arm_htn.sim import trajectory as tr

RUN = {"scenario": "s1_five_pieces", "strategy": "F", "seed": 0, "inserted": 2, "pieces": 5}


def test_the_simulators_mistakes_go_into_the_executives_record():
    executive = {
        "scenario": "s1_five_pieces",
        "strategy": "F",
        "seed": 0,
        "plan_s": 1.5,
        "exec_s": 90.0,
        "total_s": 91.5,
        "replans": 1,
        "mistakes": None,
        "inserted": 5,
        "pieces": 5,
        "completed": True,
        "error": "",
        "wall_s": 10.0,
    }
    out = referee.final_record(executive, 2, RUN, died=False)
    assert out["mistakes"] == 2
    assert out == {**executive, "mistakes": 2}  # the rest as the executive wrote it
    assert list(out) == list(referee.KEYS)


def test_a_dead_executive_leaves_a_record_that_says_so():
    out = referee.final_record(None, 1, RUN, died=True)
    assert out["completed"] is False and out["error"] == referee.EXECUTIVE_DIED
    assert (out["scenario"], out["strategy"], out["inserted"], out["pieces"]) == (
        "s1_five_pieces",
        "F",
        2,
        5,
    )
    assert out["mistakes"] == 1 and out["plan_s"] is None
    # What it had written before it died stays, but not its claim to have completed.
    partial = {"plan_s": 3.0, "completed": True, "error": ""}
    out = referee.final_record(partial, 0, RUN, died=True)
    assert (
        out["plan_s"] == 3.0
        and out["completed"] is False
        and out["error"] == referee.EXECUTIVE_DIED
    )


def test_an_older_record_without_completed_is_judged_by_its_counts():
    assert referee.final_record({"inserted": 5, "pieces": 5}, 0, RUN, False)["completed"] is True
    assert referee.final_record({"inserted": 4, "pieces": 5}, 0, RUN, False)["completed"] is False


def test_the_record_is_replaced_atomically(tmp_path):
    path = tmp_path / "metrics.json"
    path.write_text('{"old": true}\n')
    referee.write_json_atomic(path, {"mistakes": 0})
    assert json.loads(path.read_text()) == {"mistakes": 0}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]  # no temporary file left
    assert referee.read_metrics(tmp_path / "missing.json") is None
    (tmp_path / "bad.json").write_text("[1, 2")
    assert referee.read_metrics(tmp_path / "bad.json") is None


def test_the_pictures_are_of_the_world_itself(world, tmp_path):
    ref = referee.RunReferee(world, tmp_path, RUN)
    a = cv2.imread(str(ref.draw("scene_before.png")))
    for pid in world.pieces:  # every piece away, as if inserted
        world.set_piece_pose(pid, [0.0, 0.0, -5.0], [0, 0, 0, 1])
    b = cv2.imread(str(ref.draw("scene_after.png")))
    world.reset("s1_five_pieces", 0)
    assert a.shape == b.shape == (720, 960, 3)

    # The pieces' colours are in the first picture and gone from the second.
    def green(im):  # BGR: the green pieces' pixels
        return ((im[:, :, 1] > 120) & (im[:, :, 2] < 90) & (im[:, :, 0] < 110)).sum()

    assert green(a) > 50 and green(b) < green(a) / 5


def test_a_stale_end_picture_goes_when_a_run_starts(world, tmp_path):
    (tmp_path / "scene_after.png").write_bytes(b"an earlier run's")
    referee.RunReferee(world, tmp_path, RUN)
    assert not (tmp_path / "scene_after.png").exists()


def test_the_record_of_a_run_has_the_worlds_mistakes_and_the_safety_verdict(world, tmp_path):
    world.reset("s1_five_pieces", 0)
    ref = referee.RunReferee(
        world, tmp_path, {"scenario": "s1_five_pieces", "strategy": "F", "seed": 0}
    )
    names, q, qd, _ = world.joint_state()
    for k in range(20):
        world.tick()
        ref.sample(0.1 * (k + 1), names, q, qd)
    ref.motion_ended(
        tr.Outcome("picker", tr.PATH_TOLERANCE, "collision between picker_link_5 and table", 1.0)
    )
    ref.motion_ended(tr.Outcome("catcher", tr.GOAL_TOLERANCE, "did not arrive", 1.0))
    world.hand.mistakes = 1  # a release at another shape's cavity
    mine = {"exec_s": 30.0, "mistakes": None, "completed": True, "error": ""}
    rec = ref.finish(mine, died=False)
    world.reset("s1_five_pieces", 0)
    assert rec == json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "scene_after.png").exists()
    assert (rec["mistakes"], rec["exec_s"], rec["pieces"], rec["inserted"]) == (1, 30.0, 5, 0)
    s = rec["safety"]
    assert (s["samples"], s["collisions"], s["limit_violations"]) == (20, 1, 0)
    assert s["forbidden_mistakes"] == 1 and not s["ok"] and s["contacts_checked"]
    # Once written, the record is done: later joint states are not checked.
    ref.sample(10.0, names, q, qd)
    assert ref.monitor.samples == 20


def test_a_dead_executive_makes_a_record_that_says_so(world, tmp_path):
    world.reset("s1_five_pieces", 0)
    ref = referee.RunReferee(
        world, tmp_path, {"scenario": "s1_five_pieces", "strategy": "D", "seed": 3}
    )
    rec = ref.finish(None, died=True)
    assert (rec["completed"], rec["error"], rec["mistakes"]) == (False, referee.EXECUTIVE_DIED, 0)
    assert (rec["strategy"], rec["seed"], rec["pieces"]) == ("D", 3, 5)
    assert not rec["safety"]["ok"]  # no joint state was heard: nothing was checked
