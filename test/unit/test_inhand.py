"""In-hand yaw correction (executive/inhand.py): the arithmetic, and in the simulator a piece grasped
with a known yaw error, examined at the close look, corrected with joint 7 and inserted."""

import math

import numpy as np
import pytest

from dual_arm_htn.executive import inhand
from dual_arm_htn.htn.geometry import Pose
from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint
from dual_arm_htn.perception.close_view import close_view_yaw, wrap_period
from dual_arm_htn.profiles import trapezoid_time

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


@pytest.mark.parametrize("delta", [0.37, 0.9214, -1.2345, 2.71])
def test_the_driver_follows_a_wrist_turn_within_the_acceleration_limit(delta):
    """Sampled every 50 ms alone, a turn whose speed-up ends between two samples is followed by the
    driver's cubic at up to 1.5 rad/s^2 (0.9214 rad); sampled at its knots too, at 1."""
    t = inhand.wrist_turn(PICKER, [0.0] * 7, delta)
    _, qd, qdd = _driver_motion(t, 6)
    assert np.abs(qd).max() <= 1.0 + 1e-6 and np.abs(qdd).max() <= 1.0 + 1e-3
    assert t.end[6] == pytest.approx(delta) and t.duration == pytest.approx(
        trapezoid_time(delta), abs=1e-9
    )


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
    plan = _held_plan(_traj(BOTH, [1.0, 1.2]))  # too short to take the turn: one of its own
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


def _grasp_off_examine_insert(w, perceiver, pid, off_deg, correct, blend=False):
    """Grasp ``pid`` with the tool yaw ``off_deg`` away from the piece's true yaw, examine it at the
    close look, (optionally) correct, insert into its own cavity: the gripper's outcome. With
    ``blend`` the correction is blended into the move home (its joint states checked by the
    referee's safety monitor: no limit passed) instead of a turn of its own."""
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
    if blend:
        from dual_arm_htn.executive import wrist_blend
        from dual_arm_htn.sim.safety import SafetyMonitor, load_limits

        line = ref.joint_move(w.joint_positions("picker"), home)
        base = Trajectory(
            tuple(J), tuple(TrajectoryPoint(tuple(q), tuple(v), t) for t, q, v in line)
        )
        p = inhand.InHandParams()
        turned, how = wrist_blend.blend_turn(
            base, 6, d, p.joint_limit, p.max_velocity, p.max_acceleration
        )
        assert turned is not None, how
        monitor = SafetyMonitor(load_limits())
        ok, err, took = w.execute(
            J,
            _points(turned),
            on_tick=lambda t: monitor.sample(
                t, J, w.joint_positions("picker"), w.joint_velocities("picker")
            ),
        )
        assert ok, err
        assert took == pytest.approx(base.duration, abs=0.02)  # no time of its own
        assert monitor.counts() == (0, 0), monitor.details
        assert w.joint_positions("picker")[6] == pytest.approx(home[6] + d, abs=2e-3)
    else:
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


def test_a_correction_blended_into_the_move_home_fits_within_the_limits(sim):
    w, perceiver = sim
    out, corr = _grasp_off_examine_insert(w, perceiver, "0", 20.0, correct=True, blend=True)
    assert corr.applied and out.success and out.inserted == "0" and not out.mistake, out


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


# ---- the turn folded into the next picker motion -------------------------------------------------


def _line(q0, q1, dt=0.05):
    """A straight joint line of both arms timed as the motion planner times one (every joint scaled
    to the slowest's rest-to-rest trapezoid; its knots fall on the 0.05 s points here)."""
    from dual_arm_htn.profiles import time_path

    pts = tuple(
        TrajectoryPoint(tuple(map(float, q)), tuple(map(float, v)), float(t))
        for t, q, v in time_path([q0, q1], 1.0, 1.0, dt)
    )
    return Trajectory(BOTH, pts)


def _driver_motion(traj, column):
    """What the driver makes of ``column``: its reference sampled every ms (sim/trajectory.py, the
    cubic Hermite through the points), with accelerations by differences: an oracle apart from
    wrist_blend's own bounds."""
    from dual_arm_htn.sim.trajectory import sample_reference

    times = np.array([p.time_from_start for p in traj.points])
    qs = [np.array(p.positions) for p in traj.points]
    vs = [np.array(p.velocities) for p in traj.points]
    dt = 1e-3
    q, qd = sample_reference(times, qs, vs, dt)
    return q[:, column], qd[:, column], np.diff(qd[:, column]) / dt


def _held_plan(move):
    """A plan that moves both arms with ``move``, then inserts the held piece 2 as a hexagon."""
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
    return Plan(
        True,
        steps=[
            Step(
                "move_j_both",
                (),
                "both",
                move.duration,
                segments=[Segment("trajectory", "both", move)],
            ),
            insert,
        ],
    )


LOOK = Pose((0.5, 0.3, 1.85), (0.0, 0.0, 0.0, 1.0))  # tool up, yaw 0


