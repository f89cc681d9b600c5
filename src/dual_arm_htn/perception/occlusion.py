"""Which table spots each arm hides from the ceiling camera, predicted from the joints and the URDF
(no ROS, no simulator).

Every link of the robot description carries primitive visuals (boxes, cylinders, spheres); their
poses follow from the joint positions through the URDF's joint tree. Each primitive is convex, so its
image is the convex hull of the projections of a few points on its surface (a cylinder's two rims, a
sphere's silhouette ring enlarged so that the polygon contains the ellipse, a box's corners); the
arm's *cover* is the union of those polygons, grown by ``margin`` metres on every primitive (joint
states and the camera's calibration are not exact). A spot of the table (a piece's footprint, a disc)
is hidden by an arm when any of its pixels lies in that arm's cover: the arms stand above the table
top, so whatever of them projects onto a spot is in front of it.

Typical use::

    occ = Occlusion(urdf_text, camera)                  # robot_description, perception.camera
    hidden = occ.hidden({"picker": qp, "catcher": qc}, spots, radius=0.04)
    # {"picker": [0, 3], "catcher": []}: the indices of the spots each arm hides
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import cv2
import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS
from dual_arm_htn.perception.camera import Camera, _rpy_matrix

#: Default growth of every primitive (m): the joint states' and the camera calibration's error.
MARGIN = 0.01
#: Points on a cylinder's rim (and on a spot's outline).
RING = 16


def _sphere_points(n: int = 64) -> np.ndarray:
    """``n`` points spread over a sphere (a Fibonacci lattice), pushed out so that their convex hull
    contains the unit ball: with n = 64 the hull's support is at least 0.943 in every direction
    (measured over 400,000 random directions), so the points go out to 1 / cos(0.4) = 1.086."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    a = math.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=1) / math.cos(0.4)


_SPHERE = _sphere_points()


