"""The arms' cover in the ceiling camera, predicted from the joints and the URDF, against what the
PyBullet world's Kinect really renders (no ROS)."""

import cv2
import numpy as np
import pytest

from dual_arm_htn.config import share_dir
from dual_arm_htn.htn import HtnConfig, Planner
from dual_arm_htn.htn.local_geometry import LocalGeometry
from dual_arm_htn.kinematics import WamKinematics
from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.occlusion import Occlusion, RobotBodies

pytest.importorskip("dual_arm_htn.sim.world")  # the conftest world needs PyBullet

URDF = (share_dir() / "urdf" / "dual_arm_setup.urdf").read_text()
#: A piece's footprint radius (m) as the executive asks about it.
RADIUS = 0.03
#: Depth change (m) that means something moved in front of the table (noise is off).
CHANGED = 0.02
#: Depths (m) beyond this see the table top or the floor (the camera is 1.6 m above the table).
TABLE_DEPTH = 1.45


@pytest.fixture(scope="module")
def scene(world):
    """The world at home: its depth image, the camera model and the predictor."""
    world.reset("s1_five_pieces", 0)
    rgb, depth, K, T = world.render_camera(noise=False)
    cam = Camera(K, T, rgb.shape[1], rgb.shape[0])
    return depth, cam, Occlusion(URDF, cam)


def _joints(world):
    return {a: world.joint_positions(a).copy() for a in ("picker", "catcher")}


def _over(kin, arm, xy, height, seed):
    """Joints that put the arm's tool ``height`` above the table at ``xy``, pointing down."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [xy[0], xy[1], 0.70 + height]
    q = kin.ik(arm, T, seed)
    assert q is not None, f"{arm} cannot reach {xy}"
    return q


def _poses(world):
    """Configurations with an arm over the table: the picker above each piece of s1, the catcher
    above the table's middle, both at once."""
    kin = WamKinematics()
    home = _joints(world)
    spots = [p["position"][:2] for p in world.world_state()["pieces"]]
    out = [dict(home, picker=_over(kin, "picker", xy, 0.15, home["picker"])) for xy in spots]
    # The catcher presenting a cavity under the camera, as the planner poses it.
    planner = Planner(HtnConfig.load(), LocalGeometry())
    pose, _ = planner.poses.show_cavity("square")
    catcher = planner.geometry.ik("catcher", pose, home["catcher"], home["picker"]).joints
    out.append(dict(home, catcher=catcher))
    out.append(dict(picker=out[0]["picker"], catcher=catcher))
    return out


def test_cover_contains_every_pixel_the_arms_change(world, scene):
    """Whatever changes in the depth image when the arms move lies under the arms' predicted
    cover before or after the move (pieces and camera stay put, noise off): the prediction never
    says a spot is in view when an arm hides it. And it is not much larger: most of the table it
    says an arm newly covers does change."""
    depth0, cam, occ = scene
    q0 = _joints(world)
    cover0 = occ.cover("picker", q0) | occ.cover("catcher", q0)
    # Where the home view sees the table (or the floor): 1.6 m below the camera, pieces 5 cm up.
    table = depth0 > TABLE_DEPTH
    try:
        for q in _poses(world):
            for arm, joints in q.items():
                world.set_joint_positions(arm, joints)
            _, depth, _, _ = world.render_camera(noise=False)
            cover = occ.cover("picker", q) | occ.cover("catcher", q)
            changed = np.abs(depth - depth0) > CHANGED
            # One pixel of rasterisation either way.
            both = cv2.dilate((cover0 | cover).astype(np.uint8), np.ones((3, 3), np.uint8))
            assert changed.sum() > 500, "the arm should be in view"
            assert not (changed & ~both.astype(bool)).any()
            new = cover & ~cover0 & table
            assert (new & changed).sum() >= 0.6 * new.sum()
    finally:
        world.reset("s1_five_pieces", 0)


def test_home_hides_no_piece_and_a_pre_grasp_hides_its_own(world, scene):
    """At home the arms hide none of s1's pieces; the picker above a piece hides that piece and
    the catcher still hides none: only the picker would need to move."""
    _, _, occ = scene
    spots = [p["position"] for p in world.world_state()["pieces"]]
    q0 = _joints(world)
    assert occ.hidden(q0, spots, RADIUS) == {"picker": [], "catcher": []}
    for i, q in enumerate(_poses(world)[: len(spots)]):
        hidden = occ.hidden(q, spots, RADIUS)
        assert i in hidden["picker"]
        assert hidden["catcher"] == []


def test_spot_outside_the_image_is_hidden_by_no_arm(world, scene):
    _, _, occ = scene
    q = _poses(world)[0]
    assert occ.hidden(q, [(5.0, 5.0, 0.7)], RADIUS) == {"picker": [], "catcher": []}


def test_bad_robot_description_is_a_clear_error():
    with pytest.raises(ValueError, match="does not parse"):
        RobotBodies("<robot name='x'><link")
    with pytest.raises(ValueError, match="one root link"):
        RobotBodies("<robot name='x'><link name='a'/><link name='b'/></robot>")
