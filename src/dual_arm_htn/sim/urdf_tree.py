"""The kinematic tree of a plain URDF: joints, fixed frames and collision primitives, without ROS.

PyBullet loads the set-up with its fixed links merged into their moving parents (one rigid part per
arm link, the table, pedestals and camera into the base): a step then costs about a third less. The
URDF's fixed frames (tools, gripper, sphere, camera) are still every part's API; this module says
where each lies on the rigid part that carries it, and which URDF link a contact point on a merged
part belongs to.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation of URDF ``rpy`` (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(elem: Optional[ET.Element]) -> np.ndarray:
    t = np.eye(4)
    if elem is None:
        return t
    t[:3, :3] = rpy_matrix(*[float(v) for v in elem.get("rpy", "0 0 0").split()])
    t[:3, 3] = [float(v) for v in elem.get("xyz", "0 0 0").split()]
    return t


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str  # URDF type: revolute, fixed, ...
    parent: str
    child: str
    origin: np.ndarray = field(compare=False)  # 4x4 child frame in the parent frame at q = 0


@dataclass(frozen=True)
class Primitive:
    """One collision primitive of a link, in the link's frame."""

    kind: str  # box | cylinder | sphere
    dims: Tuple[float, ...]  # box: size x y z; cylinder: radius, length; sphere: radius
    pose: np.ndarray = field(compare=False)

    def aabb(self, frame: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(lower, upper) corners of an axis-aligned box enclosing the primitive placed by
        ``frame`` (the link's pose)."""
        if self.kind == "box":
            half = np.asarray(self.dims) / 2
        elif self.kind == "cylinder":
            half = np.array([self.dims[0], self.dims[0], self.dims[1] / 2])
        else:
            half = np.full(3, self.dims[0])
        t = frame @ self.pose
        reach = np.abs(t[:3, :3]) @ half
        return t[:3, 3] - reach, t[:3, 3] + reach

    def distance(self, p: np.ndarray) -> float:
        """Distance of a point (in the link frame) to the primitive (0 inside)."""
        q = np.linalg.inv(self.pose) @ np.append(p, 1.0)
        x = q[:3]
        if self.kind == "box":
            return float(np.linalg.norm(np.maximum(np.abs(x) - np.asarray(self.dims) / 2, 0.0)))
        if self.kind == "cylinder":
            r, length = self.dims
            radial = max(math.hypot(x[0], x[1]) - r, 0.0)
            axial = max(abs(x[2]) - length / 2, 0.0)
            return math.hypot(radial, axial)
        return max(float(np.linalg.norm(x)) - self.dims[0], 0.0)


class UrdfTree:
    """Joints by child link, link parents, collision primitives; the root is the one link that is
    no joint's child (``world`` here)."""

    def __init__(self, text: str):
        root = ET.fromstring(text)
        self.joints: Dict[str, Joint] = {}  # by child link
        for j in root.findall("joint"):
            joint = Joint(
                j.get("name"),
                j.get("type"),
                j.find("parent").get("link"),
                j.find("child").get("link"),
                _origin(j.find("origin")),
            )
            self.joints[joint.child] = joint
        self.links: List[str] = [lk.get("name") for lk in root.findall("link")]
        self.primitives: Dict[str, List[Primitive]] = {}
        for lk in root.findall("link"):
            prims = []
            for c in lk.findall("collision"):
                g = c.find("geometry")[0]
                if g.tag == "box":
                    dims = tuple(float(v) for v in g.get("size").split())
                elif g.tag == "cylinder":
                    dims = (float(g.get("radius")), float(g.get("length")))
                elif g.tag == "sphere":
                    dims = (float(g.get("radius")),)
                else:
                    continue  # meshes: not part of this set-up
                prims.append(Primitive(g.tag, dims, _origin(c.find("origin"))))
            self.primitives[lk.get("name")] = prims
        roots = [lk for lk in self.links if lk not in self.joints]
        if len(roots) != 1:
            raise ValueError(f"URDF must have one root link, has {roots}")
        self.root = roots[0]

    @classmethod
    def from_file(cls, path: Path) -> "UrdfTree":
        return cls(Path(path).read_text())

    def carrier(self, link: str, kept: Iterable[str]) -> Tuple[str, np.ndarray]:
        """The nearest ancestor-or-self of ``link`` in ``kept`` (or the root) reached over fixed
        joints only, and ``link``'s frame in that carrier's frame.

        :raises ValueError: a moving joint lies on the way (then ``link`` is not rigidly carried).
        """
        kept = set(kept)
        t = np.eye(4)
        cur = link
        while cur not in kept and cur != self.root:
            j = self.joints[cur]
            if j.kind != "fixed":
                raise ValueError(f"link {link!r}: joint {j.name!r} ({j.kind}) is not fixed")
            t = j.origin @ t
            cur = j.parent
        return cur, t

    def part_at(self, carrier: str, members: Dict[str, np.ndarray], point: np.ndarray) -> str:
        """Which of the URDF links merged into ``carrier`` (``members``: link -> its frame in the
        carrier's) has the collision primitive nearest to ``point`` (carrier frame)."""
        best, best_d = carrier, float("inf")
        for link, t in members.items():
            for prim in self.primitives.get(link, []):
                d = prim.distance((np.linalg.inv(t) @ np.append(point, 1.0))[:3])
                if d < best_d:
                    best, best_d = link, d
        return best
