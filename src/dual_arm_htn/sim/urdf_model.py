"""Generation of ``urdf/dual_arm_setup.urdf`` from ``config/world.yaml``.

Two Barrett WAM 7-DOF arms built from the WAM manual's DH table, written as URDF joints with the
modified-DH split ``Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i)`` so that every joint rotates about its own z
axis. Collision geometry is primitives that enclose the links. The committed URDF must equal what
:func:`generate` returns (a unit test checks it); regenerate with ``scripts/generate_urdf``.
"""

from __future__ import annotations

import math
from typing import List, Sequence

from dual_arm_htn.config import load_world
from dual_arm_htn.wam import WAM_DH, WAM_EFFORT, WAM_LIMITS, joint_limits

#: Masses of the simulated links 1..7 (kg).
LINK_MASS = (8.0, 4.0, 3.5, 2.0, 1.2, 0.8, 0.4)


def _f(v: float) -> str:
    s = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _xyz(v: Sequence[float]) -> str:
    return " ".join(_f(x) for x in v)


def _origin(xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return f'<origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>'


def _geom(kind: str, dims: Sequence[float]) -> str:
    if kind == "box":
        return f'<box size="{_xyz(dims)}"/>'
    if kind == "cylinder":
        return f'<cylinder radius="{_f(dims[0])}" length="{_f(dims[1])}"/>'
    return f'<sphere radius="{_f(dims[0])}"/>'


def _link(name: str, parts, material: str, mass: float = 0.0) -> str:
    """A link with one visual and one collision element per primitive part.

    :param parts: list of (kind, dims, xyz, rpy).
    """
    out = [f'  <link name="{name}">']
    if mass > 0:
        out.append(
            f'    <inertial><mass value="{_f(mass)}"/>{_origin()}'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
        )
    for kind, dims, xyz, rpy in parts:
        g = _geom(kind, dims)
        out.append(
            f"    <visual>{_origin(xyz, rpy)}<geometry>{g}</geometry>"
            f'<material name="{material}"/></visual>'
        )
        out.append(f"    <collision>{_origin(xyz, rpy)}<geometry>{g}</geometry></collision>")
    out.append("  </link>")
    return "\n".join(out)


def _fixed(name: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return (
        f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f"{_origin(xyz, rpy)}</joint>"
    )


def _arm(arm: str, cfg: dict, world: dict) -> List[str]:
    """The links and joints of one WAM, its pedestal and its end effector."""
    mount = cfg["mount"]
    yaw = float(cfg["yaw"])
    sh = float(world["shoulder_height"])
    px, py = world["pedestal_size"]
    out = []
    ped_h = mount[2]
    out.append(
        _link(f"{arm}_pedestal", [("box", (px, py, ped_h), (0, 0, -ped_h / 2), (0, 0, 0))], "grey")
    )
    out.append(_fixed(f"{arm}_pedestal_joint", "world", f"{arm}_pedestal", mount, (0, 0, yaw)))
    out.append(_fixed(f"{arm}_base_joint", f"{arm}_pedestal", f"{arm}_base_link"))
    # Base: the housing from the mounting plate up to the shoulder.
    out.append(
        _link(
            f"{arm}_base_link",
            [("cylinder", (0.11, sh - 0.12), (0, 0, (sh - 0.12) / 2), (0, 0, 0))],
            "white",
            10.0,
        )
    )
    half_pi = math.pi / 2
    # Collision primitives per link frame (link i is the frame after joint i).
    parts = {
        1: [("cylinder", (0.09, 0.16), (0, 0, -0.08), (0, 0, 0))],  # shoulder yaw housing
        2: [("sphere", (0.10,), (0, 0, 0), (0, 0, 0))],  # shoulder
        3: [("cylinder", (0.055, 0.40), (0, 0, -0.30), (0, 0, 0))],  # upper arm along its z
        4: [
            ("sphere", (0.065,), (0, 0, 0), (0, 0, 0)),  # elbow
            ("cylinder", (0.045, 0.20), (-0.045, -0.15, 0), (half_pi, 0, 0)),  # forearm along -y
        ],
        5: [("sphere", (0.055,), (0, 0, 0), (0, 0, 0))],  # wrist centre
        6: [("cylinder", (0.04, 0.04), (0, 0, 0), (0, 0, 0))],
        7: [("cylinder", (0.04, 0.03), (0, 0, -0.015), (0, 0, 0))],  # flange
    }
    prev = f"{arm}_base_link"
    for i in range(1, 8):
        if i == 1:
            xyz, rpy = (0.0, 0.0, sh), (0.0, 0.0, 0.0)
        else:
            a, alpha, _ = WAM_DH[i - 2]
            d = WAM_DH[i - 1][2]
            xyz = (a, -d * math.sin(alpha), d * math.cos(alpha))
            rpy = (alpha, 0.0, 0.0)
        lo, hi = WAM_LIMITS[i - 1]
        link = f"{arm}_link_{i}"
        out.append(_link(link, parts[i], "white", LINK_MASS[i - 1]))
        out.append(
            f'  <joint name="{arm}_joint_{i}" type="revolute"><parent link="{prev}"/>'
            f'<child link="{link}"/>{_origin(xyz, rpy)}<axis xyz="0 0 1"/>'
            f'<limit lower="{_f(lo)}" upper="{_f(hi)}" '
            f'velocity="{_f(joint_limits()[f"{arm}_joint_{i}"].velocity)}" '
            f'effort="{_f(WAM_EFFORT[i - 1])}"/><dynamics damping="0.5"/></joint>'
        )
        prev = link
    tool = float(cfg["tool_offset"])
    if arm == "picker":
        # A parallel gripper: palm and two fingers, modelled open (the grasp itself is a fixed
        # constraint in the simulation). The fingers' inner faces are 4 cm from the tool axis along
        # the tool x: wider than every footprint's half extent along its x (at most 3 cm), so the
        # open gripper descends around a piece without touching it, but it touches a neighbour that
        # lies closer than about 1 cm + finger width to the piece's x extremes (grasp needs a push).
        out.append(
            _link(
                "picker_gripper_link",
                [
                    ("box", (0.116, 0.05, 0.05), (0, 0, 0.025), (0, 0, 0)),
                    ("box", (0.012, 0.02, 0.07), (0.046, 0, 0.085), (0, 0, 0)),
                    ("box", (0.012, 0.02, 0.07), (-0.046, 0, 0.085), (0, 0, 0)),
                ],
                "dark",
                0.5,
            )
        )
        out.append(_fixed("picker_gripper_joint", "picker_link_7", "picker_gripper_link"))
        out.append('  <link name="picker_tool"/>')
        out.append(_fixed("picker_tool_joint", "picker_gripper_link", "picker_tool", (0, 0, tool)))
    else:
        radius = tool - 0.10
        out.append(
            _link(
                "catcher_holder", [("cylinder", (0.02, 0.10), (0, 0, 0.05), (0, 0, 0))], "dark", 0.3
            )
        )
        out.append(_fixed("catcher_holder_joint", "catcher_link_7", "catcher_holder"))
        out.append(
            _link("catcher_sphere", [("sphere", (radius,), (0, 0, 0), (0, 0, 0))], "orange", 0.5)
        )
        out.append(_fixed("catcher_sphere_joint", "catcher_holder", "catcher_sphere", (0, 0, tool)))
        out.append('  <link name="catcher_tool"/>')
        out.append(_fixed("catcher_tool_joint", "catcher_sphere", "catcher_tool"))
    return out


def generate(world: dict = None) -> str:
    """The URDF of the whole set-up (table, both arms, gripper, sphere, camera) as text."""
    world = world or load_world()
    t = world["table"]
    cx, cy = t["center"]
    sx, sy = t["size"]
    top, th = float(t["top_z"]), float(t["thickness"])
    cam = world["camera"]
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by scripts/generate_urdf from config/world.yaml: do not edit by hand. -->",
        '<robot name="dual_arm_setup">',
        '  <material name="white"><color rgba="0.85 0.85 0.85 1"/></material>',
        '  <material name="grey"><color rgba="0.45 0.45 0.48 1"/></material>',
        '  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>',
        '  <material name="wood"><color rgba="0.62 0.48 0.33 1"/></material>',
        '  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>',
        '  <link name="world"/>',
        _link(
            "table",
            [
                ("box", (sx, sy, th), (0, 0, -th / 2), (0, 0, 0)),
                (
                    "box",
                    (0.06, 0.06, top - th),
                    (sx / 2 - 0.05, sy / 2 - 0.05, -(top + th) / 2),
                    (0, 0, 0),
                ),
                (
                    "box",
                    (0.06, 0.06, top - th),
                    (-sx / 2 + 0.05, sy / 2 - 0.05, -(top + th) / 2),
                    (0, 0, 0),
                ),
                (
                    "box",
                    (0.06, 0.06, top - th),
                    (sx / 2 - 0.05, -sy / 2 + 0.05, -(top + th) / 2),
                    (0, 0, 0),
                ),
                (
                    "box",
                    (0.06, 0.06, top - th),
                    (-sx / 2 + 0.05, -sy / 2 + 0.05, -(top + th) / 2),
                    (0, 0, 0),
                ),
            ],
            "wood",
        ),
        _fixed("table_joint", "world", "table", (cx, cy, top)),
    ]
    for arm in ("picker", "catcher"):
        out += _arm(arm, world["arms"][arm], world)
    # Kinect: the body, and its optical frame looking straight down (z forward, x right, y down).
    out.append(_link("kinect_link", [("box", (0.07, 0.28, 0.05), (0, 0, 0.03), (0, 0, 0))], "dark"))
    out.append(_fixed("kinect_joint", "world", "kinect_link", cam["position"]))
    out.append('  <link name="kinect_rgb_optical_frame"/>')
    out.append(
        _fixed(
            "kinect_optical_joint",
            "kinect_link",
            "kinect_rgb_optical_frame",
            (0, 0, 0),
            (math.pi, 0, -math.pi / 2),
        )
    )
    out.append("</robot>")
    return "\n".join(out) + "\n"
