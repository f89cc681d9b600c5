"""What the cameras see: a render-only copy of the simulated set-up.

The physics loads the URDF with its fixed links merged into their moving parents (a faster step),
but PyBullet's TinyRenderer draws one material per link: a merged part with several colours (the
base carries the table, the pedestals, the bases and the camera) comes out in stripes. Pictures are
therefore drawn from a second PyBullet client, without physics, that holds the URDF unmerged and a
visual copy of every piece, brought to the world's state before each picture (14 joint angles and
the piece poses: a fraction of a millisecond next to the ~60 ms of a frame).
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Sequence, Tuple

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client


class Scenery:
    """The render-only client.

    :param urdf: the set-up's URDF.
    :param meshes: per shape name, its visual mesh ``(vertices, indices, normals, rgba)`` centred
        on the piece's centre of mass.
    """

    def __init__(self, urdf: Path, meshes: Dict[str, tuple]):
        self._p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        self.robot = self._p.loadURDF(str(urdf), useFixedBase=True)
        self._joint = {
            self._p.getJointInfo(self.robot, j)[1].decode(): j
            for j in range(self._p.getNumJoints(self.robot))
        }
        self._meshes = meshes
        self._visual: Dict[str, int] = {}
        self._bodies: Dict[str, Tuple[str, int]] = {}  # piece id -> (shape, body)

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
        for pid in list(self._bodies):
            if pid not in pieces or self._bodies[pid][0] != pieces[pid][0]:
                p.removeBody(self._bodies.pop(pid)[1])
        for pid, (shape, pos, quat) in pieces.items():
            if pid not in self._bodies:
                self._bodies[pid] = (shape, p.createMultiBody(0.0, -1, self._visual_of(shape)))
            p.resetBasePositionAndOrientation(self._bodies[pid][1], list(pos), list(quat))

    def _visual_of(self, shape: str) -> int:
        if shape not in self._visual:
            verts, idx, norms, rgba = self._meshes[shape]
            self._visual[shape] = self._p.createVisualShape(
                pb.GEOM_MESH,
                vertices=verts,
                indices=idx,
                normals=norms,
                rgbaColor=list(rgba),
                specularColor=[0.2, 0.2, 0.2],
            )
        return self._visual[shape]

    def render(self, *view, **options) -> Tuple[np.ndarray, np.ndarray]:
        """:func:`render_view` of this copy."""
        return render_view(self._p, *view, **options)

    def close(self) -> None:
        try:
            self._p.disconnect()
        except pb.error:
            pass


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
