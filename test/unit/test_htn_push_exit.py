"""The push as one motion, and where it leaves the picker: the descent turns into the stroke through
an arc that ends before the finger meets the piece and never dips below the stroke; the exit goes
back along the push and up (lifted straight up, the hand hid the pushed piece from the ceiling
camera and the arm had to move away before the camera saw it), the first exit after which the
picker hides no piece, as the camera's cover predicts, else the shortest, straight up."""

from __future__ import annotations

import numpy as np
import pytest
from _htn_fixtures import HOME, PUZZLE, WORLD, three_pieces

from dual_arm_htn.htn import HtnConfig, Planner
from dual_arm_htn.htn.cover import SPOT_RADIUS, Cover
from dual_arm_htn.htn.geometry import IkResult
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.htn.poses import PUSH_CORNER, PUSH_EXITS, PUSH_GAP, PUSH_RELEASE, Poses
from dual_arm_htn.kinematics import WamKinematics


@pytest.fixture
def poses():
    return Poses(PUZZLE, WORLD, table_approach=0.06)


def crowded():
    """Piece 2 1 cm from its neighbour: it must be pushed."""
    return three_pieces(isolation_2=0.01)


def test_the_descent_turns_into_the_stroke_before_the_finger_meets_the_piece(poses):
    state = crowded()
    stages, direction, dist = poses.push_plan(state, "2")
    path = poses.push_path(stages)
    low = np.array(stages[1].position)
    d = np.array([direction[0], direction[1], 0.0])
    pts = np.array([p.position for p in path])
    # One way from stage 0 to the exit, through the arc: no stop at the descent's end.
    assert not any(np.allclose(p, low) for p in pts)
    end = next(i for i, p in enumerate(pts) if np.allclose(p, stages[2].position))
    assert np.allclose(pts[-1], stages[3].position)
    stroke_z = low[2]
    for p in pts[:end]:
        assert p[2] >= stroke_z - 1e-9  # never below the stroke (the table)
        ahead = float((p - low) @ d)
        if p[2] > stroke_z + 1e-6:
            # Still coming down: not yet as far as the piece (PUSH_GAP ahead of the descent).
            assert ahead <= PUSH_CORNER + 1e-9 < PUSH_GAP
    # The arc deviates from the corner by a share of its radius only.
    assert min(np.linalg.norm(pts[:end] - low, axis=1)) < 0.5 * PUSH_CORNER
    assert min(np.linalg.norm(pts[:end] - low, axis=1)) > 0.2 * PUSH_CORNER
    # The exit first leaves the piece's face straight back and up, then turns.
    release = pts[end + 1] - pts[end]
    assert release[2] == pytest.approx(PUSH_RELEASE)
    assert float(release[:2] @ direction) == pytest.approx(-PUSH_RELEASE)


def test_the_exit_goes_back_along_the_push_and_up(poses):
    state = crowded()
    stages, direction, _ = poses.push_plan(state, "2")
    end, out = np.array(stages[2].position), np.array(stages[3].position)
    back = float((out - end)[:2] @ direction)
    turn, dist, rise = PUSH_EXITS[0]
    assert back == pytest.approx(-dist) and out[2] - end[2] == pytest.approx(rise)
    exits = poses.push_exits(stages[2], direction)
    assert len(exits) == len(PUSH_EXITS) + 1
    # The last is the straight lift by table_approach.
    assert np.allclose(exits[-1].position, end + [0, 0, poses.table_approach])


class FakeCover:
    """A cover that hides every piece when the picker's tool is at one of ``hiding`` (positions)."""

    def __init__(self, hiding):
        self.hiding, self.calls = [np.array(p) for p in hiding], 0
        self.kin = WamKinematics(WORLD)

    def hides(self, joints, spots, arm="picker"):
        self.calls += 1
        tool = self.kin.fk(arm, joints[arm])[:3, 3]
        return any(np.linalg.norm(tool - p) < 0.005 for p in self.hiding)


def exits(planner):
    stages, direction, _ = planner.poses.push_plan(crowded(), "2")
    return [np.array(e.position) for e in planner.poses.push_exits(stages[2], direction)]


def push_end(planner, hiding):
    planner.poses.cover = FakeCover(hiding)
    plan = planner.plan_piece(crowded(), "2", "F")
    assert plan.success, plan.error
    step = next(s for s in plan.steps if s.op == "push")
    return np.array(step.spec["items"][0][1][-1].position)


@pytest.mark.parametrize("hiding", [0, 1, 2])
def test_the_first_exit_that_hides_no_piece_is_taken(hiding):
    planner = Planner(HtnConfig.load(), LocalGeometry())
    ways = exits(planner)
    assert np.allclose(push_end(planner, ways[:hiding]), ways[hiding])


