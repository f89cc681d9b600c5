"""What the cameras see: a render-only copy of the simulated set-up.

The physics loads the URDF with its fixed links merged into their moving parents (a faster step),
but PyBullet's TinyRenderer draws one material per link: a merged part with several colours (the
base carries the table, the pedestals, the bases and the camera) comes out in stripes. Pictures are
therefore drawn from a second PyBullet client, without physics, that holds the URDF unmerged and a
visual copy of every piece, brought to the world's state before each picture (14 joint angles and
the piece poses: a fraction of a millisecond next to the ~60 ms of a frame).

The copy also draws the sphere's cavities (config/puzzle.yaml), which the physics does not need (the
insertion rule works on the cavity frames): each cavity's footprint as a dark plate on the sphere,
one mesh that rides on the ``catcher_sphere`` link.
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from dual_arm_htn.config import Puzzle, load_puzzle
from dual_arm_htn.sim.geometry import prism_mesh

#: The link the sphere is (the catcher's tool frame is the sphere frame).
SPHERE_LINK = "catcher_sphere"
#: Colour of an open cavity, and how far its plate stands off the sphere (m): a cap triangle of
#: the largest footprint (a 42 mm spoke) sinks about 2.2 mm below the surface between its corners.
CAVITY_RGBA = (0.08, 0.08, 0.08, 1.0)
CAVITY_LIFT = 0.0025


class Scenery:
    """The render-only client.

    :param urdf: the set-up's URDF.
    :param meshes: per shape name, its visual mesh ``(vertices, indices, normals, rgba)`` centred
        on the piece's centre of mass.
    :param puzzle: the puzzle whose cavities are drawn (default: config/puzzle.yaml).
    """

    def __init__(self, urdf: Path, meshes: Dict[str, tuple], puzzle: Optional[Puzzle] = None):
        self._p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        self.robot = self._p.loadURDF(str(urdf), useFixedBase=True)
        infos = [
            self._p.getJointInfo(self.robot, j) for j in range(self._p.getNumJoints(self.robot))
        ]
        self._joint = {info[1].decode(): info[0] for info in infos}
        link = {info[12].decode(): info[0] for info in infos}
        self._meshes = meshes
        self._visual: Dict[str, int] = {}
        self._bodies: Dict[str, Tuple[str, int]] = {}  # piece id -> (shape, body)
        self._sphere_link = link.get(SPHERE_LINK)
        self._cavities = None
        if self._sphere_link is not None:
            shape = self._mesh_visual(*cavity_mesh(puzzle or load_puzzle()), CAVITY_RGBA, 0.1)
            self._cavities = self._p.createMultiBody(0.0, -1, shape)

    def sync(
        self,
        joints: Dict[str, float],
        pieces: Dict[str, Tuple[str, Sequence[float], Sequence[float]]],
    ) -> None:
        """Bring the copy to a state: joint angles by name, and the pieces on the table or in the
        hand as ``id -> (shape, centre-of-mass position, quaternion)`` (pieces left out vanish)."""
        p = self._p
        for name, q in joints.items():
            p.resetJointState(self.robot, self._joint[name], float(q))
        if self._cavities is not None:
            # The URDF frame of the sphere link (indices 4, 5), not its inertial frame.
            state = p.getLinkState(self.robot, self._sphere_link, computeForwardKinematics=True)
            p.resetBasePositionAndOrientation(self._cavities, state[4], state[5])
        for pid in list(self._bodies):
            if pid not in pieces or self._bodies[pid][0] != pieces[pid][0]:
                p.removeBody(self._bodies.pop(pid)[1])
        for pid, (shape, pos, quat) in pieces.items():
            if pid not in self._bodies:
                self._bodies[pid] = (shape, p.createMultiBody(0.0, -1, self._visual_of(shape)))
            p.resetBasePositionAndOrientation(self._bodies[pid][1], list(pos), list(quat))

    def _visual_of(self, shape: str) -> int:
        if shape not in self._visual:
            self._visual[shape] = self._mesh_visual(*self._meshes[shape], 0.2)
        return self._visual[shape]

    def _mesh_visual(self, verts, idx, norms, rgba, specular: float) -> int:
        """A visual shape of a triangle mesh in one colour."""
        return self._p.createVisualShape(
            pb.GEOM_MESH,
            vertices=verts,
            indices=idx,
            normals=norms,
            rgbaColor=list(rgba),
            specularColor=[specular] * 3,
        )

    def render(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """:func:`render_view` of this copy."""
        return render_view(self._p, *view, **options)

    def close(self) -> None:
        try:
            self._p.disconnect()
        except pb.error:
            pass


def cavity_mesh(puzzle: Puzzle):
    """Every cavity's footprint as a dark plate on the sphere, in the sphere frame: the prism of the
    footprint from below the surface at its rim up to its top face, whose vertices (and the walls'
    upper edges) are moved radially onto the sphere (lifted by :data:`CAVITY_LIFT`, more than a cap triangle's chord sinks
    below the surface), so that the plate follows the curved surface and meets it all round.

    :returns: (vertices, indices, normals) of one mesh.
    """
    r = puzzle.sphere_radius
    verts, idx, norms = [], [], []
    for shape, cav in puzzle.cavities.items():
        poly = puzzle.shapes[shape].polygon
        reach = float(np.max(np.linalg.norm(poly, axis=1)))
        sag = r - np.sqrt(max(r * r - reach * reach, 0.0))
        v, i, n = prism_mesh(poly, -(sag + 0.001), 0.0)
        v, n = np.asarray(v), np.asarray(n)
        top = v[:, 2] == 0.0  # the top level: the cap and the walls' upper edges
        cap = top & (n[:, 2] == 1.0)
        v = cav.position + v @ cav.rotation.T
        n = n @ cav.rotation.T
        radial = v / np.linalg.norm(v, axis=1, keepdims=True)
        v[top] = radial[top] * (r + CAVITY_LIFT)
        n[cap] = radial[cap]
        base = len(verts)
        verts += v.tolist()
        norms += n.tolist()
        idx += [base + k for k in i]
    return verts, idx, norms


def render_view(
    client,
    eye,
    target,
    up,
    width: int,
    height: int,
    fov_deg: float,
    near: float = 0.1,
    far: float = 5.0,
    shadow: bool = False,
) -> Tuple[np.ndarray, np.ndarray]:
    """Render a pinhole view with TinyRenderer: (rgb HxWx3 uint8, depth HxW float32 metres along the
    optical axis)."""
    view = client.computeViewMatrix(
        list(map(float, eye)), list(map(float, target)), list(map(float, up))
    )
    proj = client.computeProjectionMatrixFOV(fov_deg, width / height, near, far)
    # Mostly ambient light so that the colours stay those of config/puzzle.yaml whatever a face's
    # orientation (the perception's colour thresholds rely on it).
    _, _, rgba, zbuf, _ = client.getCameraImage(
        width,
        height,
        view,
        proj,
        renderer=pb.ER_TINY_RENDERER,
        shadow=int(shadow),
        lightDirection=[0.4, 0.3, 1.0],
        lightAmbientCoeff=0.6,
        lightDiffuseCoeff=0.4,
        lightSpecularCoeff=0.02,
        flags=pb.ER_NO_SEGMENTATION_MASK,
    )
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
    zbuf = np.asarray(zbuf, dtype=np.float32).reshape(height, width)
    # OpenGL depth buffer -> metric depth along the optical axis.
    depth = (far * near / (far - (far - near) * zbuf)).astype(np.float32)
    return np.ascontiguousarray(rgba[:, :, :3]), depth
