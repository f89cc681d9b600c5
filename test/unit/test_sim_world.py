"""The PyBullet world (no ROS): trajectories, collisions, gripper, insertion rule, push, camera."""

import math

import numpy as np
import pytest

from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim.scenarios import ScenarioError
from dual_arm_htn.sim.world import SimError, World
from dual_arm_htn.transforms import quat_to_matrix

ARRIVAL_TOLERANCE = 0.01  # rad
DURATION_TOLERANCE = 0.05  # relative


def test_trajectory_arrives_on_time(fresh):
    w = fresh
    q0 = w.joint_positions("picker")
    goal = q0 + np.array([0.5, 0.4, -0.3, -0.5, 0.3, 0.2, 0.5])
    pts = ref.joint_move(q0, goal)
    ok, err, dur = w.execute(w.arm_joints["picker"], pts)
    assert ok, err
    assert np.abs(w.joint_positions("picker") - goal).max() <= ARRIVAL_TOLERANCE
    assert abs(dur - pts[-1][0]) <= DURATION_TOLERANCE * pts[-1][0]
    assert math.isclose(w.sim_time, dur, rel_tol=1e-9)


def test_dual_arm_trajectory_in_any_joint_order(fresh):
    w = fresh
    names = w.arm_joints["catcher"][::-1] + w.arm_joints["picker"]
    q0 = np.concatenate([w.joint_positions("catcher")[::-1], w.joint_positions("picker")])
    goal = q0 + 0.2 * np.sign(np.random.default_rng(1).normal(size=14))
    goal = np.clip(goal, [w.limits[n][0] for n in names], [w.limits[n][1] for n in names])
    ok, err, dur = w.execute(names, ref.joint_move(q0, goal))
    assert ok, err
    cur = np.concatenate([w.joint_positions("catcher")[::-1], w.joint_positions("picker")])
    assert np.abs(cur - goal).max() <= ARRIVAL_TOLERANCE


@pytest.mark.parametrize(
    "names, q, match",
    [
        (["picker_joint_1"] * 7, [0.0] * 7, "7 joints of one arm"),
        ([f"picker_joint_{i}" for i in range(1, 7)] + ["wrist"], [0.0] * 7, "unknown joint"),
        ([f"picker_joint_{i}" for i in range(1, 8)], [0.0] * 6, "expected 7"),
        ([f"picker_joint_{i}" for i in range(1, 8)], [float("nan")] + [0.0] * 6, "finite"),
        ([f"picker_joint_{i}" for i in range(1, 8)], [3.0] + [0.0] * 6, "outside its limits"),
    ],
)
def test_bad_trajectories_are_refused(fresh, names, q, match):
    ok, err, dur = fresh.execute(names, [(1.0, q, None)])
    assert not ok and match in err and dur == 0.0
    assert fresh.sim_time == 0.0


def test_first_point_far_from_the_state_is_refused(fresh):
    w = fresh
    q = w.joint_positions("picker") + 0.2
    ok, err, _ = w.execute(w.arm_joints["picker"], [(0.0, q, None), (1.0, q, None)])
    assert not ok and "first point" in err


def test_hitting_the_table_aborts_with_the_links_named(fresh):
    w = fresh
    q0 = w.joint_positions("picker")
    # Shoulder pitch forward and the elbow straight: the arm swings down through the table top.
    goal = np.array([0.0, 1.9, 0.0, 0.0, 0.0, 0.0, 0.0])
    ok, err, dur = w.execute(w.arm_joints["picker"], ref.joint_move(q0, goal))
    assert not ok
    assert "collision" in err and "table" in err
    assert dur < ref.joint_move(q0, goal)[-1][0]


def test_unknown_scenario_is_a_clear_error(world):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        world.reset("no_such_scenario", 0)


def test_set_joint_positions_checks_input(fresh):
    with pytest.raises(SimError, match="unknown arm"):
        fresh.set_joint_positions("left", [0.0] * 7)
    with pytest.raises(SimError, match="limits"):
        fresh.set_joint_positions("picker", [0, 0, 0, 3.5, 0, 0, 0])


