"""In-hand yaw correction (executive/inhand.py): the arithmetic, and in the simulator a piece grasped
with a known yaw error, examined at the close look, corrected with joint 7 and inserted."""

import math

import numpy as np
import pytest

from dual_arm_htn.executive import inhand
from dual_arm_htn.htn.geometry import Pose
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.close_view import close_view_yaw, wrap_period

PICKER = tuple(f"picker_joint_{i}" for i in range(1, 8))
BOTH = PICKER + tuple(f"catcher_joint_{i}" for i in range(1, 8))


def test_correction_skips_small_caps_large_and_keeps_joint_7_in_its_limits():
    sym = 6  # hexagon, period 60 deg
    small = inhand.correction(0.0, math.radians(1.0), sym)
    assert not small.applied and small.delta == 0.0
    c = inhand.correction(math.radians(5), math.radians(25 + 60), sym)  # 20 deg off, wrapped
    assert c.applied and c.delta == pytest.approx(math.radians(20))
    capped = inhand.correction(0.0, math.radians(28), sym, params=inhand.InHandParams(max_deg=10))
    assert capped.delta == pytest.approx(math.radians(10)) and "capped" in capped.note
    # Joint 7 at 2.9 rad: +20 deg would pass 3.0, so the equivalent -40 deg is taken.
    lim = inhand.correction(0.0, math.radians(20), sym, wrist=[2.9, 2.8])
    assert lim.applied and lim.delta == pytest.approx(math.radians(-40))
    assert np.all(np.abs(np.array([2.9, 2.8]) + lim.delta) <= 3.0)
    assert not inhand.correction(0.0, 0.4, 0).applied  # a circle


def test_wrist_turn_respects_the_joint_limits_and_moves_only_joint_7():
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    t = inhand.wrist_turn(PICKER, q, -0.5)
    assert t.start == pytest.approx(tuple(q)) and t.end[6] == pytest.approx(0.2)
    assert t.end[:6] == pytest.approx(tuple(q[:6]))
    v = np.array([p.velocities[6] for p in t.points])
    assert np.abs(v).max() <= 1.0 + 1e-9 and v[-1] == 0.0
    times = np.array([p.time_from_start for p in t.points])
    assert np.all(np.diff(times) > 0) and np.abs(np.diff(v) / np.diff(times)).max() <= 1.0 + 1e-6


def _traj(names, q7s):
    pts = []
    for k, v in enumerate(q7s):
        q = [0.0] * len(names)
        q[6] = v
        pts.append(TrajectoryPoint(tuple(q), tuple([0.0] * len(names)), 0.5 * k))
    return Trajectory(tuple(names), tuple(pts))


def test_correct_plan_offsets_only_the_remaining_picker_wrist_points():
    look = Pose((0.5, 0.3, 1.85), (0.0, 0.0, 0.0, 1.0))  # tool up, yaw 0
    pick = Step(
        "pick",
        ("2",),
        "picker",
        1.0,
        piece="2",
        segments=[Segment("trajectory", "picker", _traj(PICKER, [0.0, 0.1]))],
        spec={"shape": "hexagon", "piece_yaw": 0.30, "grasp_yaw": 0.30},
    )
    seg = Segment("examine", blob="2", shape="hexagon")
    exam = Step(
        "examine", ("2", "hexagon"), "", 2.0, piece="2", segments=[seg], spec={"look_pose": look}
    )
    move = Step(
        "move_j_both",
        (),
        "both",
        4.0,
        segments=[Segment("trajectory", "both", _traj(BOTH, [1.0, 1.2]))],
    )
    cat = Step(
        "move_j_one",
        (),
        "catcher",
        1.0,
        segments=[Segment("trajectory", "catcher", _traj(BOTH[7:], [0.5, 0.5]))],
    )
    plan = Plan(True, steps=[pick, exam, move, cat])
    # The view's mirrored footprint at 20 deg: the piece sits at -20 deg in the hand.
    corr, turn = inhand.correct_plan(plan, exam, seg, math.radians(20), [0.0] * 6 + [1.0], 6)
    assert corr.applied and corr.delta == pytest.approx(math.radians(-20))
    assert turn.start[6] == pytest.approx(1.0) and turn.end[6] == pytest.approx(1.0 + corr.delta)
    moved = plan.steps[2].segments[0].trajectory
    assert [p.positions[6] for p in moved.points] == pytest.approx(
        [1.0 + corr.delta, 1.2 + corr.delta]
    )
    assert all(p.positions[7:] == (0.0,) * 7 for p in moved.points)  # the catcher untouched
    assert plan.steps[3].segments[0].trajectory.points[0].positions[6] == 0.5  # catcher's joint 7
    assert plan.steps[0].segments[0].trajectory.points[1].positions[6] == 0.1  # already done
    unknown, none = inhand.correct_plan(plan, exam, seg, math.nan, [0.0] * 7, 6)
    assert not unknown.applied and none is None


