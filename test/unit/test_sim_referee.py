"""The referee's record and pictures (no ROS)."""

import json

import cv2
import numpy as np
import pytest

from dual_arm_htn.sim import referee
from dual_arm_htn.sim.world import World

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


@pytest.fixture(scope="module")
def world():
    w = World("s1_five_pieces", seed=0)
    yield w
    w.close()


def test_the_scene_picture_shows_the_state_it_is_given(world, tmp_path):
    home = {a: world.world_cfg["arms"][a]["home"] for a in ("picker", "catcher")}
    st = world.world_state()["pieces"]
    before = [(p["id"], p["position"], p["quaternion"], False) for p in st]
    after = [(pid, pos, quat, True) for pid, pos, quat, _ in before]  # every piece inserted
    a = cv2.imread(str(referee.draw_scene(world, home, before, tmp_path / "before.png")))
    world.reset("s1_five_pieces", 0)
    b = cv2.imread(str(referee.draw_scene(world, home, after, tmp_path / "after.png")))
    assert a.shape == b.shape == (720, 960, 3)

    # The pieces' colours are in the first picture and gone from the second.
    def green(im):  # BGR: the green pieces' pixels
        return ((im[:, :, 1] > 120) & (im[:, :, 2] < 90) & (im[:, :, 0] < 110)).sum()

    assert green(a) > 50 and green(b) < green(a) / 5
    assert np.abs(a.astype(int) - b.astype(int)).max() > 0
