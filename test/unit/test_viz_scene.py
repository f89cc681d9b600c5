"""The run's markers as plain data (dual_arm_htn.viz): pieces at their estimated poses in their
colours with their belief, the cavities on the sphere, the plan's tool paths, the status."""

import math

import numpy as np
import pytest
from _htn_fixtures import PUZZLE, three_pieces

from dual_arm_htn.htn import HtnConfig, Planner
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.transforms import quat_to_matrix, yaw_of_quat
from dual_arm_htn.viz import markers as mk
from dual_arm_htn.viz.cavities import CAVITY_LIFT, SPHERE_FRAME
from dual_arm_htn.viz.scene import PICKER_TOOL, RunScene

KIN = WamKinematics()


@pytest.fixture(scope="module")
def run():
    """A state, its observation as the executive passes it, and strategy F's plan for it."""
    state = three_pieces()
    blobs = [
        dict(
            id=o.id,
            colour=o.colour,
            position=o.position,
            yaw=o.yaw,
            shapes=list(PUZZLE.shapes_of(o.colour)),
            yaws=[o.yaw + 0.1 * k for k in range(len(PUZZLE.shapes_of(o.colour)))],
        )
        for o in state.objects.values()
    ]
    b = state.belief
    plan = Planner(HtnConfig.load(), LocalGeometry()).plan_next(state, "F")
    assert plan.success
    return state, dict(blobs=blobs), (list(b.rows), list(b.cols), b.S), plan


@pytest.fixture
def scene(run):
    _, obs, belief, plan = run
    s = RunScene(KIN.fk)
    s.observed(obs, belief)
    return s


def by_ns(markers, ns):
    return {m.id: m for m in markers if m.ns == ns}


def test_every_blob_is_its_most_likely_footprint_at_its_pose_in_its_colour(run, scene):
    state, obs, _, _ = run
    ms = scene.markers()
    bodies, labels = by_ns(ms, "pieces"), by_ns(ms, "piece_labels")
    assert sorted(bodies) == sorted(int(b["id"]) for b in obs["blobs"])
    for b in obs["blobs"]:
        m = bodies[int(b["id"])]
        best = str(state.belief.best(b["id"]))
        assert m.frame == "world" and m.kind == "triangles"
        assert m.position == pytest.approx(b["position"], abs=1e-12)
        assert m.rgba[:3] == pytest.approx(PUZZLE.rgb(b["colour"]))
        # The yaw of the best shape's alignment, not the blob's generic yaw.
        yaw = b["yaws"][b["shapes"].index(best)]
        assert yaw_of_quat(m.orientation) == pytest.approx(yaw, abs=1e-9)
        # The body is that shape's prism: its farthest vertex is the footprint's radius, its top
        # the piece height.
        r = np.linalg.norm(m.points[:, :2], axis=1).max()
        assert r == pytest.approx(PUZZLE.shapes[best].radius, abs=1e-9)
        assert m.points[:, 2].max() == pytest.approx(PUZZLE.height)
        assert len(m.points) % 3 == 0
        p, h = state.belief.p(b["id"], best), state.belief.entropy(b["id"])
        assert labels[int(b["id"])].text == f"{b['id']} {best}\np {p:.2f}  H {h:.2f}"


def test_a_picked_piece_rides_in_the_gripper_and_an_inserted_one_fills_its_cavity(run, scene):
    _, _, _, plan = run
    scene.planned(plan)
    blob = plan.order[0]
    shape = plan.shapes[blob]
    scene.piece(blob, "picked")
    ms = scene.markers()
    assert int(blob) not in by_ns(ms, "pieces")
    held = by_ns(ms, "held")[0]
    assert held.frame == PICKER_TOOL and held.frame_locked
    r = np.linalg.norm(held.points[:, :2], axis=1).max()
    assert r == pytest.approx(PUZZLE.shapes[shape].radius)
    scene.piece(blob, "examined")
    scene.piece(blob, "inserted")
    ms = scene.markers()
    assert not by_ns(ms, "held")
    i = list(PUZZLE.cavities).index(shape)
    colour = PUZZLE.rgb(PUZZLE.shapes[shape].colour)
    assert by_ns(ms, "cavity_fill")[i].rgba[:3] == pytest.approx(colour)
    assert by_ns(ms, "cavity_labels")[i].text == f"{shape} (in)"
    others = [m for k, m in by_ns(ms, "cavity_fill").items() if k != i]
    assert all(m.rgba[:3] != pytest.approx(colour) for m in others)


