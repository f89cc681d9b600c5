"""Whether an arm would hide a table spot from the ceiling camera: the planner's use of
:class:`~dual_arm_htn.perception.occlusion.Occlusion` to end a push where the pushed piece stays in
view.

The planner only predicts; the executive still decides by looking (a piece it does not see is
looked for as before). The prediction uses the set-up's description: the URDF the robot description
is loaded from and the camera of ``config/world.yaml``
(:func:`~dual_arm_htn.perception.camera.camera_from_world_yaml`).
"""

from __future__ import annotations

import threading
from typing import Dict, Mapping, Optional, Sequence

from dual_arm_htn.config import share_dir

#: Radius of the disc of a piece's footprint that must stay clear of the arm's cover (m): the
#: spot the executive tests when it looks for a piece the arms may hide.
SPOT_RADIUS = 0.03
#: Answers remembered (emptied when full).
CACHE_SIZE = 4096


class Cover:
    """The arms' cover of table spots in the ceiling camera, built on first use.

    :param world: config/world.yaml (dict): the camera.
    :param urdf_path: the robot description (default: the package's ``urdf/dual_arm_setup.urdf``).
    """

    def __init__(self, world: dict, urdf_path: Optional[str] = None):
        self.world = world
        self.urdf_path = urdf_path
        self._occlusion = None
        self._failed = ""
        self._lock = threading.Lock()
        # The planner asks the same question again for every method that tries the same push.
        self._answers: Dict[tuple, bool] = {}
        # The pixels of a spot's disc: the same pieces' spots come back for every exit and every
        # candidate the planner weighs, and drawing a disc costs as much as an arm's whole cover.
        self._discs: Dict[tuple, tuple] = {}

    def _model(self):
        with self._lock:
            if self._occlusion is None and not self._failed:
                # Function-level imports: OpenCV is only needed once a push is planned.
                from dual_arm_htn.perception.camera import camera_from_world_yaml
                from dual_arm_htn.perception.occlusion import Occlusion

                path = self.urdf_path or str(share_dir() / "urdf" / "dual_arm_setup.urdf")
                try:
                    with open(path) as f:
                        self._occlusion = Occlusion(f.read(), camera_from_world_yaml(self.world))
                except (OSError, ValueError, KeyError) as e:
                    self._failed = f"no cover model: {e}"
            return self._occlusion

    def hides(
        self,
        joints: Mapping[str, Optional[Sequence[float]]],
        spots: Sequence[Sequence[float]],
        arm: str = "picker",
    ) -> Optional[bool]:
        """Whether ``arm`` in the configuration ``joints`` (arm -> 7 joints) covers any of the discs
        of :data:`SPOT_RADIUS` at ``spots`` (world xyz, m); None when no model could be built."""
        occ = self._model()
        if occ is None:
            return None
        key = (
            arm,
            tuple(
                tuple(round(float(v), 6) for v in (() if joints[a] is None else joints[a]))
                for a in sorted(joints)
            ),
            tuple(tuple(round(float(v), 4) for v in s) for s in spots),
        )
        with self._lock:
            if key in self._answers:
                return self._answers[key]
        hidden = self._hidden(occ, joints, key[2], arm)
        with self._lock:
            if len(self._answers) >= CACHE_SIZE:
                self._answers.clear()
            self._answers[key] = hidden
        return hidden

    def _hidden(self, occ, joints, spots: Sequence[tuple], arm: str) -> bool:
        """:meth:`Occlusion.hidden` for one arm, its discs remembered and stopping at the first
        spot under the arm's cover."""
        cover = occ.cover(arm, joints)
        for spot in spots:
            with self._lock:
                disc = self._discs.get(spot)
            if disc is None:
                disc = occ.spot_pixels(spot, SPOT_RADIUS)
                with self._lock:
                    if len(self._discs) >= CACHE_SIZE:
                        self._discs.clear()
                    self._discs[spot] = disc
            rows, cols = disc
            if rows.size and cover[rows, cols].any():
                return True
        return False