def _grasp(w, pid):
    pre, q = ref.grasp_configs(w, pid)
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(w.joint_positions("picker"), pre))
    assert ok, err
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(pre, q, vmax=0.3))
    assert ok, err
    res = w.gripper("close")
    assert res.success and res.held == pid
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(q, pre, vmax=0.3))
    assert ok, err
    return pre


def _show_and_insert(w, cavity_shape, yaw_offset=0.0):
    home = np.asarray(w.world_cfg["arms"]["picker"]["home"], float)
    ok, err, _ = w.execute(
        w.arm_joints["picker"], ref.joint_move(w.joint_positions("picker"), home)
    )
    assert ok, err
    qc = ref.show_cavity_config(w, cavity_shape)
    assert qc is not None
    ok, err, _ = w.execute(
        w.arm_joints["catcher"], ref.joint_move(w.joint_positions("catcher"), qc)
    )
    assert ok, err
    pre, q = ref.insert_configs(w, cavity_shape, yaw_offset)
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(w.joint_positions("picker"), pre))
    assert ok, err
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(pre, q, vmax=0.3))
    assert ok, err
    return w.gripper("open")


def test_grasp_and_insert_into_own_cavity(fresh):
    w = fresh
    pid = "0"
    shape = w.pieces[pid].shape
    _grasp(w, pid)
    lifted, _ = w.piece_pose(pid)
    assert lifted[2] > 0.78  # carried up with the gripper
    res = _show_and_insert(w, shape)
    assert res.success and res.inserted == pid and not res.mistake, res
    st = w.world_state()
    assert st["inserted"] == 1 and st["mistakes"] == 0 and st["held"] == ""
    assert [p["inserted"] for p in st["pieces"] if p["id"] == pid] == [True]


def test_wrong_cavity_is_a_mistake_and_the_piece_goes_back(fresh):
    w = fresh
    pid = "0"  # the hexagon
    start, _ = w.piece_pose(pid)
    _grasp(w, pid)
    res = _show_and_insert(w, "octagram")
    assert res.success and res.mistake and res.inserted == ""
    st = w.world_state()
    assert st["mistakes"] == 1 and st["inserted"] == 0
    back, _ = w.piece_pose(pid)
    assert np.linalg.norm(back[:2] - start[:2]) < 0.01 and abs(back[2] - start[2]) < 0.005


def test_own_cavity_misaligned_does_not_fit(fresh):
    w = fresh
    pid = "0"  # hexagon: symmetry 60 deg, so 30 deg off is the worst
    _grasp(w, pid)
    res = _show_and_insert(w, "hexagon", yaw_offset=math.radians(30))
    assert not res.success and "did not fit" in res.error and not res.mistake
    assert w.world_state()["inserted"] == 0 and w.world_state()["mistakes"] == 0


def test_release_over_the_table_puts_the_piece_down_under_the_tool(fresh):
    w = fresh
    pid = "3"
    pre = _grasp(w, pid)
    q = w.joint_positions("picker")
    w.set_joint_positions("picker", q + np.array([0.15, 0, 0, 0, 0, 0, 0]))
    tcp = w.tool_pose("picker")[:3, 3]
    res = w.gripper("open")
    assert res.success and not res.mistake and res.held == ""
    pos, quat = w.piece_pose(pid)
    assert np.linalg.norm(pos[:2] - tcp[:2]) < 0.01
    assert abs(pos[2] - w.world_cfg["table"]["top_z"]) < 0.004
    assert quat_to_matrix(quat)[2, 2] > 0.99  # upright
    del pre


def test_close_on_nothing_holds_nothing(fresh):
    res = fresh.gripper("close")
    assert res.success and res.held == "" and abs(res.duration - 0.5) < 1e-6
    bad = fresh.gripper("squeeze")
    assert not bad.success and "unknown gripper command" in bad.error