def test_a_piece_seen_on_the_table_again_empties_the_cavity_it_was_taken_to_fill(run, scene):
    _, obs, belief, plan = run
    scene.planned(plan)
    blob = plan.order[0]
    i = list(PUZZLE.cavities).index(plan.shapes[blob])
    scene.piece(blob, "picked")
    scene.piece(blob, "released")
    scene.piece(blob, "inserted")  # its spot was hidden: taken as in
    assert scene.counters["inserted"] == 1
    scene.observed(obs, belief)  # ... and the next look sees it on the table
    scene.piece(blob, "misfit")
    ms = scene.markers()
    assert by_ns(ms, "cavity_labels")[i].text == plan.shapes[blob]
    assert scene.counters["inserted"] == 0
    assert int(blob) in by_ns(ms, "pieces")
    assert by_ns(ms, "piece_labels")[int(blob)].text.endswith("misfit")


def test_examined_and_pushed_pieces_say_so(scene):
    scene.piece("1", "pushed")
    scene.piece("1", "examined")
    scene.piece("1", "examined")
    label = by_ns(scene.markers(), "piece_labels")[1].text
    assert label.splitlines()[2] == "pushed, examined"
    with pytest.raises(ValueError, match="piece event"):
        scene.piece("1", "thrown")


def test_every_cavity_is_on_the_sphere_at_its_pose(scene):
    ms = scene.markers()
    outlines, fills = by_ns(ms, "cavities"), by_ns(ms, "cavity_fill")
    assert len(outlines) == len(fills) == len(PUZZLE.cavities) == 10
    R = PUZZLE.sphere_radius
    for i, (shape, cav) in enumerate(PUZZLE.cavities.items()):
        for m, lift in ((outlines[i], 2 * CAVITY_LIFT), (fills[i], CAVITY_LIFT)):
            assert m.frame == SPHERE_FRAME and m.frame_locked
            assert m.position == pytest.approx(tuple(cav.position))
            assert quat_to_matrix(m.orientation) == pytest.approx(cav.rotation, abs=1e-9)
            # Back in the sphere frame every point is on the surface, lifted.
            pts = cav.position + m.points @ cav.rotation.T
            assert np.linalg.norm(pts, axis=1) == pytest.approx(R + lift, abs=1e-9)
        # The outline is the footprint: seen along the normal, its farthest point is the radius.
        flat = np.linalg.norm(outlines[i].points[:, :2], axis=1).max()
        assert flat == pytest.approx(PUZZLE.shapes[shape].radius, rel=0.02)
        # The fill's triangle midpoints (the chords' lowest points) stay outside the sphere.
        tri = (cav.position + fills[i].points @ cav.rotation.T).reshape(-1, 3, 3)
        assert np.linalg.norm(tri.mean(axis=1), axis=1).min() > R


