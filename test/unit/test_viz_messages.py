"""The markers as visualization_msgs (dual_arm_htn.ros.markers), without a master: types, frames,
poses, the DELETEALL first, the bytes on the wire as genpy writes them, reuse of unchanged markers
and sections, and one picture for a step's events."""

import numpy as np
import pytest
from _htn_fixtures import three_pieces
from visualization_msgs.msg import Marker as MarkerMsg
from visualization_msgs.msg import MarkerArray

from dual_arm_htn.htn import HtnConfig, Planner
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.ros.markers import (
    HOLD,
    MarkerConverter,
    MarkerPublisher,
    marker_msg,
    marker_wire,
    wire_bytes,
)
from dual_arm_htn.viz.markers import Marker
from dual_arm_htn.viz.scene import RunScene


def test_a_marker_keeps_its_frame_pose_colour_points_and_text():
    m = Marker(
        "cavities",
        3,
        "line_strip",
        frame="catcher_tool",
        position=(0.1, 0.2, 0.3),
        orientation=(0.0, 0.0, 0.6, 0.8),
        scale=(0.003, 0.0, 0.0),
        rgba=(0.1, 0.2, 0.3, 0.4),
        points=np.array([[0.0, 0.0, 0.0], [0.01, 0.02, 0.03]]),
        frame_locked=True,
        stamp=4.25,
    )
    msg = marker_msg(m)
    assert msg.type == MarkerMsg.LINE_STRIP and msg.action == MarkerMsg.ADD
    assert (msg.ns, msg.id, msg.header.frame_id, msg.frame_locked) == (
        "cavities",
        3,
        "catcher_tool",
        True,
    )
    assert msg.header.stamp.to_sec() == 4.25
    assert (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) == (0.1, 0.2, 0.3)
    assert (msg.pose.orientation.z, msg.pose.orientation.w) == (0.6, 0.8)
    assert (msg.color.r, msg.color.a) == pytest.approx((0.1, 0.4))
    assert [(p.x, p.y, p.z) for p in msg.points] == [(0, 0, 0), (0.01, 0.02, 0.03)]
    assert msg.text == "" and msg.scale.x == 0.003
    assert marker_msg(Marker("status", 0, "text")).header.stamp.to_sec() == 0.0  # latest TF


def test_unknown_kinds_and_texts_on_shapes_are_refused():
    with pytest.raises(ValueError, match="marker kind"):
        Marker("x", 0, "teapot")
    with pytest.raises(ValueError, match="only a text marker"):
        Marker("x", 0, "line_strip", text="ignored by RViz")


def test_the_array_starts_with_deleteall_and_reuses_unchanged_messages():
    scene = RunScene(WamKinematics().fk)
    blobs = [dict(id="7", colour="green", position=(0.5, 0.1, 0.7), yaw=0.3)]
    scene.observed(dict(blobs=blobs), (["7"], ["hexagon"], np.array([[1.0]])))
    convert = MarkerConverter()
    first = convert(scene.sections())
    assert first.markers[0].action == MarkerMsg.DELETEALL
    kinds = {(m.ns, m.type) for m in first.markers[1:]}
    assert ("pieces", MarkerMsg.TRIANGLE_LIST) in kinds
    assert ("cavity_labels", MarkerMsg.TEXT_VIEW_FACING) in kinds
    assert len({(m.ns, m.id) for m in first.markers[1:]}) == len(first.markers) - 1
    scene.piece("7", "examined")
    second = convert(scene.sections())
    old = {(m.ns, m.id): m for m in first.markers[1:]}
    new = {(m.ns, m.id): m for m in second.markers[1:]}
    assert new[("cavity_fill", 0)] is old[("cavity_fill", 0)]
    assert new[("piece_labels", 7)] is not old[("piece_labels", 7)]
    assert new[("piece_labels", 7)].text.endswith("\nexamined")
    # A rebuilt piece body shares the converted points of its shape's mesh.
    assert new[("pieces", 7)].points is old[("pieces", 7)].points