def test_slow_finger_sweep_pushes_a_piece(fresh):
    """A 5 cm sweep of a finger at mid-height pushes a lying piece 5 +/- 1.5 cm."""
    w = fresh
    pid = "4"  # the circle: no preferred orientation
    base, _ = w.piece_pose(pid)
    h = w.puzzle.height
    # The +x finger's outer face is 0.052 m from the tool axis: put the tool 6 cm on the -y side of
    # the piece with its x along world -y, so that finger leads into the piece when moving +y.
    r = ref.rot_z(-math.pi / 2) @ ref.DOWN
    radius = w.puzzle.shapes["circle"].radius
    start = base + np.array([0.0, -(0.052 + radius + 0.005), h / 2])
    qs = ref.solve(w, "picker", start + [0, 0, 0.08], [r])
    q0 = ref.solve(w, "picker", start, [r], seed=qs)
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(w.joint_positions("picker"), qs))
    assert ok, err
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(qs, q0, vmax=0.3))
    assert ok, err
    # Straight line in Cartesian space through IK waypoints, 1 cm apart, 10 cm total (5 cm contact).
    q = q0
    travel = 0.005 + 0.05
    for k in range(1, 12):
        target = start + np.array([0.0, travel * k / 11, 0.0])
        qn = ref.ik(w, "picker", target, ref.matrix_to_quat(r), seed=q)
        assert qn is not None
        ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(q, qn, vmax=0.1))
        assert ok, err
        q = qn
    w.dwell(0.5)
    moved, _ = w.piece_pose(pid)
    assert abs((moved[1] - base[1]) - 0.05) <= 0.015, moved - base
    assert abs(moved[0] - base[0]) < 0.02


def test_resting_pieces_freeze_and_thaw_when_the_hand_comes_near(fresh):
    w = fresh
    assert all(p.frozen for p in w.pieces.values())  # settled at reset
    before = {pid: w.piece_pose(pid)[0] for pid in w.pieces}
    pre, _ = ref.grasp_configs(w, "0")
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(w.joint_positions("picker"), pre))
    assert ok, err
    assert not w.pieces["0"].frozen  # the hand 10 cm above it
    home = np.asarray(w.world_cfg["arms"]["picker"]["home"], float)
    ok, err, _ = w.execute(w.arm_joints["picker"], ref.joint_move(pre, home))
    assert ok, err
    w.dwell(0.5)
    assert all(p.frozen for p in w.pieces.values())
    # Untouched pieces have not crept (a thawed piece rests asleep, as before it froze): the
    # ceiling's yaw estimate of a star can flip on a tenth of a millimetre.
    for pid, pos in before.items():
        assert np.linalg.norm(w.piece_pose(pid)[0] - pos) < 2e-5, pid
    # A teleported arm thaws what it lands next to at once.
    w.set_joint_positions("picker", pre)
    assert not w.pieces["0"].frozen


def test_dwell_advances_sim_time_only(fresh):
    q = fresh.joint_positions("picker")
    assert fresh.dwell(1.0) == pytest.approx(1.0, abs=fresh.dt)
    assert np.abs(fresh.joint_positions("picker") - q).max() < 1e-3
    with pytest.raises(SimError):
        fresh.dwell(-1.0)


def test_camera_images_and_projection(fresh):
    w = fresh
    rgb, depth, k, t = w.render_camera()
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    # Each piece's centre, projected with K and T_world_optical, shows its colour and the depth of
    # its top face.
    t_inv = np.linalg.inv(t)
    for st in w.world_state()["pieces"]:
        top = np.asarray(st["position"]) + [0, 0, w.puzzle.height]
        pc = t_inv @ np.append(top, 1.0)
        u, v = (k @ (pc[:3] / pc[2]))[:2]
        px = (
            rgb[int(round(v)) - 1 : int(round(v)) + 2, int(round(u)) - 1 : int(round(u)) + 2]
            .reshape(-1, 3)
            .mean(0)
        )
        want = np.array(w.puzzle.rgb(st["colour"])) * 255
        assert np.argmax(px) == np.argmax(want) or st["colour"] == "yellow", (st, px)
        assert abs(float(depth[int(round(v)), int(round(u))]) - pc[2]) < 0.01