def test_the_turn_is_blended_into_the_next_picker_motion_within_the_limits():
    """Seen 28 deg off at the close look: no turn of its own; the next motion's joint 7 runs from
    its start to its end turned by the correction (positions and velocities, times unchanged), the
    driver's interpolation of it within 1 rad/s and 1 rad/s^2, the later motions turned whole."""
    q0 = [0.0, 0.3, 0.0, 1.5, 0.0, 0.2, 0.5] + [0.1] * 7
    q1 = [2.0, 0.5, 0.2, 1.2, 0.1, 0.4, 0.8] + [0.4] * 7
    move = _line(q0, q1)
    plan = _held_plan(move)
    corr, turn = inhand.correct_held_plan(plan, LOOK, math.radians(-28.0), q0[:7], 6)
    assert corr.applied and corr.delta == pytest.approx(math.radians(28.0))
    assert turn is None and "blended" in corr.note and "move_j_both" in corr.note
    got = plan.steps[0].segments[0].trajectory
    assert [p.time_from_start for p in got.points] == [p.time_from_start for p in move.points]
    assert got.start == pytest.approx(tuple(q0))  # starts where the arm is
    assert got.end[6] == pytest.approx(q1[6] + corr.delta) and got.points[-1].velocities[6] == 0.0
    others = [k for k in range(14) if k != 6]
    for a, b in zip(got.points, move.points):
        assert [a.positions[k] for k in others] == [b.positions[k] for k in others]
        assert [a.velocities[k] for k in others] == [b.velocities[k] for k in others]
        # Every point turned by a share of the correction, none beyond it.
        assert -1e-9 <= (a.positions[6] - b.positions[6]) / corr.delta <= 1.0 + 1e-9
    q, qd, qdd = _driver_motion(got, 6)
    assert np.abs(qd).max() <= 1.0 + 1e-6 and np.abs(qdd).max() <= 1.0 + 1e-3
    assert q[-1] == pytest.approx(q1[6] + corr.delta)
    insert = plan.steps[1].segments[0].trajectory
    assert [p.positions[6] for p in insert.points] == pytest.approx(
        [1.2 + corr.delta, 1.25 + corr.delta]
    )


def test_a_turn_that_would_pass_a_limit_is_run_on_its_own():
    """Joint 7 itself is the motion's slowest joint (at 1 rad/s and 1 rad/s^2): a turn with its
    motion would pass the limits. A piece of symmetry 1 (a trapezoid's: no other turn aligns it)
    is turned on its own first and the motion turned whole; a hexagon is turned the other way
    round (-32 deg for +28 deg, the same to it), against the motion, within it; a turn against
    the motion is blended as it is."""
    q0 = [0.0, 0.3, 0.0, 1.5, 0.0, 0.2, -1.0] + [0.1] * 7
    q1 = [0.5, 0.5, 0.2, 1.2, 0.1, 0.4, 1.0] + [0.4] * 7
    move = _line(q0, q1)
    with_it = _held_plan(move)
    corr, turn = inhand.correct_held_plan(with_it, LOOK, math.radians(-28.0), q0[:7], 1)
    assert corr.delta == pytest.approx(math.radians(28.0))
    assert turn is not None and "on its own" in corr.note
    assert "rad/s" in corr.note  # which limit it would pass
    assert turn.start[6] == pytest.approx(q0[6]) and turn.end[6] == pytest.approx(
        q0[6] + corr.delta
    )
    got = with_it.steps[0].segments[0].trajectory
    assert [p.positions[6] for p in got.points] == pytest.approx(
        [p.positions[6] + corr.delta for p in move.points]
    )
    hexagon = _held_plan(move)
    corr, turn = inhand.correct_held_plan(hexagon, LOOK, math.radians(-28.0), q0[:7], 6)
    assert corr.delta == pytest.approx(math.radians(-32.0)) and turn is None
    assert "as -32.0 deg" in corr.note and "blended" in corr.note
    _, qd, qdd = _driver_motion(hexagon.steps[0].segments[0].trajectory, 6)
    assert np.abs(qd).max() <= 1.0 + 1e-6 and np.abs(qdd).max() <= 1.0 + 1e-3
    assert hexagon.steps[0].segments[0].trajectory.end[6] == pytest.approx(q1[6] + corr.delta)
    assert hexagon.steps[1].segments[0].trajectory.start[6] == pytest.approx(1.2 + corr.delta)
    against = _held_plan(move)
    corr, turn = inhand.correct_held_plan(against, LOOK, math.radians(28.0), q0[:7], 6)
    assert corr.delta == pytest.approx(math.radians(-28.0)) and turn is None
    _, qd, qdd = _driver_motion(against.steps[0].segments[0].trajectory, 6)
    assert np.abs(qd).max() <= 1.0 + 1e-6 and np.abs(qdd).max() <= 1.0 + 1e-3