def test_the_array_goes_on_the_wire_as_a_plain_marker_array_of_its_markers():
    scene = RunScene(WamKinematics().fk)
    blobs = [dict(id="7", colour="green", position=(0.5, 0.1, 0.7), yaw=0.3)]
    scene.observed(dict(blobs=blobs), (["7"], ["hexagon"], np.array([[1.0]])))
    convert = MarkerConverter()
    convert(scene.sections())
    scene.piece("7", "examined")  # the second array: most markers' bytes from the cache
    arr = convert(scene.sections())
    plain = MarkerArray(markers=list(arr.markers))
    assert wire_bytes(arr) == wire_bytes(plain)
    back = MarkerArray().deserialize(wire_bytes(arr))
    assert [(m.ns, m.id, m.text, len(m.points)) for m in back.markers] == [
        (m.ns, m.id, m.text, len(m.points)) for m in arr.markers
    ]


def _whole_scene():
    """A scene with every kind of marker: pieces, a held piece, a filled cavity, a plan with its
    tool paths, the step being executed, the status."""
    state = three_pieces()
    blobs = [
        dict(id=o.id, colour=o.colour, position=o.position, yaw=o.yaw)
        for o in state.objects.values()
    ]
    b = state.belief
    plan = Planner(HtnConfig.load(), LocalGeometry()).plan_next(state, "F")
    assert plan.success
    scene = RunScene(WamKinematics().fk)
    scene.observed(dict(blobs=blobs, stamp=12.345678901), (list(b.rows), list(b.cols), b.S))
    scene.planned(plan)
    scene.step_started(plan, 1, 17.25)
    scene.piece(plan.order[0], "picked")
    scene.piece(blobs[1]["id"], "inserted")
    return scene, plan


def test_each_marker_goes_on_the_wire_as_genpy_would_write_its_message():
    scene, _ = _whole_scene()
    markers = scene.markers()
    kinds = {m.kind for m in markers}
    assert {"triangles", "line_strip", "text"} <= kinds
    assert any(m.frame_locked for m in markers) and any(m.stamp > 0 for m in markers)
    for m in markers + [Marker("status", 0, "text", text="é 2/3 · ok", stamp=1e-9)]:
        assert marker_wire(m) == wire_bytes(marker_msg(m)), (m.ns, m.id)
    arr = MarkerConverter()(scene.sections())
    assert wire_bytes(arr) == wire_bytes(MarkerArray(markers=list(arr.markers)))


def test_a_section_that_did_not_change_is_not_converted_again():
    scene, plan = _whole_scene()
    convert = MarkerConverter()
    first = convert(scene.sections())
    scene.step_started(plan, 2, 20.0)  # only the highlighted step and the status change
    second = convert(scene.sections())
    old = {(m.ns, m.id): m for m in first.markers}
    new = {(m.ns, m.id): m for m in second.markers}
    assert old.keys() == new.keys()
    changed = {k[0] for k in new if new[k] is not old[k]}
    assert changed == {"plan_current", "status"}


def test_a_steps_events_make_one_picture():
    scene, plan = _whole_scene()
    arrays = []
    pub = MarkerPublisher(fk=WamKinematics().fk, now=lambda: 5.0, publish=arrays.append)
    try:
        assert pub.flush(5.0)
        pub.planned(plan)
        pub.step_started(plan, 0)
        assert pub.flush(5.0)
        n = len(arrays)
        # A piece event and the step's end wait for the next step's start: one picture.
        pub.piece(plan.order[0], "picked")
        pub.step_finished(plan, 0, True)
        pub.step_started(plan, 1)
        assert pub.flush(5.0)
        assert len(arrays) == n + 1
        status = [m.text for m in arrays[-1].markers if m.ns == "status"]
        assert status[0].startswith(f"step 2/{len(plan.steps)}")
        # Alone, a piece event still shows (at most HOLD late).
        pub.piece(plan.order[0], "released")
        assert pub.flush(5.0 + HOLD)
        assert len(arrays) == n + 2
        assert not [m for m in arrays[-1].markers if m.ns == "held"]
    finally:
        pub.close()