def test_ceiling_view_draws_the_table_in_one_colour(fresh):
    """The pictures come from the render-only copy: with the physics' merged fixed links (several
    materials on one part), TinyRenderer drew the table top in stripes."""
    w = fresh
    rgb, _, k, t = w.render_camera(noise=False)
    t_inv = np.linalg.inv(t)
    top = float(w.world_cfg["table"]["top_z"])
    # A patch of the table top away from the s1 pieces (which lie at y > 0.05).
    uv = []
    for x in np.linspace(0.25, 0.75, 6):
        for y in np.linspace(-0.35, -0.1, 4):
            pc = t_inv @ np.array([x, y, top, 1.0])
            uv.append(np.round((k @ (pc[:3] / pc[2]))[:2]).astype(int))
    px = np.array([rgb[v, u] for u, v in uv], float)
    assert px.std(axis=0).max() < 3.0, px
    assert np.abs(px.mean(axis=0) - np.array([0.62, 0.48, 0.33]) * 255).max() < 40


def test_robot_collisions_name_the_urdf_links(fresh):
    w = fresh
    # The picker's elbow bent down through the table top: the gripper (merged into link 7 in the
    # physics) meets the table (merged into the base).
    w.set_joint_positions("picker", [0.0, 1.9, 0.0, 0.0, 0.0, 0.0, 0.0])
    hit = w.in_collision()
    assert hit and "picker_gripper_link" in hit and "table" in hit, hit
    w.set_joint_positions("picker", w.world_cfg["arms"]["picker"]["home"])
    assert w.in_collision() is None


def test_fixed_frames_ride_on_their_moving_links(fresh):
    w = fresh
    q = w.joint_positions("picker") + np.array([0.3, 0.2, -0.2, -0.3, 0.4, -0.3, 0.6])
    w.set_joint_positions("picker", q)
    t7, tool = w.link_pose("picker_link_7"), w.link_pose("picker_tool")
    # picker_tool is 12 cm along link 7's z (the URDF's picker_tool_joint), whatever the pose.
    assert np.allclose(tool[:3, :3], t7[:3, :3], atol=1e-9)
    assert np.allclose(tool[:3, 3], t7[:3, 3] + 0.12 * t7[:3, 2], atol=1e-6)
    poses = w.link_poses()
    assert set(poses) == set(w.urdf.links)
    assert np.allclose(poses["picker_tool"], tool, atol=1e-9)
    cam = poses["kinect_rgb_optical_frame"]
    assert np.allclose(cam[:3, 3], [0.5, 0.2, 2.3], atol=1e-6)  # on the ceiling, fixed


def test_camera_noise_is_seeded_and_configurable():
    a = World(
        "s1_five_pieces",
        seed=5,
        camera_noise={"pixel_sigma": 3.0, "blur_sigma": 0.0, "depth_sigma": 0.002},
    )
    b = World(
        "s1_five_pieces",
        seed=5,
        camera_noise={"pixel_sigma": 0.0, "blur_sigma": 0.0, "depth_sigma": 0.0},
    )
    try:
        ra, _, _, _ = a.render_camera()
        a.reset("s1_five_pieces", 5)
        ra2, _, _, _ = a.render_camera()
        rb, db, _, _ = b.render_camera()
        rb_clean, db_clean, _, _ = b.render_camera(noise=False)
        assert np.array_equal(ra, ra2)  # same seed, same noise
        assert np.array_equal(rb, rb_clean) and np.array_equal(db, db_clean)
        # Mean |N(0, 3)| = 3 * sqrt(2 / pi) = 2.39, where 0 and 255 do not clip it (the table).
        mid = np.all((rb > 20) & (rb < 235), axis=2)
        assert 2.1 < np.abs(ra.astype(float) - rb)[mid].mean() < 2.7
        # The same moment of a run gives the same frame, however many were rendered before it
        # (the driver renders a rest's frame only when a client may look at it).
        assert np.array_equal(a.render_camera()[0], ra2)
        a.dwell(0.1)
        ra3, da3, _, _ = a.render_camera()
        assert not np.array_equal(ra3, ra2)  # a later frame, new noise
        assert abs(float(np.std(da3 - db_clean)) - 0.002) < 0.0005
    finally:
        a.close()
        b.close()


