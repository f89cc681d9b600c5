"""The executive's robot and perception over in-process libraries: the PyBullet :class:`World` and the
perception :class:`Perceiver`, with no ROS.

For unit tests of the loop on the real simulation and perception, and for quick experiments; the
system itself runs the same :class:`~dual_arm_htn.executive.runner.Executive` over ROS.
"""

from __future__ import annotations

from typing import Dict, Tuple

import numpy as np

from dual_arm_htn.config import ARMS
from dual_arm_htn.executive.runner import GripperOutcome, Observation
from dual_arm_htn.htn.plan import Trajectory


class WorldRobot:
    """:class:`~dual_arm_htn.executive.runner.Robot` on a :class:`~dual_arm_htn.sim.world.World`."""

    def __init__(self, world):
        self.world = world

    def joints(self) -> Dict[str, Tuple[float, ...]]:
        """Both arms' joints."""
        return {a: tuple(float(v) for v in self.world.joint_positions(a)) for a in ARMS}

    def execute(self, trajectory: Trajectory):
        """Follow the trajectory in simulated time."""
        pts = [(p.time_from_start, p.positions, p.velocities or None) for p in trajectory.points]
        return self.world.execute(trajectory.joint_names, pts)

    def gripper(self, command: str) -> GripperOutcome:
        """Open or close."""
        r = self.world.gripper(command)
        return GripperOutcome(r.success, r.error, r.held, r.inserted, r.mistake, r.duration)

    def dwell(self, seconds: float):
        """Hold still."""
        self.world.dwell(seconds)
        return True, ""


class WorldPerception:
    """:class:`~dual_arm_htn.executive.runner.Perception` on the world's ceiling camera."""

    def __init__(self, world, perceiver):
        from dual_arm_htn.perception.camera import Camera

        self.world = world
        self.perceiver = perceiver
        self._camera_cls = Camera

    def _frame(self):
        rgb, depth, K, T = self.world.render_camera()
        return rgb, depth, self._camera_cls(K, T, rgb.shape[1], rgb.shape[0])

    def observe(self) -> Observation:
        """Segment the ceiling view."""
        rgb, depth, cam = self._frame()
        obs = self.perceiver.observe(rgb, depth, cam, stamp=self.world.sim_time)
        b = obs.belief
        blobs = [
            {
                "id": str(o.id),
                "colour": o.colour,
                "position": tuple(float(v) for v in o.position),
                "yaw": float(o.yaw),
                "area": float(o.area),
                "isolation": float(o.isolation),
                "shapes": list(o.shapes),
                "yaws": [
                    float(o.matches[s].yaw) if s in o.matches else float(o.yaw) for s in o.shapes
                ],
            }
            for o in obs.blobs
        ]
        return Observation(blobs, [str(r) for r in b.rows], list(b.cols), np.array(b.S), obs.stamp)

    def examine(self, blob: str) -> Tuple[Dict[str, float], float]:
        """Close look at the held piece: the similarity row and the close view's yaw (as
        srv/Examine.srv ``yaw``)."""
        from dual_arm_htn.executive.inhand import close_view_yaw

        rgb, depth, cam = self._frame()
        res = self.perceiver.examine(rgb, depth, cam, int(blob))
        row = {s: float(v) for s, v in zip(res.shapes, res.similarity)}
        return row, close_view_yaw(res, self.perceiver.puzzle)