def test_the_plan_draws_each_moving_arms_tool_path_from_start_to_goal(run, scene):
    _, _, _, plan = run
    scene.planned(plan)
    paths = by_ns(scene.markers(), "plan")
    drawn = 0
    for i, step in enumerate(plan.steps):
        trajs = [s.trajectory for s in step.segments if s.kind == "trajectory"]
        for k, arm in enumerate(("picker", "catcher")):
            m = paths.get(2 * i + k)
            moves = any(arm in t.joint_names[0] for t in trajs)
            assert (m is not None) == moves, (step.text(), arm)
            if m is None:
                continue
            drawn += 1
            first = [t for t in trajs if arm in t.joint_names[0]]
            start = KIN.fk(arm, first[0].start)[:3, 3]
            goal = KIN.fk(arm, first[-1].end)[:3, 3]
            assert m.points[0] == pytest.approx(start, abs=1e-9)
            assert m.points[-1] == pytest.approx(goal, abs=1e-9)
            assert m.kind == "line_strip" and m.frame == "world"
    assert drawn >= 5


def test_the_executing_step_is_highlighted_and_named_with_its_cost(run, scene):
    _, _, _, plan = run
    scene.planned(plan)
    before = scene.markers()
    scene.step_started(plan, 0, stamp=12.5)
    after = scene.markers()
    current = by_ns(after, "plan_current")
    step = plan.steps[0]
    assert list(current) == [0]  # the picker's path only
    assert current[0].stamp == 12.5
    assert current[0].points == pytest.approx(by_ns(after, "plan")[0].points)
    assert current[0].scale[0] > by_ns(after, "plan")[0].scale[0]
    status = by_ns(after, "status")[0].text.splitlines()
    assert status[0] == f"step 1/{len(plan.steps)}: {step.text()} {step.cost:.1f} s"
    assert status[1] == "inserted 0/4   re-plans 0   mistakes -"
    # What did not change is handed back as the same objects (the converter's cache relies on it).
    same = {(m.ns, m.id) for m in before} & {(m.ns, m.id) for m in after}
    for m in after:
        if m.ns in ("pieces", "cavities", "cavity_fill", "plan") and (m.ns, m.id) in same:
            assert any(m is b for b in before)
    # A failed step abandons the plan: a re-plan; the final metrics have the last word.
    scene.step_finished(plan, 0, False)
    assert by_ns(scene.markers(), "status")[0].text.endswith("re-plans 1   mistakes -")
    scene.finished({"inserted": 1, "pieces": 4, "replans": 2, "mistakes": None})
    ms = scene.markers()
    assert not by_ns(ms, "plan_current")
    assert by_ns(ms, "status")[0].text == "stopped\ninserted 1/4   re-plans 2   mistakes -"


def test_fan_triangles_cover_the_footprint():
    for shape in PUZZLE.shapes.values():
        for k in (1, 3):
            tri = mk.fan_triangles(shape.polygon, k).reshape(-1, 3, 2)
            a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
            area = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
            assert np.all(area > 0)  # counter-clockwise, none degenerate
            assert area.sum() == pytest.approx(shape.area, rel=1e-9)


def test_thin_indices_keep_the_ends():
    assert list(mk.thin_indices(5, 40)) == [0, 1, 2, 3, 4]
    idx = mk.thin_indices(1000, 40)
    assert idx[0] == 0 and idx[-1] == 999 and len(idx) <= 40
    assert math.isclose(np.diff(idx).mean(), 999 / (len(idx) - 1))


def test_the_batched_tool_positions_are_the_forward_kinematics_of_each_configuration(run):
    rng = np.random.default_rng(3)
    qs = rng.uniform(-1.5, 1.5, size=(9, 7))
    for arm in ("picker", "catcher"):
        want = np.array([KIN.fk(arm, q)[:3, 3] for q in qs])
        assert np.abs(KIN.tool_positions(arm, qs) - want).max() < 1e-12
    # The scene draws the same paths with either.
    _, obs, belief, plan = run
    one, many = RunScene(KIN.fk), RunScene(KIN.fk, tool_positions=KIN.tool_positions)
    for s in (one, many):
        s.observed(obs, belief)
        s.planned(plan)
    a, b = by_ns(one.markers(), "plan"), by_ns(many.markers(), "plan")
    assert sorted(a) == sorted(b) and a
    for i in a:
        assert np.abs(a[i].points - b[i].points).max() < 1e-12