def test_close_look_shows_the_piece_large(fresh):
    w = fresh
    rgb0, _, _, _ = w.render_camera(noise=False)

    def green(im):
        return ((im[:, :, 1] > 120) & (im[:, :, 0] < 90) & (im[:, :, 2] < 110)).sum()

    table_area = green(rgb0)
    assert ref.hold_at_close_look(w, "1")  # the octagram, green
    rgb, _, _, _ = w.render_camera(noise=False)
    # Three green pieces on the table before; now one is 0.45 m from the camera instead of 1.57 m:
    # its image is about (1.57 / 0.45)^2 = 12 times larger than it was.
    assert green(rgb) > 3 * table_area
    base, quat = w.piece_pose("1")
    assert quat_to_matrix(quat)[2, 2] < -0.99  # base face up, to the camera
    assert w.world_state()["held"] == "1"


def test_reset_restores_everything(fresh):
    w = fresh
    w.dwell(0.2)
    w.set_joint_positions("picker", np.zeros(7))
    ids = w.reset("s2_ten_pieces", 0)
    assert ids == [str(i) for i in range(10)]
    st = w.world_state()
    assert (
        st["sim_time"] == 0.0 and st["inserted"] == 0 and st["mistakes"] == 0 and st["held"] == ""
    )
    assert np.allclose(
        w.joint_positions("picker"), w.world_cfg["arms"]["picker"]["home"], atol=1e-4
    )


def test_close_look_without_the_arm_floats_until_moved(fresh):
    w = fresh
    assert not ref.hold_at_close_look(w, "3", use_arm=False)
    w.dwell(0.3)
    base, quat = w.piece_pose("3")
    assert abs(base[2] - (w.world_cfg["close_look"]["position"][2] + w.puzzle.height / 2)) < 1e-3
    w.set_piece_pose("3", [0.5, 0.25, 0.75], [0, 0, 0, 1])
    w.dwell(0.5)
    base, _ = w.piece_pose("3")
    assert (
        abs(base[2] - w.world_cfg["table"]["top_z"]) < 0.004
    )  # fell onto the table: dynamic again


def test_execute_can_be_cancelled(fresh):
    w = fresh
    q0 = w.joint_positions("picker")
    goal = q0 + np.array([0.5, 0.4, -0.3, -0.5, 0.3, 0.2, 0.5])
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] > 10

    ok, err, dur = w.execute(w.arm_joints["picker"], ref.joint_move(q0, goal), should_stop=stop)
    every = int(w.params["control"]["cancel_check_every"])  # the request is polled this often
    assert not ok and err == "cancelled" and abs(dur - 11 * every * w.dt) < 1e-6


def test_reference_ik_puts_the_simulated_tool_at_the_target(fresh):
    """The reference IK (dual_arm_htn.kinematics) checked by the simulator's own model: PyBullet's
    link poses of the URDF are the independent oracle here."""
    w = fresh
    for arm in ("picker", "catcher"):
        # 10 cm in front of and 5 cm below where the tool is at home, same orientation.
        t0 = w.tool_pose(arm)
        pos, r = t0[:3, 3] + [0.10, 0.0, -0.05], t0[:3, :3]
        q = ref.ik(w, arm, pos, ref.matrix_to_quat(r), avoid_collisions=True)
        assert q is not None, arm
        before = w.joint_positions(arm)
        w.set_joint_positions(arm, q)
        t = w.tool_pose(arm)
        assert np.linalg.norm(t[:3, 3] - pos) < 1e-3 and np.abs(t[:3, :3] - r).max() < 2e-3
        assert w.in_collision() is None
        w.set_joint_positions(arm, before)
    # Out of reach: no solution.
    assert ref.ik(w, "picker", [3.0, 0.0, 0.8], ref.matrix_to_quat(ref.DOWN)) is None