def test_a_held_plan_is_corrected_by_the_view_of_a_look_that_saw_another_shape():
    """Examined as an octagram, seen as a hexagon: the re-plan inserts the hexagon with no look of
    its own, so the view's in-hand yaw corrects every picker trajectory of it."""
    look = Pose((0.5, 0.3, 1.85), (0.0, 0.0, 0.0, 1.0))
    move = Step(
        "move_j_both",
        (),
        "both",
        4.0,
        segments=[Segment("trajectory", "both", _traj(BOTH, [1.0, 1.2]))],
    )
    insert = Step(
        "insert",
        ("2", "hexagon"),
        "picker",
        3.0,
        piece="2",
        segments=[
            Segment("trajectory", "picker", _traj(PICKER, [1.2, 1.25])),
            Segment("gripper", "picker", command="open"),
        ],
    )
    plan = Plan(True, steps=[move, insert])
    corr, turn = inhand.correct_held_plan(plan, look, math.radians(20), [0.0] * 6 + [1.0], 6)
    assert corr.applied and corr.delta == pytest.approx(math.radians(-20))
    assert turn.start[6] == pytest.approx(1.0) and turn.end[6] == pytest.approx(1.0 + corr.delta)
    assert [p.positions[6] for p in plan.steps[0].segments[0].trajectory.points] == pytest.approx(
        [1.0 + corr.delta, 1.2 + corr.delta]
    )
    assert [p.positions[6] for p in plan.steps[1].segments[0].trajectory.points] == pytest.approx(
        [1.2 + corr.delta, 1.25 + corr.delta]
    )

    # The symmetry is the shape it now inserts: a view 40 deg off is -20 deg modulo a hexagon's
    # 60 deg and 5 deg modulo an octagram's 45 deg.
    def held_plan():
        return Plan(
            True,
            steps=[
                Step(
                    "insert",
                    ("2", "x"),
                    "picker",
                    3.0,
                    piece="2",
                    segments=[Segment("trajectory", "picker", _traj(PICKER, [1.2, 1.25]))],
                )
            ],
        )

    c6, _ = inhand.correct_held_plan(held_plan(), look, math.radians(40), [0.0] * 6 + [1.2], 6)
    c8, _ = inhand.correct_held_plan(held_plan(), look, math.radians(40), [0.0] * 6 + [1.2], 8)
    assert c6.applied and abs(c6.delta) == pytest.approx(math.radians(20))
    assert abs(c8.delta) < math.radians(6)
    unknown, none = inhand.correct_held_plan(plan, None, math.radians(20), [0.0] * 7, 6)
    assert not unknown.applied and none is None


# ---- in the simulator --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim():
    from dual_arm_htn.perception.perceiver import Perceiver, load_params
    from dual_arm_htn.sim.world import World

    w = World("s1_five_pieces", seed=0)
    yield w, Perceiver(load_params(), w.puzzle, w.world_cfg)
    w.close()


def _frame(w):
    from dual_arm_htn.perception.camera import Camera

    rgb, depth, K, T = w.render_camera()
    return rgb, depth, Camera(K, T, rgb.shape[1], rgb.shape[0])


def _points(traj):
    return [(p.time_from_start, p.positions, p.velocities) for p in traj.points]


