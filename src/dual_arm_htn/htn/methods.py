"""The methods of paper Fig. 3 (m1..m20) and the six this set-up adds (m21..m26), as the HTN
domain tries them: each returns its subtasks for a task, or a string saying why it does not apply.
Methods never change the state.
"""

from __future__ import annotations

from dual_arm_htn.htn.state import CLOSE_LOOK, HOME, PoseId, State, examination_passes, pose_text

#: Where m24 sends the arm in the way: half its way home.
ASIDE: PoseId = ("aside", 50)
#: How much of the catcher's straight joint way to the cavity m26 tries during the picker's
#: approach, in this order (%): the larger first (less of it left after the grasp), each refused
#: where it outlasts the picker's approach or meets the picker. In s1-s3's runs 80 % was taken
#: most often (s1's first piece: the rest of the way 2.0 s after the grasp instead of 4.55 s), 70
#: and 60 % where the picker's approach was shorter; 50 % never.
PRESENT_PERCENTS = (80, 70, 60)


class Methods:
    """The methods, bound by :class:`~dual_arm_htn.htn.domain.HtnDomain` (which sets ``cfg``,
    ``poses`` and ``options``)."""

    # ---- methods (Fig. 3) -----------------------------------------------------------------------
    def m1(self, state: State, blob: str):
        """piece_handled(b) -> grasped(b), inserted(b, argmax P[b,:])."""
        if blob not in state.belief.rows:
            return f"blob {blob} has no belief row"
        if blob not in state.objects:
            return f"blob {blob} unknown"
        return [("grasped", blob), ("inserted", blob, state.best_shape(blob))]

    def m23(self, state: State, blob: str):
        """piece_handled(b) -> isolated(b), tool_ready(), move_j_both((pre-grasp, b), (show-cavity,
        s)), pick(b), move_j_one(picker, (pre-ungrasp, insert-pose, s)), insert(b, s) with s =
        argmax P[b,:] (extra, tried before m1): the catcher presents the cavity while the picker
        approaches and picks, so that after the grasp only the picker moves (m1's insertion moves
        both arms then, m17).

        Only for a piece whose shape needs no look (m14 holds now: a close look could change the
        shape, and with it the cavity), with both arms planned together (the framework), and with
        these two motions direct: where either fails, m1 plans the piece as Fig. 3 does."""
        return self._presenting(
            state,
            blob,
            lambda s: ("move_j_both", ("pre-grasp", blob), ("show-cavity", s)),
            lambda s: ("move_j_one", "picker", ("pre-ungrasp", "insert-pose", s)),
        )

    def _presenting(self, state: State, blob: str, approach, to_cavity):
        """isolated(b), tool_ready(), approach(s), pick(b), to_cavity(s), insert(b, s) with s =
        argmax P[b,:] (m23, m25: the catcher on its way to the cavity while the picker picks), or
        why not: only for a piece whose shape needs no look, with both arms planned together."""
        if not (self.options.dual_arm and self.options.geometric):
            return "strategy moves one arm at a time"
        if state.holding is not None:
            return f"holding {state.holding}"
        if blob not in state.belief.rows or blob not in state.objects:
            return f"blob {blob} unknown"
        shape = state.best_shape(blob)
        if shape not in state.available_shapes:
            return f"{shape} not available"
        needs_look = self.m14(state, blob, shape)
        if needs_look:
            return f"its shape needs a look first ({needs_look})"
        return [
            ("isolated", blob),
            ("tool_ready",),
            approach(shape),
            ("pick", blob),
            to_cavity(shape),
            ("insert", blob, shape),
        ]

    def m25(self, state: State, blob: str):
        """piece_handled(b) -> isolated(b), tool_ready(), approached(b, s), pick(b),
        move_j_both((pre-ungrasp, insert-pose, s), (show-cavity, s)), insert(b, s) with s =
        argmax P[b,:] (extra, tried after m23 and before m1): where the presented cavity would be
        in the picker's way to the piece (m23 fails), the catcher makes most of its way to the
        cavity during the picker's approach (m26), so that after the grasp the insertion move is
        set by the picker's way again, not by the catcher's whole way from where it was.

        Under m23's conditions (a shape that needs no look, the framework), and not while the
        catcher presents a cavity: every cavity is presented with the sphere at the same spot, so
        from there the sphere would stay where m23 found it in the picker's way (and the catcher's
        way to the next cavity is short). Where it fails, m1."""
        at = state.at.get("catcher", ())
        if at and at[0] == "show-cavity":
            return f"catcher presenting the {at[1]} cavity: its sphere is where the next one's is"
        return self._presenting(
            state,
            blob,
            lambda s: ("approached", blob, s),
            lambda s: ("move_j_both", ("pre-ungrasp", "insert-pose", s), ("show-cavity", s)),
        )

    def m26(self, state: State, blob: str, shape: str, percent: int):
        """approached(b, s) -> move_j_both((pre-grasp, b), (towards-cavity, s, percent)): the
        picker to the piece while the catcher makes ``percent`` of its straight joint-space way to
        the cavity (bound once per percent of :data:`PRESENT_PERCENTS`, the largest first: the
        larger, the less of the catcher's way is left for the insertion move). The move refuses a
        part of the way that would outlast the picker's approach (so never slower than m1)."""
        if state.at.get("picker") == ("pre-grasp", blob):
            return "picker already at the piece"
        return [("move_j_both", ("pre-grasp", blob), ("towards-cavity", shape, percent))]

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
        if not self.poses.push_helps(state, blob):
            # Every push would end it nearer another piece (or sweep into one): grasp it as it lies.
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

    def m24(self, state: State, arm: str, pid: PoseId):
        """robot_at -> move_j_both: the arm to the pose while the other backs off half its way home
        (extra, tried before m21: the catcher's sphere over the piece the picker is to grasp is
        often out of the way half way home, and the way back to the next cavity is shorter)."""
        other = state.other(arm)
        if not (self.options.dual_arm and self.options.geometric):
            return "strategy moves one arm at a time"
        if pid == HOME or state.at.get(arm) == pid:
            return "going home / already there"
        if state.at.get(other) == HOME or state.at.get(other, ("",))[0] == "aside":
            return f"{other} already home or aside"
        p1, p2 = (pid, ASIDE) if arm == "picker" else (ASIDE, pid)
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