def test_when_every_exit_hides_a_piece_the_push_lifts_straight_up():
    planner = Planner(HtnConfig.load(), LocalGeometry())
    ways = exits(planner)
    lift = push_end(planner, ways)
    stages, _, _ = planner.poses.push_plan(crowded(), "2")
    assert np.allclose(lift, np.array(stages[2].position) + [0, 0, planner.poses.table_approach])
    assert np.allclose(lift, ways[-1])


def test_without_geometry_the_first_exit_is_planned():
    planner = Planner(HtnConfig.load(), LocalGeometry())
    cover = planner.poses.cover = FakeCover(exits(planner))
    plan = planner.plan_piece(crowded(), "2", "C")
    assert plan.success, plan.error
    step = next(s for s in plan.steps if s.op == "push")
    stages, _, _ = planner.poses.push_plan(crowded(), "2")
    assert np.allclose(step.spec["items"][0][1][-1].position, stages[3].position)
    assert cover.calls == 0


def test_the_cover_sees_a_hand_over_a_spot_and_not_the_folded_arm():
    cover = Cover(WORLD)
    kin = WamKinematics(WORLD)
    spot = (0.50, 0.20, WORLD["table"]["top_z"])
    assert cover.hides(HOME, [spot]) is False
    hand = Poses(PUZZLE, WORLD).pre_grasp(crowded().objects["2"], "ellipse")
    T = hand.matrix()
    T[:3, 3] = (spot[0], spot[1], spot[2] + 0.10)
    q = kin.ik("picker", T, HOME["picker"])
    assert q is not None
    assert cover.hides({"picker": q, "catcher": HOME["catcher"]}, [spot]) is True
    far = (0.50, -0.30, spot[2])
    assert cover.hides({"picker": q, "catcher": HOME["catcher"]}, [far]) is False


class CountingGeometry(LocalGeometry):
    """LocalGeometry that keeps the waypoints of every Cartesian path it is asked to plan."""

    def __init__(self):
        super().__init__(WORLD)
        self.paths = []

    def plan_cartesian(self, arm, start, waypoints, other_joints=None, check_collisions=True):
        self.paths.append([np.array(w.position) for w in waypoints])
        return super().plan_cartesian(arm, start, waypoints, other_joints, check_collisions)


@pytest.mark.parametrize("hiding", [1, 3])
def test_only_the_chosen_exits_path_is_planned(hiding):
    # Each exit is judged at its end (IK and the cover); the push's path is planned for the first
    # whose end hides no piece, not for every exit before it.
    geometry = CountingGeometry()
    planner = Planner(HtnConfig.load(), geometry)
    ways = exits(planner)
    assert np.allclose(push_end(planner, ways[:hiding]), ways[hiding])
    stages, _, _ = planner.poses.push_plan(crowded(), "2")
    stroke_end = np.array(stages[2].position)
    pushes = [p for p in geometry.paths if any(np.allclose(w, stroke_end) for w in p)]
    assert len(pushes) == 1
    assert np.allclose(pushes[0][-1], ways[hiding])


def test_an_exit_out_of_reach_is_passed_over_without_planning_its_path():
    class Unreachable(CountingGeometry):
        def __init__(self, far):
            super().__init__()
            self.far = far

        def ik(self, arm, pose, seed=None, other_joints=None, **kw):
            if np.allclose(pose.position, self.far):
                return IkResult(False, "out of reach")
            return super().ik(arm, pose, seed, other_joints, **kw)

    planner = Planner(HtnConfig.load(), LocalGeometry())
    ways = exits(planner)
    geometry = Unreachable(ways[0])
    planner = Planner(HtnConfig.load(), geometry)
    assert np.allclose(push_end(planner, []), ways[1])
    assert not any(np.allclose(p[-1], ways[0]) for p in geometry.paths)


def test_the_cover_answers_as_the_occlusion_model_does():
    # Cover remembers the spots' discs and stops at the first hidden one: the answer must be
    # Occlusion.hidden's for the arm.
    cover = Cover(WORLD)
    occ = cover._model()
    kin = WamKinematics(WORLD)
    rng = np.random.default_rng(3)
    spots = [
        (round(x, 4), round(y, 4), WORLD["table"]["top_z"])
        for x, y in rng.uniform([0.3, 0.05], [0.7, 0.4], size=(6, 2))
    ]
    answers = []
    for _ in range(12):
        x, y = rng.uniform([0.3, 0.05], [0.7, 0.4])
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = (x, y, WORLD["table"]["top_z"] + rng.uniform(0.05, 0.25))
        q = kin.ik("picker", T, HOME["picker"])
        if q is None:
            continue
        joints = {"picker": q, "catcher": HOME["catcher"]}
        expected = bool(occ.hidden(joints, spots, SPOT_RADIUS, arms=("picker",))["picker"])
        assert cover.hides(joints, spots) is expected
        answers.append(expected)
    assert True in answers and False in answers
