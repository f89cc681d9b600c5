"""The domain of paper §V: operators (§V-B) and the methods m1..m18 of Fig. 3, plus m19..m22.

Task hierarchy for one piece (methods tried in order, cheapest first)::

    piece_handled(b)     m1  grasped(b), inserted(b, argmax P[b,:])
    grasped(b)           m2  (empty: holding b)
                         m3  isolated(b), tool_ready(), robot_at(picker, (pre-grasp, b)), pick(b)
    isolated(b)          m4  (empty: isolation >= isolation_min)
                         m5  robot_at(picker, (push-stage, b, 0)), push(b)
    robot_at(arm, p)     m6  (empty: at[arm] = p)
                         m7  move_j_one(arm, p)
                         m8  move_j_one(arm, home), move_j_one(arm, p)
                         m21 move_j_both(arm -> p, other arm -> home)     (extra: the other arm is
                         m22 robots_at(home, home), robot_at(arm, p)       in the way)
    tool_ready()         m9  (empty: gripper open and empty)
                         m10 open_tool()  (Fig. 3 writes close_tool: with this gripper, closing grasps,
                                           so "ready" means open)
                         m11 find_location(x, y), robot_at(picker, (above-location, x, y)), release(h)
    inserted(b, s)       m12 ready_to_insert(b, s), insert(b, s)
    ready_to_insert(b,s) m13 verified(b, s), robots_at((pre-ungrasp, insert-pose, s), (show-cavity, s))
    verified(b, s)       m14 (empty: S[b,s] > min_sim, H(P[b,:]) < max_ent, argmax P[b,:] = s)
                         m15 robot_at(picker, close-look), examine(b, s)
    robots_at(p1, p2)    m16 (empty: both there)
                         m17 move_j_both(p1, p2)
                         m18 move_j_both(home, home), move_j_both(p1, p2)
                         m19 robot_at(catcher, p2), robot_at(picker, p1)   (one arm at a time)
                         m20 robot_at(picker, p1), robot_at(catcher, p2)

Every "exists motion plan" is a geometry call (:mod:`.realise`) whose duration is the operator's
cost, unless the options make the planning symbolic (strategy C): then steps carry their motion spec
and are realised at execution time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from dual_arm_htn.htn.engine import Domain
from dual_arm_htn.htn.geometry import Geometry, Pose, ScenePiece
from dual_arm_htn.htn.plan import Step
from dual_arm_htn.htn.poses import Poses, yaw_options
from dual_arm_htn.htn.realise import run_spec
from dual_arm_htn.htn.state import HOME, PoseId, State, moved, pose_text
from dual_arm_htn.perception.belief import ScalingError
from dual_arm_htn.transforms import yaw_quat

CLOSE_LOOK: PoseId = ("close-look",)


@dataclass(frozen=True)
class Options:
    """How a strategy uses the domain.

    :param geometric: call the geometry while planning (D, E, F); False: symbolic steps (C, A, B).
    :param dual_arm: the dual-arm methods m17/m18 may be used.
    :param home_between: an arm goes to a pose only from home (A, B, C: "home frequently").
    :param examine: ``"needed"`` (m14 test of §IV), ``"always"`` or ``"never"``.
    """

    geometric: bool = True
    dual_arm: bool = True
    home_between: bool = False
    examine: str = "needed"


def examination_passes(
    state_or_belief, blob: str, shape: str, min_sim: float, max_ent: float
) -> Tuple[bool, str]:
    """The examine test of §V-B: S[blob, shape] > min_sim, normalised entropy of P[blob,:] < max_ent
    and argmax P[blob,:] = shape. Returns (passes, why not)."""
    belief = getattr(state_or_belief, "belief", state_or_belief)
    if blob not in belief.rows or shape not in belief.cols:
        return False, f"blob {blob} or shape {shape} not in the belief"
    s = belief.s(blob, shape)
    h = belief.entropy(blob)
    best = belief.best(blob)
    if best != shape:
        return False, f"argmax P[{blob}] = {best}, not {shape}"
    if not s > min_sim:
        return False, f"S[{blob},{shape}] = {s:.2f} <= min_sim {min_sim}"
    if not h < max_ent:
        return False, f"H(P[{blob}]) = {h:.2f} >= max_ent {max_ent}"
    return True, ""


class HtnDomain:
    """Operators and methods bound to one planner's poses, geometry and thresholds.

    :param cfg: the :class:`~dual_arm_htn.htn.strategies.HtnConfig`.
    :param poses: pose ids -> targets.
    :param geometry: the (memoised) geometry; unused when ``options.geometric`` is False.
    :param options: the strategy's :class:`Options`.
    """

    def __init__(self, cfg, poses: Poses, geometry: Optional[Geometry], options: Options):
        self.cfg, self.poses, self.geometry, self.options = cfg, poses, geometry, options
        self.domain = Domain()
        d = self.domain
        for name in (
            "move_j_one",
            "move_j_both",
            "push",
            "pick",
            "insert",
            "examine",
            "open_tool",
            "close_tool",
            "find_location",
            "release",
        ):
            d.operator(name, getattr(self, "op_" + name))
        d.method("piece_handled", "m1", self.m1)
        d.method("grasped", "m2", self.m2)
        d.method("grasped", "m3", self.m3)
        d.method("isolated", "m4", self.m4)
        d.method("isolated", "m5", self.m5)
        d.method("robot_at", "m6", self.m6)
        d.method("robot_at", "m7", self.m7)
        d.method("robot_at", "m8", self.m8)
        d.method("robot_at", "m21", self.m21)
        d.method("robot_at", "m22", self.m22)
        d.method("tool_ready", "m9", self.m9)
        d.method("tool_ready", "m10", self.m10)
        d.method("tool_ready", "m11", self.m11)
        d.method("inserted", "m12", self.m12)
        d.method("ready_to_insert", "m13", self.m13)
        d.method("verified", "m14", self.m14)
        d.method("verified", "m15", self.m15)
        d.method("robots_at", "m16", self.m16)
        d.method("robots_at", "m17", self.m17)
        d.method("robots_at", "m18", self.m18)
        d.method("robots_at", "m19", self.m19)
        d.method("robots_at", "m20", self.m20)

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

    def op_push(self, state: State, blob: str):
        """Push a piece away from its nearest neighbour. Pre: at[picker] = (push-stage, blob, 0)."""
        if state.at.get("picker") != ("push-stage", blob, 0):
            return "picker not at push-stage 0"
        if state.holding is not None:
            return f"holding {state.holding}"
        stages, direction, dist = self.poses.push_plan(state, blob)

        def effect(s: State):
            obj = s.objects[blob]
            est_old = {b: _est_isolation(s, b) for b in s.objects}
            new_pos = (
                obj.position[0] + direction[0] * dist,
                obj.position[1] + direction[1] * dist,
                obj.position[2],
            )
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

        spec = {"kind": "sequence", "arm": "picker", "items": [("cart", stages[1:], False)]}
        return self._apply(state, "push", (blob,), "picker", spec, effect)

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
        if state.tool_status == "open":
            return "gripper already open"
        if state.holding is not None:
            return f"holding {state.holding}: use release"

        def effect(s: State):
            s.tool_status = "open"

        return self._apply(
            state,
            "open_tool",
            (),
            "",
            {"kind": "sequence", "arm": "picker", "items": [("gripper", "open")]},
            effect,
        )

    def op_close_tool(self, state: State):
        """Close the gripper (nothing between the fingers)."""
        if state.tool_status == "closed":
            return "gripper already closed"

        def effect(s: State):
            s.tool_status = "closed"

        return self._apply(
            state,
            "close_tool",
            (),
            "",
            {"kind": "sequence", "arm": "picker", "items": [("gripper", "close")]},
            effect,
        )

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

    # ---- methods (Fig. 3) -----------------------------------------------------------------------
    def m1(self, state: State, blob: str):
        """piece_handled(b) -> grasped(b), inserted(b, argmax P[b,:])."""
        if blob not in state.belief.rows:
            return f"blob {blob} has no belief row"
        if blob not in state.objects:
            return f"blob {blob} unknown"
        return [("grasped", blob), ("inserted", blob, state.best_shape(blob))]

    def m2(self, state: State, blob: str):
        """grasped(b): empty when holding b."""
        return [] if state.holding == blob else f"not holding {blob}"

    def m3(self, state: State, blob: str):
        """grasped(b) -> isolated, tool_ready, robot_at(pre-grasp), pick."""
        return [
            ("isolated", blob),
            ("tool_ready",),
            ("robot_at", "picker", ("pre-grasp", blob)),
            ("pick", blob),
        ]

    def m4(self, state: State, blob: str):
        """isolated(b): empty when the piece is far enough from the others for the fingers."""
        iso = state.objects[blob].isolation
        if iso >= self.cfg.isolation_min:
            return []
        return f"isolation {iso:.3f} m < {self.cfg.isolation_min} m"

    def m5(self, state: State, blob: str):
        """isolated(b) -> robot_at(push-stage 0), push(b) (only for a piece that is not isolated)."""
        if state.objects[blob].isolation >= self.cfg.isolation_min:
            return "already isolated"
        return [("robot_at", "picker", ("push-stage", blob, 0)), ("push", blob)]

    def m6(self, state: State, arm: str, pid: PoseId):
        """robot_at: empty when already there."""
        return [] if state.at.get(arm) == pid else f"{arm} at {pose_text(state.at.get(arm, ()))}"

    def _other_in_the_way(self, state: State, arm: str, pid: PoseId) -> str:
        """Strategies that check no geometry (home_between) move an arm to a pose only while the other
        is home -- except the picker's insertion pose, which needs the catcher presenting the cavity.
        """
        if not self.options.home_between or pid == HOME or pid[0] == "pre-ungrasp":
            return ""
        other = state.other(arm)
        return (
            ""
            if state.at.get(other) == HOME
            else f"strategy moves an arm only while the {other} is home"
        )

    def m7(self, state: State, arm: str, pid: PoseId):
        """robot_at -> move_j_one(pose)."""
        if self.options.home_between and state.at.get(arm) != HOME and pid != HOME:
            return "strategy moves an arm to a pose only from home"
        return self._other_in_the_way(state, arm, pid) or [("move_j_one", arm, pid)]

    def m8(self, state: State, arm: str, pid: PoseId):
        """robot_at -> move_j_one(home), move_j_one(pose)."""
        if state.at.get(arm) == HOME or pid == HOME:
            return "already at home / going home"
        return self._other_in_the_way(state, arm, pid) or [
            ("move_j_one", arm, HOME),
            ("move_j_one", arm, pid),
        ]

    def m21(self, state: State, arm: str, pid: PoseId):
        """robot_at -> move_j_both: the arm to the pose while the other goes home (extra: the other
        arm is in the way, e.g. the catcher still presenting a cavity over the table)."""
        other = state.other(arm)
        if not self.options.dual_arm:
            return "strategy moves one arm at a time"
        if state.at.get(other) == HOME or state.at.get(arm) == pid:
            return f"{other} already home"
        p1, p2 = (pid, HOME) if arm == "picker" else (HOME, pid)
        return [("move_j_both", p1, p2)]

    def m22(self, state: State, arm: str, pid: PoseId):
        """robot_at -> robots_at(home, home), robot_at(arm, pose) (extra: both arms home first, by
        m16..m20, then the arm alone)."""
        other = state.other(arm)
        if pid == HOME:
            # Sending both home to send one home would decompose into itself (robots_at -> m19 ->
            # robot_at(arm, home) -> m22 ...).
            return "going home"
        if state.at.get(other) == HOME:
            return f"{other} already home"
        return [("robots_at", HOME, HOME), ("robot_at", arm, pid)]

    def m9(self, state: State):
        """tool_ready: empty when the gripper is open and empty."""
        if state.holding is None and state.tool_status == "open":
            return []
        return f"gripper {state.tool_status}, holding {state.holding}"

    def m10(self, state: State):
        """tool_ready -> open_tool (empty gripper closed)."""
        if state.holding is not None:
            return f"holding {state.holding}"
        return [("open_tool",)]

    def m11(self, state: State):
        """tool_ready -> find_location, robot_at(found), release(held)."""
        if state.holding is None:
            return "nothing to put down"
        x, y = self.poses.find_location(state)
        xm, ym = int(round(x * 1000)), int(round(y * 1000))
        return [
            ("find_location", xm, ym),
            ("robot_at", "picker", ("above-location", xm, ym)),
            ("release", state.holding),
        ]

    def m12(self, state: State, blob: str, shape: str):
        """inserted(b, s) -> ready_to_insert(b, s), insert(b, s)."""
        if shape not in state.available_shapes:
            return f"{shape} not available"
        return [("ready_to_insert", blob, shape), ("insert", blob, shape)]

    def m13(self, state: State, blob: str, shape: str):
        """ready_to_insert -> verified, robots_at(pre-ungrasp insert-pose, show-cavity)."""
        return [
            ("verified", blob, shape),
            ("robots_at", ("pre-ungrasp", "insert-pose", shape), ("show-cavity", shape)),
        ]

    def m14(self, state: State, blob: str, shape: str):
        """verified: empty when the ceiling view is certain enough (§IV) or already examined."""
        if state.verified.get(blob) == shape:
            return []
        if self.options.examine == "never":
            return []
        if self.options.examine == "always":
            return "strategy always examines"
        if blob in state.must_examine:
            return "its last insertion did not fit: the ceiling's pose of it is wrong"
        ok, why = examination_passes(state, blob, shape, self.cfg.min_sim, self.cfg.max_ent)
        return [] if ok else why

    def m15(self, state: State, blob: str, shape: str):
        """verified -> robot_at(close-look), examine."""
        return [("robot_at", "picker", CLOSE_LOOK), ("examine", blob, shape)]

    def m16(self, state: State, p1: PoseId, p2: PoseId):
        """robots_at: empty when both arms are there."""
        if state.at.get("picker") == p1 and state.at.get("catcher") == p2:
            return []
        return "arms not there"

    def m17(self, state: State, p1: PoseId, p2: PoseId):
        """robots_at -> move_j_both(p1, p2)."""
        if not self.options.dual_arm:
            return "strategy moves one arm at a time"
        if state.at.get("picker") == p1 or state.at.get("catcher") == p2:
            return "one arm already there"
        return [("move_j_both", p1, p2)]

    def m18(self, state: State, p1: PoseId, p2: PoseId):
        """robots_at -> move_j_both(home, home), move_j_both(p1, p2)."""
        if not self.options.dual_arm:
            return "strategy moves one arm at a time"
        if state.at.get("picker") in (p1, HOME) or state.at.get("catcher") in (p2, HOME):
            return "an arm is already home or there"
        return [("move_j_both", HOME, HOME), ("move_j_both", p1, p2)]

    def m19(self, state: State, p1: PoseId, p2: PoseId):
        """robots_at -> catcher first, then the picker (one arm at a time); strategies that go home
        frequently send the picker home before the catcher moves (they check no collisions)."""
        if self.options.home_between and state.at.get("picker") not in (HOME, p1):
            return [
                ("robot_at", "picker", HOME),
                ("robot_at", "catcher", p2),
                ("robot_at", "picker", p1),
            ]
        return [("robot_at", "catcher", p2), ("robot_at", "picker", p1)]

    def m20(self, state: State, p1: PoseId, p2: PoseId):
        """robots_at -> picker first, then the catcher."""
        return [("robot_at", "picker", p1), ("robot_at", "catcher", p2)]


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


__all__ = ["HtnDomain", "Options", "examination_passes", "CLOSE_LOOK", "yaw_options"]
