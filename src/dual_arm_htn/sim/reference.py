"""Reference motions on a :class:`~dual_arm_htn.sim.world.World`: an IK (the WAM's one Python IK,
:mod:`dual_arm_htn.kinematics`, with the world's own collision check), grasp, show-cavity and insert
configurations and simple time-parameterised joint moves.

For the simulation's own tests, its demo and its benchmark, so that they do not depend on the motion
planner. The planner proper (OMPL, KDL, collision-free paths) is ``motion_planner``.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.profiles import trapezoidal_profile
from dual_arm_htn.sim.params import SimError
from dual_arm_htn.sim.world import World
from dual_arm_htn.transforms import matrix_to_quat, quat_to_matrix, rot_z, transform

#: Pre-grasp / post-grasp / pre-insert height above the grasp or insert pose (m), as the planner's
#: ``approach`` (config/htn.yaml).
APPROACH = 0.10
#: Seeds for the IK (joint space), tried in turn: elbow-up reaches over the table.
SEEDS = (
    None,
    [0.0, 0.8, 0.0, 1.5, 0.0, 0.8, 0.0],
    [0.0, 1.2, 0.0, 1.0, 0.0, 0.9, 0.0],
    [0.3, 0.5, 0.0, 2.0, 0.0, 0.6, 0.0],
    [-0.3, 0.5, 0.0, 2.0, 0.0, 0.6, 0.0],
)
#: Tool pointing down (world -z) with its x along world x.
DOWN = np.diag([1.0, -1.0, -1.0])


def ik(
    world: World,
    arm: str,
    position: Sequence[float],
    quaternion: Sequence[float],
    seed: Optional[Sequence[float]] = None,
    avoid_collisions: bool = False,
) -> Optional[np.ndarray]:
    """Joints putting ``arm``'s tool at a pose: :class:`~dual_arm_htn.kinematics.WamKinematics`'s
    IK from ``seed`` (default: where the arm is now), then its fallback starts. With
    ``avoid_collisions`` the first solution that puts the world's robot in no collision (the other
    arm where it is now), by the world's own check; the arm is restored afterwards. None when there
    is no such solution.
    """
    robot = world.robot
    robot.check_arm(arm)
    kin = WamKinematics(world.world_cfg)
    start = robot.joint_positions(arm) if seed is None else seed
    solutions = kin.ik_solutions(arm, transform(position, quaternion), start)
    if not avoid_collisions:
        return next(solutions, None)
    p, body = world.client, robot.id
    index = [robot.joint_index[n] for n in robot.arm_joints[arm]]
    saved = robot.joint_positions(arm)
    try:
        for q in solutions:
            for j, v in zip(index, q):
                p.resetJointState(body, j, float(v))
            if robot.in_collision() is None:
                return q
    finally:
        for j, v in zip(index, saved):
            p.resetJointState(body, j, float(v))
    return None


def solve(
    world: World, arm: str, position, rotations: Sequence[np.ndarray], seed=None
) -> Optional[np.ndarray]:
    """First collision-free IK solution over the candidate tool rotations and the seeds."""
    seeds = ([seed] if seed is not None else []) + list(SEEDS)
    for r in rotations:
        for sd in seeds:
            q = ik(world, arm, position, matrix_to_quat(r), seed=sd, avoid_collisions=True)
            if q is not None:
                return q
    return None


def grasp_rotations(world: World, piece_id: str) -> List[np.ndarray]:
    """Tool rotations of a top grasp of a lying piece: z down, x along the piece x (and its
    symmetric copies)."""
    _, quat = world.piece_pose(piece_id)
    r = quat_to_matrix(quat)
    yaw = math.atan2(r[1, 0], r[0, 0])
    sym = world.puzzle.shapes[world.pieces[piece_id].shape].symmetry
    period = math.pi / 2 if sym == 0 else 2 * math.pi / sym
    k = max(1, int(round(2 * math.pi / period)))
    return [rot_z(yaw + i * period) @ DOWN for i in range(k)]


def grasp_configs(world: World, piece_id: str) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """(pre-grasp, grasp) picker joints for a piece lying on the table, or None."""
    base, _ = world.piece_pose(piece_id)
    tcp = base + np.array([0.0, 0.0, world.puzzle.height / 2])
    for r in grasp_rotations(world, piece_id):
        q = solve(world, "picker", tcp, [r])
        if q is None:
            continue
        qp = solve(world, "picker", tcp + [0, 0, APPROACH], [r], seed=q)
        if qp is not None:
            return qp, q
    return None


def show_cavity_config(world: World, shape: str) -> Optional[np.ndarray]:
    """Catcher joints presenting ``shape``'s cavity at world.yaml show_cavity, normal up, or None."""
    cav = world.puzzle.cavities[shape]
    show = np.asarray(world.world_cfg["show_cavity"]["position"], float)
    for yaw in np.linspace(0.0, 2 * math.pi, 8, endpoint=False):
        r_sphere = rot_z(yaw) @ cav.rotation.T
        q = solve(world, "catcher", show - r_sphere @ cav.position, [r_sphere])
        if q is not None:
            return q
    return None