def test_a_turn_blended_where_the_motion_leaves_joint_7_room():
    """A staggered move: joint 7 makes its own fastest move (0.25 rad in 1 s, at 1 rad/s^2) at the
    start of a 4 s motion and then holds. Every whole-motion ramp adds to that acceleration; a
    smoothstep over its slow-down and after it (where the turn's acceleration opposes joint 7's)
    takes the turn."""
    from dual_arm_htn.executive import wrist_blend

    q0 = [0.0, 0.3, 0.0, 1.5, 0.0, 0.2, 0.0] + [0.1] * 7
    q1 = [3.0, 0.5, 0.2, 1.2, 0.1, 0.4, 0.0] + [0.4] * 7
    pts = []
    for p in _line(q0, q1).points:
        t = p.time_from_start
        q7, v7 = (
            (0.5 * t * t, t)
            if t <= 0.5
            else ((0.25 - 0.5 * (1 - t) ** 2, 1 - t) if t < 1 else (0.25, 0.0))
        )
        q, v = list(p.positions), list(p.velocities)
        q[6], v[6] = q7, v7
        pts.append(TrajectoryPoint(tuple(q), tuple(v), t))
    move = Trajectory(BOTH, tuple(pts))
    _, _, base_acc = _driver_motion(move, 6)
    assert np.abs(base_acc).max() == pytest.approx(1.0, abs=1e-3)  # at its limit
    turned, how = wrist_blend.blend_turn(move, 6, 0.3, 3.0, 1.0, 1.0)
    assert turned is not None and "smoothstep 0.80-4.00 s" in how, how
    _, qd, qdd = _driver_motion(turned, 6)
    assert np.abs(qd).max() <= 1.0 + 1e-6 and np.abs(qdd).max() <= 1.0 + 1e-3
    assert turned.end[6] == pytest.approx(0.25 + 0.3)
    # Untouched before the window: the turn waits for joint 7's own move to end.
    assert [p.positions[6] for p in turned.points[:17]] == [p.positions[6] for p in pts[:17]]


def test_a_blend_that_would_pass_joint_7s_position_limit_is_refused():
    from dual_arm_htn.executive import wrist_blend

    q0 = [0.0, 0.3, 0.0, 1.5, 0.0, 0.2, 2.6] + [0.1] * 7
    q1 = [2.0, 0.5, 0.2, 1.2, 0.1, 0.4, 2.7] + [0.4] * 7
    move = _line(q0, q1)
    ok, _ = wrist_blend.blend_turn(move, 6, 0.2, 3.0, 1.0, 1.0)
    assert ok is not None
    none, why = wrist_blend.blend_turn(move, 6, 0.4, 3.0, 1.0, 1.0)
    assert none is None and "3.1" in why and "rad" in why


def test_a_symbolic_or_non_picker_step_next_gets_the_turn_of_its_own():
    q0 = [0.0, 0.3, 0.0, 1.5, 0.0, 0.2, 0.5] + [0.1] * 7
    move = _line(q0, [2.0, 0.5, 0.2, 1.2, 0.1, 0.4, 0.8] + [0.4] * 7)
    plan = _held_plan(move)
    plan.steps.insert(0, Step("move_j_one", (), "catcher", 1.0, symbolic=True))
    corr, turn = inhand.correct_held_plan(plan, LOOK, math.radians(-28.0), q0[:7], 6)
    assert corr.applied and turn is not None and "no picker motion next" in corr.note


def test_hermite_bounds_agree_with_a_dense_sampling():
    from dual_arm_htn.executive.wrist_blend import hermite_bounds

    rng = np.random.default_rng(3)
    for _ in range(20):
        t = np.cumsum(rng.uniform(0.05, 0.5, 6))
        t -= t[0]
        q, v = rng.normal(0, 1, 6), rng.normal(0, 1, 6)
        b = hermite_bounds(t, q, v)
        qs, vs, acc = [], [], []
        for i in range(5):
            h = t[i + 1] - t[i]
            s = np.linspace(0.0, 1.0, 2001)
            h00, h10, h01, h11 = (
                2 * s**3 - 3 * s**2 + 1,
                s**3 - 2 * s**2 + s,
                -2 * s**3 + 3 * s**2,
                s**3 - s**2,
            )
            x = h00 * q[i] + h10 * h * v[i] + h01 * q[i + 1] + h11 * h * v[i + 1]
            qs.append(x)
            vs.append(np.gradient(x, s * h))
            acc.append(np.gradient(vs[-1], s * h))
        qs, vs = np.concatenate(qs), np.concatenate(vs)
        assert b.lowest == pytest.approx(qs.min(), abs=1e-6)
        assert b.highest == pytest.approx(qs.max(), abs=1e-6)
        assert b.speed == pytest.approx(np.abs(vs).max(), rel=1e-3)
        assert b.acceleration == pytest.approx(max(np.abs(a[2:-2]).max() for a in acc), rel=1e-2)