def _grasp_off_examine_insert(w, perceiver, pid, off_deg, correct):
    """Grasp ``pid`` with the tool yaw ``off_deg`` away from the piece's true yaw, examine it at the
    close look, (optionally) correct, insert into its own cavity: the gripper's outcome."""
    from dual_arm_htn.sim import reference as ref
    from dual_arm_htn.transforms import quat_to_matrix

    w.reset("s1_five_pieces", 0)
    obs = perceiver.observe(*_frame(w), stamp=w.sim_time)
    base, quat = w.piece_pose(pid)
    blob = min(obs.blobs, key=lambda b: np.linalg.norm(b.position[:2] - base[:2]))
    shape = w.pieces[pid].shape
    r = quat_to_matrix(quat)
    g = math.atan2(r[1, 0], r[0, 0]) + math.radians(off_deg)
    tcp = base + np.array([0.0, 0.0, w.puzzle.height / 2])
    q = ref.solve(w, "picker", tcp, [ref.rot_z(g) @ ref.DOWN])
    qp = ref.solve(w, "picker", tcp + [0, 0, ref.APPROACH], [ref.rot_z(g) @ ref.DOWN], seed=q)
    J = w.arm_joints["picker"]

    def move(a, b, v=1.0):
        ok, err, _ = w.execute(J, ref.joint_move(a, b, vmax=v))
        assert ok, err

    move(w.joint_positions("picker"), qp)
    move(qp, q, 0.3)
    assert w.gripper("close").held == pid
    move(q, qp, 0.3)
    home = np.asarray(w.world_cfg["arms"]["picker"]["home"], float)
    move(qp, home)
    look = np.asarray(w.world_cfg["close_look"]["position"], float)
    ql = ref.solve(w, "picker", look, [ref.rot_z(0.0)], seed=[0.0, -0.4, 0.0, 1.8, 0.0, -0.6, 0.0])
    move(home, ql)
    T = w.tool_pose("picker")
    res = perceiver.examine(*_frame(w), blob.id)
    assert res.shapes[int(np.argmax(res.similarity))] == shape
    view = close_view_yaw(res, w.puzzle)
    # The planner assumed the piece aligned with the tool (it grasped it as the ceiling saw it).
    measured = inhand.measured_inhand_yaw(math.atan2(T[1, 0], T[0, 0]), view)
    corr = inhand.correction(0.0, measured, w.puzzle.shapes[shape].symmetry)
    # The close view measures the in-hand error the grasp really made (-off: tool ahead of piece).
    assert math.degrees(wrap_period(measured, math.radians(60))) == pytest.approx(-off_deg, abs=3.0)
    d = corr.delta if correct else 0.0
    if d:
        ok, err, _ = w.execute(J, _points(inhand.wrist_turn(J, w.joint_positions("picker"), d)))
        assert ok, err
    move(w.joint_positions("picker"), home)
    qc = ref.show_cavity_config(w, shape)
    ok, err, _ = w.execute(
        w.arm_joints["catcher"], ref.joint_move(w.joint_positions("catcher"), qc)
    )
    assert ok, err
    pre, qi = ref.insert_configs(w, shape)  # aligned if the piece sat as the planner assumed
    pre, qi = pre.copy(), qi.copy()
    pre[6] += d
    qi[6] += d
    move(w.joint_positions("picker"), pre)
    move(pre, qi, 0.3)
    return w.gripper("open"), corr


@pytest.mark.parametrize("pid,off_deg", [("0", 20.0), ("0", -22.0)])  # the hexagon
def test_hexagon_grasped_off_fits_only_with_the_correction(sim, pid, off_deg):
    w, perceiver = sim
    out, _ = _grasp_off_examine_insert(w, perceiver, pid, off_deg, correct=False)
    assert not out.success and "did not fit" in out.error and not out.inserted
    out, corr = _grasp_off_examine_insert(w, perceiver, pid, off_deg, correct=True)
    assert corr.applied and abs(math.degrees(corr.delta) + off_deg) < 3.0, corr
    assert out.success and out.inserted == pid and not out.mistake, out


def test_a_large_in_hand_error_of_a_shape_of_low_symmetry_is_corrected_whole():
    """The ceiling saw a trapezoid 145 deg off (one period is a whole turn for it); the close view
    measures the grasp's error: the whole of it is turned away, within joint 7's limits."""
    c = inhand.correction(0.0, math.radians(145.0), 1, wrist=[0.3, 0.2])
    assert c.applied and c.delta == pytest.approx(math.radians(145.0))
    # Where +145 deg passes 3.0 rad, the whole turn the other way (-215 deg) is taken; where both
    # would, nothing is turned, and it says so.
    other = inhand.correction(0.0, math.radians(145.0), 1, wrist=[1.0])
    assert other.applied and other.delta == pytest.approx(math.radians(-215.0))
    stuck = inhand.correction(0.0, math.radians(145.0), 1, wrist=[1.0, -1.0])
    assert not stuck.applied and "no wrist turn" in stuck.note
