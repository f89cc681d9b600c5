"""The URDF tree: fixed frames on the parts that carry them, primitives, which link a point is on."""

import math

import numpy as np
import pytest

from dual_arm_htn.sim.urdf_tree import Primitive, UrdfTree, rpy_matrix
from dual_arm_htn.sim.world import URDF_PATH

TWO_LINKS = """<robot name="t">
  <link name="world"/>
  <link name="arm"><collision><origin xyz="0 0 0.5"/><geometry><cylinder radius="0.1" length="1"/></geometry></collision></link>
  <link name="hand"><collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="arm"/><axis xyz="0 0 1"/></joint>
  <joint name="h" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 1" rpy="0 0 1.5707963267948966"/></joint>
  <joint name="t" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>"""


def test_rpy_is_fixed_axes_xyz():
    r = rpy_matrix(0.3, -0.2, 1.1)
    rx = rpy_matrix(0.3, 0, 0)
    ry = rpy_matrix(0, -0.2, 0)
    rz = rpy_matrix(0, 0, 1.1)
    assert np.allclose(r, rz @ ry @ rx)
    assert np.allclose(rpy_matrix(0, 0, math.pi / 2) @ [1, 0, 0], [0, 1, 0])


def test_carrier_composes_fixed_joints_up_to_a_kept_link():
    tree = UrdfTree(TWO_LINKS)
    assert tree.root == "world"
    carrier, t = tree.carrier("tip", {"arm"})
    assert carrier == "arm"
    # hand at z 1 turned 90 deg about z; the tip 0.1 along the hand's x = +y of the arm.
    assert np.allclose(t[:3, 3], [0.0, 0.1, 1.0])
    assert tree.carrier("arm", {"arm"})[0] == "arm"
    with pytest.raises(ValueError, match="not fixed"):
        tree.carrier("arm", set())


def test_part_at_names_the_nearest_primitive():
    tree = UrdfTree(TWO_LINKS)
    members = {
        "arm": np.eye(4),
        "hand": tree.carrier("hand", {"arm"})[1],
        "tip": tree.carrier("tip", {"arm"})[1],
    }
    assert tree.part_at("arm", members, np.array([0.1, 0.0, 0.3])) == "arm"
    assert tree.part_at("arm", members, np.array([0.0, 0.0, 1.09])) == "hand"


def test_primitive_distance_and_box():
    box = Primitive("box", (0.2, 0.4, 0.6), np.eye(4))
    assert box.distance(np.array([0.0, 0.0, 0.0])) == 0.0
    assert math.isclose(box.distance(np.array([0.3, 0.0, 0.0])), 0.2)
    lo, hi = box.aabb(np.eye(4))
    assert np.allclose(lo, [-0.1, -0.2, -0.3]) and np.allclose(hi, [0.1, 0.2, 0.3])
    cyl = Primitive("cylinder", (0.1, 1.0), np.eye(4))
    assert math.isclose(cyl.distance(np.array([0.0, 0.3, 0.0])), 0.2)
    assert math.isclose(cyl.distance(np.array([0.0, 0.0, 0.7])), 0.2)
    turn = np.eye(4)
    turn[:3, :3] = rpy_matrix(math.pi / 2, 0, 0)  # the cylinder's axis along y
    lo, hi = cyl.aabb(turn)
    assert np.allclose(hi, [0.1, 0.5, 0.1])


def test_the_set_up_fixed_links_are_all_carried():
    tree = UrdfTree.from_file(URDF_PATH)
    moving = {j.child for j in tree.joints.values() if j.kind != "fixed"}
    assert tree.carrier("picker_tool", moving)[0] == "picker_link_7"
    assert tree.carrier("catcher_sphere", moving)[0] == "catcher_link_7"
    for link in ("table", "picker_pedestal", "catcher_base_link", "kinect_rgb_optical_frame"):
        assert tree.carrier(link, moving)[0] == "world"
    assert len(tree.primitives["table"]) == 5  # top and four legs
