"""The operators of paper §V-B (and the gripper and put-down ones Fig. 3's methods need), as the
HTN domain applies them: each checks its preconditions on the state and returns the new state and
its :class:`~dual_arm_htn.htn.plan.Step`, or a string saying why not.

An operator's motions are a spec (:mod:`.realise`): with geometric planning (strategies D-F) they are
planned now, and their duration is the operator's cost; otherwise (A-C) the step carries the spec
and is realised at execution time.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from dual_arm_htn.htn.geometry import Pose, ScenePiece
from dual_arm_htn.htn.plan import Step
from dual_arm_htn.htn.realise import run_spec
from dual_arm_htn.htn.state import CLOSE_LOOK, PoseId, State, moved, pose_text
from dual_arm_htn.perception.belief import ScalingError
from dual_arm_htn.profiles import joint_move_time
from dual_arm_htn.transforms import yaw_quat


class Operators:
    """The operators, bound by :class:`~dual_arm_htn.htn.domain.HtnDomain` (which sets ``cfg``,
    ``poses``, ``geometry`` and ``options``)."""

    # ---- scene and motions ----------------------------------------------------------------------
    def sync_scene(self, state: State) -> None:
        """Send the state's pieces (and the held one) to the geometry (memoised: only on change)."""
        pieces = [
            ScenePiece(b, "", o.colour, Pose(o.position, tuple(float(v) for v in yaw_quat(o.yaw))))
            for b, o in sorted(state.objects.items())
            if b != state.holding
        ]
        held = state.holding or ""
        colour = state.objects[held].colour if held and held in state.objects else ""
        in_tool = Pose((0.0, 0.0, self.poses.h / 2), (1.0, 0.0, 0.0, 0.0)) if held else None
        self.geometry.update_scene(pieces, held, "", colour, in_tool)

    def _apply(self, state: State, op: str, args: Tuple[str, ...], arms: str, spec: dict, effect):
        """Run (geometric) or record (symbolic) the motions of an operator, then its effects."""
        spec = dict(spec, gripper_s=self.cfg.gripper_s)
        new = state.copy()
        if self.options.geometric:
            if any(state.joints[a] is None for a in ("picker", "catcher")):
                return "joints unknown (symbolic state) in geometric planning"
            self.sync_scene(state)
            out = run_spec(spec, state.joints, self.geometry, self.cfg.gripper_s)
            if not out.success:
                return out.error
            new.joints.update(out.joints)
            step = Step(op, args, arms, out.cost, segments=out.segments, spec=spec)
        else:
            cost = 0.0
            if spec["kind"] == "move":
                cost = self.cfg.symbolic_move_s
                for a in spec["targets"]:
                    new.joints[a] = None
            elif spec["kind"] == "sequence":
                for item in spec["items"]:
                    if item[0] == "cart":
                        cost += self.cfg.symbolic_cartesian_s
                    elif item[0] == "gripper":
                        cost += self.cfg.gripper_s
                    elif item[0] == "dwell":
                        cost += float(item[1])
            step = Step(op, args, arms, cost, symbolic=spec["kind"] != "none", spec=spec)
        new.cost += step.cost
        why = effect(new)
        if why:
            return why
        return new, step

    # ---- operators (§V-B) -------------------------------------------------------------------------
    def op_move_j_one(self, state: State, arm: str, pid: PoseId):
        """Move one arm in joint space. Pre: at[arm] != pid, exists motion plan."""
        if state.at.get(arm) == pid:
            return f"{arm} already at {pose_text(pid)}"
        try:
            target = self.poses.target(arm, pid, state)
        except KeyError as e:
            return f"pose {pose_text(pid)}: {e}"

        def effect(s: State):
            s.at[arm] = pid

        return self._apply(
            state,
            "move_j_one",
            (arm, pose_text(pid)),
            arm,
            {"kind": "move", "targets": {arm: target}},
            effect,
        )

    def op_move_j_both(self, state: State, p1: PoseId, p2: PoseId):
        """Move both arms at once. Pre: at[picker] != p1, at[catcher] != p2, exists motion plan."""
        if state.at.get("picker") == p1 or state.at.get("catcher") == p2:
            return "an arm is already at its pose"
        try:
            targets = {
                "picker": self.poses.target("picker", p1, state),
                "catcher": self.poses.target("catcher", p2, state),
            }
        except KeyError as e:
            return f"pose: {e}"
        if p2[0] == "towards-cavity" and self.options.geometric:
            why = self._outlasts_approach(state, targets, p2)
            if why:
                return why

        def effect(s: State):
            s.at["picker"], s.at["catcher"] = p1, p2

        return self._apply(
            state,
            "move_j_both",
            (pose_text(p1), pose_text(p2)),
            "both",
            {"kind": "move", "targets": targets},
            effect,
        )

    def _outlasts_approach(self, state: State, targets: dict, p2: PoseId) -> str:
        """Why the catcher's part of its way to a cavity would make the two-arm move longer than
        the picker's move alone (so that handling the piece so would be slower than m1), or "".

        Judged on the rest-to-rest times of the straight joint lines, before any motion is planned
        (the picker's goal by the same IK the move then uses, memoised)."""
        kind, pose = targets["picker"]
        cat_goal = targets["catcher"][1]
        if kind == "joints":
            pick_goal = pose
        else:
            self.sync_scene(state)
            ik = self.geometry.ik("picker", pose, state.joints["picker"], cat_goal)
            if not ik.success:
                return ik.error
            pick_goal = ik.joints
        approach = joint_move_time(state.joints["picker"], pick_goal)
        part = joint_move_time(state.joints["catcher"], cat_goal)
        if part > approach + 1e-3:
            return (
                f"the catcher's {p2[2]} % of its way ({part:.2f} s) outlasts the picker's"
                f" approach ({approach:.2f} s)"
            )
        return ""

    def op_push(self, state: State, blob: str):
        """Push a piece away from its nearest neighbour. Pre: at[picker] = (push-stage, blob, 0)."""
        if state.at.get("picker") != ("push-stage", blob, 0):
            return "picker not at push-stage 0"
        if state.holding is not None:
            return f"holding {state.holding}"
        stages, direction, dist = self.poses.push_plan(state, blob)
        if dist <= 0.0:
            return "no push of it sweeps past the other pieces"
        shift = (direction[0] * dist, direction[1] * dist)

        def effect(s: State):
            obj = s.objects[blob]
            est_old = {b: _est_isolation(s, b) for b in s.objects}
            new_pos = (obj.position[0] + shift[0], obj.position[1] + shift[1], obj.position[2])
            s.objects[blob] = moved(obj, position=new_pos)
            for b, o in list(s.objects.items()):
                if b == s.holding:
                    continue
                iso_new = _est_isolation(s, b)
                if not math.isfinite(o.isolation) or not math.isfinite(iso_new):
                    continue
                # Keep the observed isolation's offset from the centre-distance estimate.
                s.objects[b] = moved(s.objects[b], isolation=o.isolation + iso_new - est_old[b])
            s.at["picker"] = ("push-stage", blob, 3)

        def push(out):
            path = self.poses.push_path(stages, out)
            spec = {"kind": "sequence", "arm": "picker", "items": [("cart", path, False)]}
            return self._apply(state, "push", (blob,), "picker", spec, effect)

        exits = self.poses.push_exits(stages[2], direction)
        if not self.options.geometric:
            return push(exits[0])
        # The first exit after which the picker hides no piece from the camera (after a push the
        # executive fills in no hidden piece as last seen: it moves the arm away to look), judged
        # at the exit's end (IK, no path: planning every exit's path cost more than the rest of
        # the push's planning), else the shortest, straight up, else the first that can be made.
        spots = [
            (
                (o.position[0] + shift[0], o.position[1] + shift[1], o.position[2])
                if b == blob
                else o.position
            )
            for b, o in state.objects.items()
            if b != state.holding
        ]
        self.sync_scene(state)
        res, passed = "no exit", []
        for out in exits[:-1]:
            if self._exit_hides(state, out, spots):
                passed.append(out)
                continue
            res = push(out)
            if not isinstance(res, str):
                return res
        for out in exits[-1:] + passed:
            res = push(out)
            if not isinstance(res, str):
                return res
        return res

    def _exit_hides(self, state: State, out: Pose, spots) -> bool:
        """Whether the picker with its tool at ``out`` (IK from where it is) would hide one of
        ``spots`` from the camera; True when no IK reaches ``out`` (it is not tried first)."""
        ik = self.geometry.ik("picker", out, state.joints["picker"], state.joints["catcher"])
        if not ik.success:
            return True
        joints = {"picker": tuple(ik.joints), "catcher": state.joints["catcher"]}
        return self.poses.cover.hides(joints, spots) is True

    def op_pick(self, state: State, blob: str):
        """Grasp a piece from the table (down, close, up). Pre: holding = none, gripper open,
        at[picker] = (pre-grasp, blob)."""
        if state.holding is not None:
            return f"holding {state.holding}"
        if state.tool_status != "open":
            return "gripper closed"
        if state.at.get("picker") != ("pre-grasp", blob):
            return "picker not at pre-grasp"
        obj = state.objects[blob]
        shape = state.best_shape(blob)
        spec = {
            "kind": "sequence",
            "arm": "picker",
            "items": [
                ("cart", [self.poses.grasp(obj, shape)], False),
                ("gripper", "close"),
                ("cart", [self.poses.pre_grasp(obj, shape)], False),
            ],
        }
        # What the grasp assumes of the piece's yaw (the executive's in-hand correction compares it
        # with the close view): the ceiling yaw of the believed shape and the tool yaw taken for it.
        spec.update(
            shape=shape, piece_yaw=obj.yaw_as(shape), grasp_yaw=self.poses.grasp_yaw_of(obj, shape)
        )

        def effect(s: State):
            s.holding, s.tool_status = blob, "closed"
            s.at["picker"] = ("post-grasp", blob)

        return self._apply(state, "pick", (blob,), "picker", spec, effect)

    def op_insert(self, state: State, blob: str, shape: str):
        """Insert the held piece (down along the normal, open, up); deletes the row and column and
        rescales. Pre: holding = blob, at[catcher] = (show-cavity, shape), at[picker] = pre-ungrasp.
        """
        if state.holding != blob:
            return f"not holding {blob}"
        if state.at.get("catcher") != ("show-cavity", shape):
            return f"catcher not showing the {shape} cavity"
        if state.at.get("picker") != ("pre-ungrasp", "insert-pose", shape):
            return "picker not at pre-ungrasp"
        spec = {
            "kind": "sequence",
            "arm": "picker",
            "items": [
                ("cart", [self.poses.insert_pose(shape)], False),
                ("gripper", "open"),
                ("cart", [self.poses.pre_ungrasp(shape)], False),
            ],
        }

        def effect(s: State):
            try:
                s.belief = s.belief.delete(row=blob, col=shape)
            except (ScalingError, KeyError) as e:
                return f"belief after inserting {blob} as {shape}: {e}"
            s.objects.pop(blob, None)
            s.holding, s.tool_status = None, "open"
            s.inserted = s.inserted + (blob,)
            s.verified.pop(blob, None)
            s.at["picker"] = ("post-insert", shape)
            return None

        return self._apply(state, "insert", (blob, shape), "picker", spec, effect)

    def op_examine(self, state: State, blob: str, shape: str):
        """Close examination (dwell, then the close view). Pre: at[picker] = close-look, holding =
        blob. In the plan it succeeds (the planner assumes the most likely shape); the executive checks
        the real view with :func:`examination_passes` and re-plans when it fails."""
        if state.at.get("picker") != CLOSE_LOOK:
            return "picker not at close-look"
        if state.holding != blob:
            return f"not holding {blob}"
        spec = {
            "kind": "sequence",
            "arm": "picker",
            "items": [("dwell", self.cfg.examine_s), ("examine", blob, shape)],
            # The tool's pose during the close look (the close view's yaw is relative to it).
            "look_pose": self.poses.close_look(),
        }

        def effect(s: State):
            s.verified[blob] = shape

        return self._apply(state, "examine", (blob, shape), "", spec, effect)

    def op_open_tool(self, state: State):
        """Open the empty gripper."""
        if state.holding is not None and state.tool_status != "open":
            return f"holding {state.holding}: use release"
        return self._tool(state, "open", "open")

    def op_close_tool(self, state: State):
        """Close the gripper (nothing between the fingers)."""
        return self._tool(state, "close", "closed")

    def _tool(self, state: State, command: str, status: str):
        """The gripper command ``command`` leaving the tool ``status``."""
        if state.tool_status == status:
            return f"gripper already {status}"

        def effect(s: State):
            s.tool_status = status

        spec = {"kind": "sequence", "arm": "picker", "items": [("gripper", command)]}
        return self._apply(state, f"{command}_tool", (), "", spec, effect)

    def op_find_location(self, state: State, x_mm: int, y_mm: int):
        """Record the free table spot chosen for a put-down (no motion)."""
        return self._apply(
            state,
            "find_location",
            (f"{x_mm / 1000:.3f}", f"{y_mm / 1000:.3f}"),
            "",
            {"kind": "none"},
            lambda s: None,
        )

    def op_release(self, state: State, blob: str):
        """Put the held piece down (down, open, up). Pre: holding = blob, at[picker] above a spot."""
        at = state.at.get("picker")
        if state.holding != blob:
            return f"not holding {blob}"
        if not at or at[0] != "above-location":
            return "picker not above a put-down spot"
        x, y = at[1] / 1000.0, at[2] / 1000.0
        down = self.poses.put_down(x, y)
        up = self.poses.target("picker", at, state)[1]
        spec = {
            "kind": "sequence",
            "arm": "picker",
            "items": [("cart", [down], False), ("gripper", "open"), ("cart", [up], False)],
        }

        def effect(s: State):
            o = s.objects[blob]
            s.objects[blob] = moved(o, position=(x, y, self.poses.top), yaw=0.0, yaws=())
            iso = _est_isolation(s, blob)
            s.objects[blob] = moved(s.objects[blob], isolation=iso)
            s.holding, s.tool_status = None, "open"

        return self._apply(state, "release", (blob,), "picker", spec, effect)


def _est_isolation(state: State, blob: str) -> float:
    """Centre distance minus estimated radii to the nearest other table piece (m)."""
    o = state.objects[blob]
    p = np.array(o.position[:2])
    ds = [
        np.linalg.norm(np.array(q.position[:2]) - p) - o.radius - q.radius
        for b, q in state.objects.items()
        if b != blob and b != state.holding
    ]
    return float(min(ds)) if ds else math.inf
