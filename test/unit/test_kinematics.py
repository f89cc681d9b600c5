"""dual_arm_htn.kinematics: its FK equals the committed URDF's chain (an independent oracle: the
joints' origins and axes read from urdf/dual_arm_setup.urdf), and its IK round-trips."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dual_arm_htn.config import ARMS, CONFIG_DIR
from dual_arm_htn.kinematics import LOWER, UPPER, WamKinematics, rotation_error
from dual_arm_htn.transforms import quat_to_matrix
from dual_arm_htn.wam import joint_names

URDF = CONFIG_DIR.parent / "urdf" / "dual_arm_setup.urdf"
POSITION_TOLERANCE = 1e-3  # m: FK against the URDF
ROTATION_TOLERANCE = 1e-3  # rad
N_CONFIGS = 200


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (r, p, y) for f in (math.cos, math.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _axis_angle(axis, angle: float) -> np.ndarray:
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


class UrdfChain:
    """FK of one link of the URDF by walking its joints from the root (origin, then the rotation
    of a revolute joint about its axis), the way robot_state_publisher and KDL read the file."""

    def __init__(self, text: str):
        root = ET.fromstring(text)
        self.by_child = {j.find("child").get("link"): j for j in root.findall("joint")}

    def pose(self, link: str, q: dict) -> np.ndarray:
        chain = []
        while link in self.by_child:
            chain.append(self.by_child[link])
            link = self.by_child[link].find("parent").get("link")
        t = np.eye(4)
        for j in reversed(chain):
            o = j.find("origin")
            step = np.eye(4)
            if o is not None:
                step[:3, :3] = _rpy(*(float(v) for v in o.get("rpy", "0 0 0").split()))
                step[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
            if j.get("type") == "revolute":
                rot = np.eye(4)
                axis = [float(v) for v in j.find("axis").get("xyz").split()]
                rot[:3, :3] = _axis_angle(axis, q[j.get("name")])
                step = step @ rot
            t = t @ step
        return t


@pytest.fixture(scope="module")
def kin():
    return WamKinematics()


@pytest.mark.parametrize("arm", ARMS)
def test_fk_matches_the_urdf_for_every_link(kin, arm):
    urdf = UrdfChain(URDF.read_text())
    links = [f"{arm}_link_{i}" for i in range(1, 8)] + [f"{arm}_tool"]
    rng = np.random.default_rng(3)
    worst_p = worst_r = 0.0
    for _ in range(N_CONFIGS):
        q = rng.uniform(LOWER, UPPER)
        named = dict(zip(joint_names(arm), q))
        for link, mine in zip(links, kin.frames(arm, q)):
            ref = urdf.pose(link, named)
            worst_p = max(worst_p, float(np.linalg.norm(mine[:3, 3] - ref[:3, 3])))
            worst_r = max(worst_r, float(np.linalg.norm(rotation_error(ref[:3, :3], mine[:3, :3]))))
    assert worst_p < POSITION_TOLERANCE, f"{arm}: {worst_p * 1000:.3f} mm"
    assert worst_r < ROTATION_TOLERANCE, f"{arm}: {worst_r:.2e} rad"


@pytest.mark.parametrize("arm", ARMS)
def test_ik_round_trips_reachable_poses(kin, arm):
    """FK of random configurations, then IK from home: the solution reaches the same tool pose."""
    rng = np.random.default_rng(11)
    solved = 0
    for _ in range(40):
        q = rng.uniform(LOWER * 0.8, UPPER * 0.8)
        target = kin.fk(arm, q)
        sol = kin.ik(arm, target)
        if sol is None:
            continue
        solved += 1
        assert np.all(sol >= LOWER) and np.all(sol <= UPPER)
        got = kin.fk(arm, sol)
        assert np.linalg.norm(got[:3, 3] - target[:3, 3]) < 1e-3
        assert np.linalg.norm(rotation_error(target[:3, :3], got[:3, :3])) < 5e-3
    # Every pose came from a configuration within the limits: DLS with restarts finds most.
    assert solved >= 32, f"only {solved}/40 reachable poses solved"


def test_ik_from_a_nearby_seed_stays_near_it(kin):
    q = np.array([0.3, 0.6, -0.2, 1.4, 0.1, 0.5, 0.4])
    target = kin.fk("picker", q)
    sol = kin.ik("picker", target, seed=q + 0.02)
    assert sol is not None and np.max(np.abs(sol - q)) < 0.05


def test_out_of_reach_gives_no_solution(kin):
    far = np.eye(4)
    far[:3, 3] = (0.5, -3.0, 1.0)
    assert not kin.within_reach("picker", far)
    assert kin.ik("picker", far) is None
    assert list(kin.ik_solutions("picker", far)) == []
    with pytest.raises(ValueError, match="unknown arm"):
        kin.ik("left", far)


def test_tool_pointing_down_over_the_table_is_solved(kin):
    """A top grasp pose over the table's centre: tool z down (the planner's grasps)."""
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix((1.0, 0.0, 0.0, 0.0))
    t[:3, 3] = (0.5, 0.3, 0.80)
    sol = kin.ik("picker", t)
    assert sol is not None
    assert kin.fk("picker", sol)[2, 2] == pytest.approx(-1.0, abs=1e-3)


def test_jacobian_matches_finite_differences(kin):
    q = np.array([0.2, -0.4, 0.3, 1.2, -0.5, 0.7, 0.1])
    j = kin.jacobian(kin.frames("catcher", q))
    eps = 1e-6
    base = kin.fk("catcher", q)
    for i in range(7):
        dq = q.copy()
        dq[i] += eps
        moved = kin.fk("catcher", dq)
        assert np.allclose((moved[:3, 3] - base[:3, 3]) / eps, j[:3, i], atol=1e-4)
        w = rotation_error(moved[:3, :3], base[:3, :3]) / eps
        assert np.allclose(w, j[3:, i], atol=1e-4)
