"""The domain of paper §V: the operators (§V-B, :mod:`.operators`) and the methods m1..m18 of
Fig. 3 plus m19..m26 (:mod:`.methods`), bound here to one strategy's options.

Task hierarchy for one piece (methods tried in order, cheapest first)::

    piece_handled(b)     m23 isolated(b), tool_ready(), move_j_both((pre-grasp, b),   (extra: the
                             (show-cavity, s)), pick(b), move_j_one(picker,      catcher presents
                             (pre-ungrasp, insert-pose, s)), insert(b, s)        while the picker
                             with s = argmax P[b,:], when m14 holds now          picks)
                         m25 isolated(b), tool_ready(), approached(b, s),    (extra: the
                             pick(b), move_j_both((pre-ungrasp, insert-pose,     catcher makes
                             s), (show-cavity, s)), insert(b, s), when m14       most of its way
                             holds, m23 fails, the catcher presents no cavity    while the picker
                                                                                 picks)
                         m1  grasped(b), inserted(b, argmax P[b,:])
    approached(b, s)     m26/p move_j_both((pre-grasp, b), (towards-cavity, s, p)) for p = 80, 70,
                             60 %, the first whose part of the catcher's way is no longer than the
                             picker's approach (refused otherwise: never slower than m1)
    grasped(b)           m2  (empty: holding b)
                         m3  isolated(b), tool_ready(), robot_at(picker, (pre-grasp, b)), pick(b)
    isolated(b)          m4  (empty: isolation >= isolation_min)
                         m5  robot_at(picker, (push-stage, b, 0)), push(b)
    robot_at(arm, p)     m6  (empty: at[arm] = p)
                         m7  move_j_one(arm, p)
                         m8  move_j_one(arm, home), move_j_one(arm, p)
                         m24 move_j_both(arm -> p, other arm -> aside 50)  (extra: the other arm
                         m21 move_j_both(arm -> p, other arm -> home)      is in the way; aside:
                         m22 robots_at(home, home), robot_at(arm, p)       half its way home)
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

from dataclasses import dataclass
from functools import partial
from typing import Optional

from dual_arm_htn.htn.engine import Domain
from dual_arm_htn.htn.geometry import Geometry
from dual_arm_htn.htn.methods import PRESENT_PERCENTS, Methods
from dual_arm_htn.htn.operators import Operators
from dual_arm_htn.htn.poses import Poses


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


class HtnDomain(Operators, Methods):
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
        d.method("piece_handled", "m23", self.m23)
        d.method("piece_handled", "m25", self.m25)
        d.method("piece_handled", "m1", self.m1)
        for pct in PRESENT_PERCENTS:
            d.method("approached", f"m26/{pct}", partial(self.m26, percent=pct))
        d.method("grasped", "m2", self.m2)
        d.method("grasped", "m3", self.m3)
        d.method("isolated", "m4", self.m4)
        d.method("isolated", "m5", self.m5)
        d.method("robot_at", "m6", self.m6)
        d.method("robot_at", "m7", self.m7)
        d.method("robot_at", "m8", self.m8)
        d.method("robot_at", "m24", self.m24)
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


__all__ = ["HtnDomain", "Options"]
