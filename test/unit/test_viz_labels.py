"""The piece labels stand apart in RViz's default view (dual_arm_htn.viz.labels)."""

import itertools

import pytest
import yaml

from dual_arm_htn.config import load_puzzle, share_dir
from dual_arm_htn.sim import scenarios
from dual_arm_htn.viz import labels
from dual_arm_htn.viz.scene import LABEL_HEIGHT

PUZZLE = load_puzzle()
HEIGHT = LABEL_HEIGHT
#: The longest label the scene writes for a piece on the table (id, shape, P and H), and one with a
#: mark (what happened to it).
TEXT = "9 octagram\np 0.50  H 1.00"
MARKED = TEXT + "\nexamined"


def test_the_view_is_the_rviz_configs_default_view():
    doc = yaml.safe_load((share_dir() / "config" / "dual_arm_htn.rviz").read_text())
    view = doc["Visualization Manager"]["Views"]["Current"]
    assert (view["Yaw"], view["Pitch"]) == pytest.approx((labels.VIEW_YAW, labels.VIEW_PITCH))


def test_view_plane_right_and_up():
    # Seen from the camera at yaw 0 (on +x), +y is to the right; farther (-x) and higher is up.
    right, up = labels.view_xy((0.0, 1.0, 0.0), yaw=0.0, pitch=0.5)
    assert (right, up) == pytest.approx((1.0, 0.0))
    assert labels.view_xy((-1.0, 0.0, 0.0), yaw=0.0, pitch=0.5)[1] > 0
    assert labels.view_xy((0.0, 0.0, 1.0), yaw=0.0, pitch=0.5)[1] > 0


def _boxes(tops, levels, text=TEXT):
    return [labels.text_box((x, y, z + lv), text, HEIGHT) for (x, y, z), lv in zip(tops, levels)]


def _overlaps(boxes):
    return [
        (i, j)
        for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2)
        if labels._overlap(a, b) > 0
    ]


@pytest.mark.parametrize("name", ["s1_five_pieces", "s2_ten_pieces", "s3_push_required"])
def test_labels_of_a_scenarios_pieces_do_not_cover_each_other(name):
    tops = [(p.x, p.y, 0.70 + PUZZLE.height) for p in scenarios.load(name).pieces]
    levels = labels.label_levels(tops, [TEXT] * len(tops), HEIGHT)
    assert set(levels) <= set(labels.LEVELS)
    assert _overlaps(_boxes(tops, levels)) == []


def test_marked_labels_of_the_demos_pieces_do_not_cover_each_other():
    tops = [(p.x, p.y, 0.70 + PUZZLE.height) for p in scenarios.load("s1_five_pieces").pieces]
    levels = labels.label_levels(tops, [MARKED] * len(tops), HEIGHT)
    assert _overlaps(_boxes(tops, levels, MARKED)) == []


def test_pieces_one_behind_the_other_need_two_heights():
    # Three pieces in a row along the view: at one height their labels cover each other.
    tops = [(0.40, 0.12, 0.73), (0.52, 0.13, 0.73), (0.63, 0.11, 0.73)]
    assert _overlaps(_boxes(tops, [labels.LEVELS[0]] * 3))
    levels = labels.label_levels(tops, [TEXT] * 3, HEIGHT)
    assert len(set(levels)) > 1 and _overlaps(_boxes(tops, levels)) == []


def test_a_lone_label_stands_lowest():
    assert labels.label_levels([(0.5, 0.2, 0.73)], ["0 circle"], HEIGHT) == [labels.LEVELS[0]]
