"""PyBullet's link poses agree with KDL's forward kinematics of the same URDF (Debian python3-pykdl)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

PyKDL = pytest.importorskip("PyKDL")

from dual_arm_htn.sim.world import URDF_PATH, World  # noqa: E402

TOLERANCE = 1e-3  # m
N_CONFIGS = 100


def _frame(origin) -> "PyKDL.Frame":
    xyz = (
        [float(v) for v in (origin.get("xyz", "0 0 0")).split()]
        if origin is not None
        else [0, 0, 0]
    )
    rpy = (
        [float(v) for v in (origin.get("rpy", "0 0 0")).split()]
        if origin is not None
        else [0, 0, 0]
    )
    return PyKDL.Frame(PyKDL.Rotation.RPY(*rpy), PyKDL.Vector(*xyz))


def kdl_chain(urdf_text: str, tip: str) -> "PyKDL.Chain":
    """A KDL chain from the URDF's root to ``tip``: a tiny URDF -> KDL builder (kdl_parser_py is not
    packaged in Debian). Revolute joints about their axis, fixed joints as fixed segments."""
    root = ET.fromstring(urdf_text)
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    path = []
    link = tip
    while link in by_child:
        j = by_child[link]
        path.append(j)
        link = j.find("parent").get("link")
    chain = PyKDL.Chain()
    for j in reversed(path):
        f = _frame(j.find("origin"))
        if j.get("type") == "revolute":
            axis = [float(v) for v in j.find("axis").get("xyz").split()]
            kj = PyKDL.Joint(
                j.get("name"), PyKDL.Vector(0, 0, 0), PyKDL.Vector(*axis), PyKDL.Joint.RotAxis
            )
        else:
            kj = PyKDL.Joint(j.get("name"), PyKDL.Joint.Fixed)
        # KDL segments put the joint at the start; the URDF joint origin comes before the rotation.
        chain.addSegment(
            PyKDL.Segment(
                j.find("child").get("link") + "_origin", PyKDL.Joint(PyKDL.Joint.Fixed), f
            )
        )
        chain.addSegment(PyKDL.Segment(j.find("child").get("link"), kj, PyKDL.Frame()))
    return chain


@pytest.mark.parametrize("arm, tip", [("picker", "picker_tool"), ("catcher", "catcher_tool")])
def test_pybullet_link_poses_match_kdl_fk(arm, tip):
    text = URDF_PATH.read_text()
    world = World("s1_five_pieces")
    try:
        rng = np.random.default_rng(7)
        links = [f"{arm}_link_{i}" for i in range(1, 8)] + [tip]
        chains = {link: kdl_chain(text, link) for link in links}
        solvers = {link: PyKDL.ChainFkSolverPos_recursive(c) for link, c in chains.items()}
        lo = np.array([world.limits[n][0] for n in world.arm_joints[arm]])
        hi = np.array([world.limits[n][1] for n in world.arm_joints[arm]])
        worst = 0.0
        for _ in range(N_CONFIGS):
            q = rng.uniform(lo, hi)
            world.set_joint_positions(arm, q)
            for link in links:
                n = chains[link].getNrOfJoints()
                jq = PyKDL.JntArray(n)
                for i in range(n):
                    jq[i] = q[i]
                f = PyKDL.Frame()
                assert solvers[link].JntToCart(jq, f) >= 0
                t = world.link_pose(link)
                p_err = np.linalg.norm(np.array([f.p[0], f.p[1], f.p[2]]) - t[:3, 3])
                r = np.array([[f.M[i, j] for j in range(3)] for i in range(3)])
                # Orientation error as the distance of a point 1 m along each axis.
                r_err = np.abs(r - t[:3, :3]).max()
                worst = max(worst, p_err, r_err)
        assert worst < TOLERANCE, f"worst deviation {worst * 1000:.3f} mm"
    finally:
        world.close()
    assert math.isfinite(worst)