def insert_configs(
    world: World, shape: str, yaw_offset: float = 0.0
) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """(pre-insert, insert) picker joints for the held piece into ``shape``'s cavity as the catcher
    shows it now: tool z down, piece x along the cavity x (+ ``yaw_offset``), base at the opening.
    Assumes the piece was grasped from the table (piece frame = tool frame flipped)."""
    cav_t = world.cavity_poses()[shape]
    h = world.puzzle.height
    tcp = cav_t[:3, 3] + cav_t[:3, 2] * h / 2
    sym = world.puzzle.shapes[shape].symmetry
    period = math.pi / 2 if sym == 0 else 2 * math.pi / sym
    base_r = cav_t[:3, :3] @ rot_z(yaw_offset) @ np.diag([1.0, -1.0, -1.0])
    for i in range(max(1, int(round(2 * math.pi / period)))):
        r = base_r @ rot_z(-i * period)
        q = solve(world, "picker", tcp, [r])
        if q is None:
            continue
        qp = solve(world, "picker", tcp + cav_t[:3, 2] * APPROACH, [r], seed=q)
        if qp is not None:
            return qp, q
    return None


def joint_move(
    q0: Sequence[float], q1: Sequence[float], vmax: float = 1.0, amax: float = 1.0, dt: float = 0.05
):
    """Trajectory points ``(t, q, qd)`` of a straight joint-space move under per-joint velocity and
    acceleration limits: a trapezoidal (or triangular) profile of the path parameter, sampled every
    ``dt`` seconds, ending exactly at ``q1``."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    d = q1 - q0
    dist = float(np.max(np.abs(d)))
    if dist < 1e-9:
        return [(0.0, q0, np.zeros_like(q0)), (dt, q1, np.zeros_like(q0))]
    # Path parameter s in [0, dist] along the worst joint; other joints scale with it.
    total, samples = trapezoidal_profile(dist, vmax, amax, dt)
    pts = [(t, q0 + d * (s / dist), d * (v / dist)) for t, s, v in samples]
    pts[-1] = (total, q1, np.zeros_like(q0))
    return pts


def hold_at_close_look(world: World, piece_id: str, use_arm: bool = True) -> bool:
    """Put a piece at the close-look pose as if the picker held it there after a top grasp:
    tool z up at ``close_look.position``, the piece's base face up towards the camera.

    With ``use_arm`` the picker is moved there (reference IK, teleport) and grasps the piece; if
    IK fails, or without ``use_arm``, only the piece is teleported and made static (mass 0)
    until the next reset or :meth:`World.set_piece_pose`.

    :returns: True when the arm holds it.
    """
    piece = world.piece_set.get(piece_id)
    if piece.inserted:
        raise SimError(f"piece {piece_id} is inserted")
    pos = np.asarray(world.world_cfg["close_look"]["position"], float)
    if world.held:
        world.hand.drop()
    h = world.puzzle.height
    # Tool z up; its yaw is free, so try a few. The piece is the grasp's mirror: z down, x along
    # the tool x, centre at the TCP.
    for yaw in (0.0, math.pi / 2, -math.pi / 2, math.pi) if use_arm else ():
        c, s = math.cos(yaw), math.sin(yaw)
        tool_r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        q = ik(
            world,
            "picker",
            pos,
            matrix_to_quat(tool_r),
            seed=[0.0, -0.4, 0.0, 1.8, 0.0, -0.6, 0.0],
        )
        if q is None:
            continue
        piece_r = tool_r @ np.diag([1.0, -1.0, -1.0])
        world.robot.teleport("picker", q)
        pick = piece.pick_pose or world.piece_pose(piece_id)
        world.piece_set.place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
        world.hand.attach(piece_id)
        piece.pick_pose = pick
        return True
    piece_r = np.diag([1.0, -1.0, -1.0])
    world.piece_set.place(piece, pos - piece_r[:, 2] * h / 2, matrix_to_quat(piece_r))
    world.piece_set.make_static(piece)
    return False