def _transform(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def _origin(el: Optional[ET.Element]) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return _transform(xyz, rpy)


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation about a unit axis (Rodrigues)."""
    x, y, z = axis
    c, s, C = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    T = np.eye(4)
    T[:3, :3] = [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]
    return T


@dataclass(frozen=True)
class Primitive:
    """One visual of a link: ``kind`` box/cylinder/sphere, its ``dims`` (box: x y z sizes; cylinder:
    radius, length; sphere: radius, m) and its pose in the link frame."""

    kind: str
    dims: Tuple[float, ...]
    origin: np.ndarray

    def points(self, margin: float) -> np.ndarray:
        """Points (N, 3) in the link frame whose convex hull, seen from anywhere, contains the
        primitive grown by ``margin``."""
        if self.kind == "box":
            h = np.array(self.dims) / 2 + margin
            p = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        elif self.kind == "cylinder":
            # A polygon with RING corners circumscribes the circle when its corners lie at r/cos.
            r = (self.dims[0] + margin) / math.cos(math.pi / RING)
            half = self.dims[1] / 2 + margin
            a = np.linspace(0, 2 * math.pi, RING, endpoint=False)
            rim = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
            p = np.vstack([np.hstack([rim, np.full((RING, 1), z)]) for z in (-half, half)])
        else:
            p = _SPHERE * (self.dims[0] + margin)
        return (self.origin[:3, :3] @ p.T).T + self.origin[:3, 3]


@dataclass(frozen=True)
class Joint:
    """A URDF joint: its name, type, parent and child links, origin and axis."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


class RobotBodies:
    """The links of a URDF with their primitive visuals, posed from joint positions.

    :param urdf: the URDF text (the ``robot_description``).
    :raises ValueError: a URDF without a single root link, or one that does not parse.
    """

    def __init__(self, urdf: str):
        try:
            root = ET.fromstring(urdf)
        except ET.ParseError as e:
            raise ValueError(f"robot description does not parse: {e}") from None
        self.visuals: Dict[str, List[Primitive]] = {}
        for link in root.findall("link"):
            prims = []
            for vis in link.findall("visual"):
                geom = vis.find("geometry")
                shape = None if geom is None else next(iter(geom), None)
                if shape is None or shape.tag not in ("box", "cylinder", "sphere"):
                    continue  # meshes are not modelled (the generated URDF has none)
                if shape.tag == "box":
                    dims = tuple(float(v) for v in shape.get("size").split())
                elif shape.tag == "cylinder":
                    dims = (float(shape.get("radius")), float(shape.get("length")))
                else:
                    dims = (float(shape.get("radius")),)
                prims.append(Primitive(shape.tag, dims, _origin(vis.find("origin"))))
            self.visuals[link.get("name")] = prims
        self.joints: List[Joint] = []
        for j in root.findall("joint"):
            axis = j.find("axis")
            a = np.array(
                [float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split()]
            )
            self.joints.append(
                Joint(
                    j.get("name"),
                    j.get("type"),
                    j.find("parent").get("link"),
                    j.find("child").get("link"),
                    _origin(j.find("origin")),
                    a / np.linalg.norm(a),
                )
            )
        children = {j.child for j in self.joints}
        roots = [name for name in self.visuals if name not in children]
        if len(roots) != 1:
            raise ValueError(f"robot description needs one root link, has {roots}")
        self.root = roots[0]
        self._below: Dict[str, List[Joint]] = {}
        for j in self.joints:
            self._below.setdefault(j.parent, []).append(j)

    def poses(self, positions: Mapping[str, float]) -> Dict[str, np.ndarray]:
        """World (root) transform of every link; joints missing from ``positions`` at 0."""
        out = {self.root: np.eye(4)}
        todo = [self.root]
        while todo:
            parent = todo.pop()
            for j in self._below.get(parent, []):
                T = out[parent] @ j.origin
                if j.kind in ("revolute", "continuous"):
                    T = T @ _axis_rotation(j.axis, float(positions.get(j.name, 0.0)))
                elif j.kind == "prismatic":
                    T = T.copy()
                    T[:3, 3] += T[:3, :3] @ (j.axis * float(positions.get(j.name, 0.0)))
                out[j.child] = T
                todo.append(j.child)
        return out

    def descendants(self, joint: str) -> List[str]:
        """The links moved by ``joint`` (its child and everything below it)."""
        start = [j.child for j in self.joints if j.name == joint]
        out, todo = [], list(start)
        while todo:
            link = todo.pop()
            out.append(link)
            todo += [j.child for j in self._below.get(link, [])]
        return out


def joint_positions(joints: Mapping[str, Optional[Sequence[float]]]) -> Dict[str, float]:
    """arm -> 7 joints as URDF joint name -> value (``picker_joint_1`` ...)."""
    out = {}
    for arm, q in joints.items():
        if q is None:
            continue
        for i in range(N_JOINTS):
            out[f"{arm}_joint_{i + 1}"] = float(q[i])
    return out


class Occlusion:
    """The arms' cover in the ceiling camera's image, and the table spots each arm hides.

    :param urdf: the robot description (URDF text).
    :param camera: the ceiling camera (:class:`~dual_arm_htn.perception.camera.Camera`).
    :param margin: growth of every primitive (m).
    """

    def __init__(self, urdf: str, camera: Camera, margin: float = MARGIN):
        self.bodies = RobotBodies(urdf)
        self.camera = camera
        self.margin = margin
        # An arm is what its first joint moves.
        self.links = {arm: self.bodies.descendants(f"{arm}_joint_1") for arm in ARMS}
        self._points = {
            link: [p.points(margin) for p in self.bodies.visuals.get(link, [])]
            for links in self.links.values()
            for link in links
        }

    def cover(self, arm: str, joints: Mapping[str, Optional[Sequence[float]]]) -> np.ndarray:
        """The image pixels (H x W, bool) the arm covers in the given configuration."""
        poses = self.bodies.poses(joint_positions(joints))
        mask = np.zeros((self.camera.height, self.camera.width), np.uint8)
        for link in self.links[arm]:
            T = poses[link]
            for pts in self._points[link]:
                world = pts @ T[:3, :3].T + T[:3, 3]
                if (self.camera.depth_of(world) <= 0).any():
                    continue  # behind the camera: not in the image
                uv = self.camera.project(world)
                hull = cv2.convexHull(np.round(uv).astype(np.int32))
                cv2.fillConvexPoly(mask, hull, 1)
        return mask.astype(bool)

    def spot_pixels(self, spot: Sequence[float], radius: float) -> Tuple[np.ndarray, np.ndarray]:
        """The pixel rows and columns of a disc of ``radius`` (m) centred at ``spot`` (world xyz,
        horizontal), clipped to the image."""
        a = np.linspace(0, 2 * math.pi, RING, endpoint=False)
        rim = np.stack(
            [spot[0] + radius * np.cos(a), spot[1] + radius * np.sin(a), np.full(RING, spot[2])],
            axis=1,
        )
        mask = np.zeros((self.camera.height, self.camera.width), np.uint8)
        cv2.fillConvexPoly(mask, np.round(self.camera.project(rim)).astype(np.int32), 1)
        return np.nonzero(mask)

    def hidden(
        self,
        joints: Mapping[str, Optional[Sequence[float]]],
        spots: Sequence[Sequence[float]],
        radius: float,
        arms: Sequence[str] = ARMS,
    ) -> Dict[str, List[int]]:
        """The indices of the ``spots`` (world xyz of pieces' footprint centres) each arm hides: any
        pixel of the spot's disc of ``radius`` (m) under the arm's cover. A spot outside the image
        is hidden by no arm (no arm motion shows it)."""
        out: Dict[str, List[int]] = {}
        discs = [self.spot_pixels(s, radius) for s in spots]
        for arm in arms:
            cover = self.cover(arm, joints)
            out[arm] = [i for i, (r, c) in enumerate(discs) if r.size and cover[r, c].any()]
        return out


__all__ = ["Occlusion", "RobotBodies", "Primitive", "joint_positions", "MARGIN"]
