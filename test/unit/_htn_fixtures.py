"""Shared inputs of the HTN unit tests: a small observation (blobs + S) and a planner on the
in-process geometry."""

from __future__ import annotations

import numpy as np

from dual_arm_htn.config import load_puzzle, load_world
from dual_arm_htn.htn import State
from dual_arm_htn.htn.geometry import MotionResult
from dual_arm_htn.htn.local_geometry import LocalGeometry

PUZZLE = load_puzzle()
WORLD = load_world()
HOME = {a: WORLD["arms"][a]["home"] for a in ("picker", "catcher")}
AREA = 0.0018  # m^2, about a piece's footprint


def blob(i, colour, x, y, yaw=0.0, isolation=0.10):
    """A Blob-like dict."""
    return dict(
        id=str(i), colour=colour, position=(x, y, 0.70), yaw=yaw, area=AREA, isolation=isolation
    )


def observation(blobs, rows):
    """S as a LabeledMatrix-like dict from {blob id: {shape: similarity}} over all shapes."""
    cols = PUZZLE.shape_names
    S = np.zeros((len(rows), len(cols)))
    for i, (_b, vals) in enumerate(rows.items()):
        for shape, v in vals.items():
            S[i, cols.index(shape)] = v
    return dict(rows=list(rows), cols=cols, data=S.ravel())


def three_pieces(isolation_2=0.10):
    """Four pieces (complete colour blocks, so that P is doubly stochastic): 1 and 2 a clearly seen
    blue circle and ellipse, 3 and 4 yellow pieces the ceiling view cannot tell apart."""
    blobs = [
        blob(1, "blue", 0.35, 0.15, 0.2),
        blob(2, "blue", 0.55, 0.25, isolation=isolation_2),
        blob(3, "yellow", 0.65, 0.12, 0.5),
        blob(4, "yellow", 0.42, 0.33, 0.1),
    ]
    rows = {
        "1": dict(circle=0.95, ellipse=0.05),
        "2": dict(circle=0.05, ellipse=0.95),
        "3": dict(pentagon=0.62, sector=0.55),
        "4": dict(pentagon=0.55, sector=0.60),
    }
    return State.from_observation(blobs, observation(blobs, rows), HOME)


class ScriptedGeometry(LocalGeometry):
    """LocalGeometry whose joint-space plans are refused when ``refuse(arm, start, goal)`` says so
    (a stand-in for a collision the straight-line model would not produce on demand)."""

    def __init__(self, refuse):
        super().__init__(WORLD)
        self.refuse = refuse
        self.log = []

    def plan(self, arm, start, goal=None, goal_poses=None, other_joints=None):
        self.log.append((arm, tuple(start), None if goal is None else tuple(goal)))
        why = self.refuse(arm, np.asarray(start), None if goal is None else np.asarray(goal))
        if why:
            return self._fail(arm, why)
        return super().plan(arm, start, goal, goal_poses, other_joints)

    @staticmethod
    def _fail(arm, why):
        return MotionResult(False, f"motion/plan {arm}: {why}")


def at_home(q, arm):
    """True when 7 joints equal the arm's home."""
    return q is not None and np.allclose(q, HOME[arm], atol=1e-6)


def presenting(planner, state, shape="square"):
    """``state`` with the catcher presenting ``shape``'s cavity (its joints by IK from home)."""
    pose, _ = planner.poses.show_cavity(shape)
    state.joints["catcher"] = planner.geometry.ik(
        "catcher", pose, HOME["catcher"], HOME["picker"]
    ).joints
    state.at["catcher"] = ("show-cavity", shape)
    return state
