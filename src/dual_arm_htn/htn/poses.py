"""Symbolic pose ids -> tool poses or joints: where each arm goes for each step of the domain.

Pose ids (tuples):

- ``("home",)``: the arm's home joints (config/world.yaml);
- ``("pre-grasp", blob)`` / ``("post-grasp", blob)``: picker tool z down, TCP ``table_approach``
  above the piece's mid-height over its centre, tool x along the piece x (rotated by a multiple of
  the shape's symmetry, nearest to ``grasp_yaw``);
- ``("push-stage", blob, k)``, k = 0..3: the push (above behind the piece, down, along the push
  direction, then back along it and up, out of the camera's line to the piece);
- ``("close-look",)``: picker tool z UP at world.yaml close_look;
- ``("show-cavity", shape)``: the catcher's tool (sphere centre) pose that puts the shape's cavity at
  world.yaml show_cavity with its normal straight up (rotation about the normal chosen once per shape
  for reachability);
- ``("pre-ungrasp", "insert-pose", shape)``: picker tool z down, the held piece's base ``approach``
  above the cavity opening, tool x along the cavity x (modulo the symmetry);
- ``("post-insert", shape)``: the same pose, after the insertion;
- ``("above-location", x_mm, y_mm)``: ``approach`` above a free spot of the table (put-down);
- ``("aside", percent)``: ``percent`` of the arm's straight joint-space way from where it is (in
  the state) to home: out of the other arm's way without going all the way home;
- ``("towards-cavity", shape, percent)``: ``percent`` of the catcher's straight joint-space way from
  where it is to its joints presenting ``shape`` (:meth:`Poses.show_cavity_joints`): most of the
  way to the cavity while the full presentation would be in the picker's way.
"""

from __future__ import annotations

import math
import threading
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import Puzzle
from dual_arm_htn.htn.cover import Cover
from dual_arm_htn.htn.geometry import Geometry, Pose
from dual_arm_htn.htn.state import Obj, PoseId, State
from dual_arm_htn.transforms import quat_tuple, rot_z

#: Rotation of a held piece in the picker's tool frame (tool z down, piece z up, x shared).
HELD_IN_TOOL = np.diag([1.0, -1.0, -1.0])


def wrap(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


#: Distance from the TCP to the outer face of a finger along the tool x axis (m): the open fingers
#: of urdf/dual_arm_setup.urdf stand at +-0.046 m and are 0.012 m thick.
FINGER_REACH = 0.052
#: The fingers' centres along the tool x axis (m) and the clearance kept from a piece's outline
#: (half a finger's 12 mm thickness and a few millimetres of the outline's uncertainty).
FINGER_OFFSET = 0.046
FINGER_CLEARANCE = 0.012
#: Gap between the leading finger and the piece's outline where the push's descent ends (m).
PUSH_GAP = 0.015
#: Radius of the arc that joins the push's descent to its stroke (m), below ``PUSH_GAP``: the
#: finger is down at the piece's mid-height before it meets the piece, and the arm need not stop
#: at the corner (a stop and a start cost more than the arc).
PUSH_CORNER = 0.012
#: The push's exits from the stroke's end, the preferred first: (turn from straight back along the
#: push, deg; distance back, m; rise, m). Lifted straight up, the hand stays over the piece's edge
#: and hides the piece from the ceiling camera, and the arm must move away before the camera sees
#: where the push left it; which way back clears the camera's line to the piece depends on where
#: the piece lies from the picker's base and the camera (:mod:`~dual_arm_htn.htn.cover`).
PUSH_EXITS = (
    (0.0, 0.09, 0.10),
    (-30.0, 0.12, 0.10),
    (30.0, 0.12, 0.10),
    (-30.0, 0.15, 0.15),
    (30.0, 0.15, 0.15),
    (-60.0, 0.15, 0.15),
    (60.0, 0.15, 0.15),
)
#: Every exit but the straight lift leaves the piece first straight back and up by this (m): the
#: leading finger, which touches the piece's face at the stroke's end, clears the piece's top
#: before the hand turns sideways, so it does not drag the piece along.
PUSH_RELEASE = 0.02
#: Points of the descent's arc (each turns the tool's way 90 / N degrees): few enough that each is
#: one point of the motion planner's straight lines, enough that the joint path follows the arc.
ARC_POINTS = 8


def _segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance from the point ``c`` to the segment ``a``-``b`` (xy)."""
    ab = b - a
    t = float(np.clip(np.dot(c - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(a + t * ab - c))


def tool_down(p: Sequence[float], yaw: float) -> Pose:
    """Tool z pointing down (world -z), tool x at ``yaw`` about world z."""
    R = rot_z(yaw) @ HELD_IN_TOOL
    return Pose(tuple(float(v) for v in p), quat_tuple(R))


def tool_up(p: Sequence[float], yaw: float) -> Pose:
    """Tool z pointing up, tool x at ``yaw``."""
    return Pose(tuple(float(v) for v in p), quat_tuple(rot_z(yaw)))


def part_way(q: Sequence[float], goal: Sequence[float], percent) -> Tuple[float, ...]:
    """``percent`` of the straight joint-space way from ``q`` to ``goal``."""
    f = int(percent) / 100.0
    return tuple(float(a + f * (g - a)) for a, g in zip(q, goal))


def yaw_options(base: float, symmetry: int, n_any: int = 4) -> List[float]:
    """The equivalent yaws of a shape: base + k 2pi/symmetry (symmetry 0: ``n_any`` samples)."""
    n = n_any if symmetry == 0 else max(1, symmetry)
    return [wrap(base + 2 * math.pi * k / n) for k in range(n)]


class Poses:
    """Pose ids -> targets for one puzzle and set-up.

    :param puzzle: config/puzzle.yaml; :param world: config/world.yaml (dict).
    :param approach: offset above the insertion and the put-down (pre-ungrasp, above-location, m).
    :param table_approach: offset above a piece on the table: the grasp's approach and retreat and
        the push's descent and lift (m). Lower than ``approach``: each of these short straight moves
        starts and ends at rest, and its time grows with the square root of its length.
    :param grasp_yaw: preferred tool yaw of top-down grasps (rad, world z).
    :param isolation_min: isolation a grasp needs (m); pushes aim beyond it by ``push_margin``.
    :param geometry: used only to choose, once per shape, a reachable rotation of the presented
        cavity and of the insertion (IK queries); may be None (first candidate taken).
    """

    def __init__(
        self,
        puzzle: Puzzle,
        world: dict,
        approach: float = 0.10,
        grasp_yaw: float = 0.0,
        isolation_min: float = 0.05,
        push_margin: float = 0.02,
        show_cavity_yaws: Sequence[float] = (0.0, math.pi / 2, math.pi, -math.pi / 2),
        geometry: Optional[Geometry] = None,
        table_approach: Optional[float] = None,
    ):
        self.puzzle, self.world = puzzle, world
        self.approach, self.grasp_yaw = approach, grasp_yaw
        self.table_approach = approach if table_approach is None else table_approach
        self.isolation_min, self.push_margin = isolation_min, push_margin
        self.show_cavity_yaws = tuple(show_cavity_yaws)
        self.geometry = geometry
        self.home = {
            a: tuple(float(v) for v in world["arms"][a]["home"]) for a in ("picker", "catcher")
        }
        self.top = float(world["table"]["top_z"])
        self.h = puzzle.height
        self._cavity: Dict[str, Tuple[Pose, float]] = {}
        self._insert: Dict[str, float] = {}
        self._lock = threading.Lock()
        #: What the arms would hide from the ceiling camera (a push's exit is chosen with it).
        self.cover = Cover(world)

    # ---- table poses -------------------------------------------------------------------------
    def _base_z(self, obj: Obj) -> float:
        return obj.position[2] if obj.position[2] > 0.3 else self.top

    def grasp_yaw_of(self, obj: Obj, shape: str) -> float:
        """Tool yaw for grasping ``obj`` as ``shape``: the symmetric equivalent nearest ``grasp_yaw``."""
        sym = self.puzzle.shapes[shape].symmetry if shape in self.puzzle.shapes else 1
        if sym == 0:
            return self.grasp_yaw
        return min(yaw_options(obj.yaw_as(shape), sym), key=lambda y: abs(wrap(y - self.grasp_yaw)))

    def grasp(self, obj: Obj, shape: str) -> Pose:
        """TCP at the piece's mid-height over its centre."""
        x, y, _ = obj.position
        return tool_down((x, y, self._base_z(obj) + self.h / 2), self.grasp_yaw_of(obj, shape))

    def pre_grasp(self, obj: Obj, shape: str) -> Pose:
        """``table_approach`` above :meth:`grasp`."""
        x, y, _ = obj.position
        z = self._base_z(obj) + self.h / 2 + self.table_approach
        return tool_down((x, y, z), self.grasp_yaw_of(obj, shape))

    def push_plan(self, state: State, blob: str) -> Tuple[List[Pose], np.ndarray, float]:
        """The 4 push stages, the push direction (unit xy) and the distance the piece moves (m).

        The piece is pushed SIDEWAYS to the line joining it to its nearest neighbour: the gap
        between the two is too narrow for a finger (that is why it must be pushed), so the pusher
        cannot get between them to push the piece straight away. Of the two sideways directions the
        one whose end point is farther from every other piece (and the table's edges) is taken. The
        tool's x axis points along the push, so the leading finger meets the piece's side at the
        piece's mid-height, ``PUSH_GAP`` after the descent; the piece then moves until its centre is
        far enough from the neighbour's for ``isolation_min`` plus ``push_margin`` of clearance. The
        last stage is the preferred exit (:meth:`push_exits`).
        """
        obj = state.objects[blob]
        p = np.array(obj.position[:2])
        others = [o for b, o in state.objects.items() if b != blob and b != state.holding]
        if not others:
            direction, dist = np.array([1.0, 0.0]), self.push_margin
        else:
            near = min(
                others, key=lambda o: np.linalg.norm(np.array(o.position[:2]) - p) - o.radius
            )
            d = p - np.array(near.position[:2])
            c_now = float(np.linalg.norm(d))
            away = d / c_now if c_now > 1e-6 else np.array([1.0, 0.0])
            # Centre distance at which the outlines are isolation_min (+ margin) apart.
            c_need = obj.radius + near.radius + self.isolation_min + self.push_margin
            dist = math.sqrt(max(0.0, c_need**2 - c_now**2)) + self.push_margin
            side = np.array([-away[1], away[0]])
            (cx, cy), (sx, sy) = self.world["table"]["center"], self.world["table"]["size"]

            def room(u: np.ndarray, d: float = dist) -> float:
                """Room at the push's end: the piece's outline to the nearest other outline or
                to the table's edge (m)."""
                end = p + u * d
                edge = min(
                    end[0] - (cx - sx / 2),
                    (cx + sx / 2) - end[0],
                    end[1] - max(cy, 0.0),
                    (cy + sy / 2) - end[1],
                )
                clear = min(
                    np.linalg.norm(np.array(o.position[:2]) - end) - o.radius for o in others
                )
                return min(edge, clear - obj.radius)

            direction = max((side, -side), key=room)
            if room(direction) < self.isolation_min:
                # Both sideways pushes end beside another piece (a crowded row: the push would
                # make a piece that is not isolated, or two that touch and look like one blob):
                # the direction and distance whose end has the most room, with the fingers and
                # the piece clear of every other piece all the way.
                direction, dist = self._roomiest_push(obj, others, room)
        z = self._base_z(obj) + self.h / 2
        yaw = math.atan2(direction[1], direction[0])
        # The leading finger's front is FINGER_REACH ahead of the TCP along tool x.
        behind = p - direction * (obj.radius + FINGER_REACH + PUSH_GAP)
        ahead = behind + direction * (PUSH_GAP + dist)
        stages = [
            tool_down((*behind, z + self.table_approach), yaw),
            tool_down((*behind, z), yaw),
            tool_down((*ahead, z), yaw),
        ]
        return stages + self.push_exits(stages[2], direction)[:1], direction, dist

    def push_exits(self, end: Pose, direction: np.ndarray) -> List[Pose]:
        """The exits of :data:`PUSH_EXITS` from the stroke's ``end``, then the straight lift by
        ``table_approach`` (the shortest, which hides the piece)."""
        out = []
        x, y, z = end.position
        back_along = -np.array([direction[0], direction[1], 0.0])
        for turn, back, rise in PUSH_EXITS:
            u = rot_z(math.radians(turn)) @ back_along
            out.append(Pose((x + back * u[0], y + back * u[1], z + rise), end.orientation))
        return out + [Pose((x, y, z + self.table_approach), end.orientation)]

    def push_path(self, stages: Sequence[Pose], exit: Optional[Pose] = None) -> List[Pose]:
        """The tool's way through the push from stage 0 (:meth:`push_plan`): down, through an arc
        of radius ``PUSH_CORNER`` into the stroke (the corner is cut only where the finger is
        still ``PUSH_GAP`` - ``PUSH_CORNER`` short of the piece and above its mid-height), along
        the push, then ``exit`` (default: stage 3). An exit back is a turn back: the arm stops
        at the stroke's end."""
        top, low, end = (np.array(s.position, dtype=float) for s in stages[:3])
        down = low - top
        ahead = end - low
        r = min(PUSH_CORNER, 0.5 * float(np.linalg.norm(down)), 0.5 * float(np.linalg.norm(ahead)))
        u, v = -down / np.linalg.norm(down), ahead / np.linalg.norm(ahead)
        rot = stages[1].orientation
        arc = []
        for k in range(ARC_POINTS + 1):
            a = 0.5 * math.pi * k / ARC_POINTS
            # Centre at low + r (u + v); from it, -v at the arc's start and -u at its end.
            c = low + r * (u + v)
            arc.append(
                Pose(tuple(float(x) for x in c - r * (math.cos(a) * v + math.sin(a) * u)), rot)
            )
        out = stages[3] if exit is None else exit
        release = []
        if np.linalg.norm(np.array(out.position[:2]) - end[:2]) > 1e-6:
            back = -ahead / np.linalg.norm(ahead)
            release = [Pose(tuple(float(x) for x in end + PUSH_RELEASE * (back + [0, 0, 1])), rot)]
        return arc + [stages[2]] + release + [out]

    def push_helps(self, state: State, blob: str) -> bool:
        """Whether a push (:meth:`push_plan`) can give the piece more room than it has."""
        return self.push_plan(state, blob)[2] > 0.0

    def _roomiest_push(self, obj: Obj, others: List[Obj], room) -> Tuple[np.ndarray, float]:
        """Of pushes every 15 degrees over 3..16 cm, the one whose end has the most room (up to
        ``isolation_min`` plus ``push_margin``; then the shortest), among those whose fingers
        (at the TCP +- the finger offset along the push) and piece sweep past every other piece;
        distance 0 when there is none (no push can help: the piece is to be grasped as it lies).
        """
        p = np.array(obj.position[:2])
        want = self.isolation_min + self.push_margin
        best, best_key = (np.array([1.0, 0.0]), 0.0), None
        for k in range(24):
            a = 2 * math.pi * k / 24
            u = np.array([math.cos(a), math.sin(a)])
            start = p - u * (obj.radius + FINGER_REACH + PUSH_GAP)
            for d in np.arange(0.03, 0.165, 0.01):
                if not self._push_clear(obj, others, u, start, float(d)):
                    break  # a longer push of this direction sweeps into the same piece
                key = (min(room(u, float(d)), want), -float(d))
                if best_key is None or key > best_key:
                    best, best_key = (u, float(d)), key
        if best_key is None or best_key[0] <= min(room(best[0], 0.0), want) + 1e-3:
            return np.array([1.0, 0.0]), 0.0
        return best

    @staticmethod
    def _push_clear(obj: Obj, others: List[Obj], u: np.ndarray, start, d: float) -> bool:
        """Whether a push of ``obj`` along ``u`` by ``d`` with the TCP from ``start`` keeps both
        fingers (at +-``FINGER_OFFSET`` along ``u``) and the piece clear of every other piece."""
        p = np.array(obj.position[:2])
        for o in others:
            c, r = np.array(o.position[:2]), o.radius + FINGER_CLEARANCE
            for off in (-FINGER_OFFSET, FINGER_OFFSET):
                a = start + u * off
                if _segment_distance(a, a + u * (d + PUSH_GAP), c) < r:
                    return False
            if _segment_distance(p, p + u * d, c) < r + obj.radius - FINGER_CLEARANCE:
                return False
        return True

    def find_location(self, state: State) -> Tuple[float, float]:
        """A free spot of the table on the picker's half: the grid point farthest from every other
        piece (centres), away from the edges."""
        (cx, cy), (sx, sy) = self.world["table"]["center"], self.world["table"]["size"]
        others = [np.array(o.position[:2]) for b, o in state.objects.items() if b != state.holding]
        best, best_d = (cx, cy + sy / 4), -1.0
        for x in np.arange(cx - sx / 2 + 0.12, cx + sx / 2 - 0.11, 0.04):
            for y in np.arange(max(cy, 0.0) + 0.10, cy + sy / 2 - 0.09, 0.04):
                d = min((np.linalg.norm(np.array([x, y]) - o) for o in others), default=1.0)
                if d > best_d + 1e-9:
                    best, best_d = (float(x), float(y)), d
        return round(best[0], 3), round(best[1], 3)

    def put_down(self, x: float, y: float) -> Pose:
        """TCP where the held piece's base touches the table at (x, y)."""
        return tool_down((x, y, self.top + self.h / 2 + 0.002), self.grasp_yaw)

    # ---- the close look and the sphere ---------------------------------------------------------
    def close_look(self) -> Pose:
        """Picker tool z up at world.yaml close_look."""
        return tool_up(self.world["close_look"]["position"], self.grasp_yaw)

    def show_cavity(self, shape: str) -> Tuple[Pose, float]:
        """Catcher tool pose presenting ``shape``'s cavity, and the cavity x axis yaw in the world."""
        with self._lock:
            if shape in self._cavity:
                return self._cavity[shape]
        cav = self.puzzle.cavities[shape]
        Tc = np.eye(4)
        Tc[:3, :3], Tc[:3, 3] = cav.rotation, cav.position
        target = np.array(self.world["show_cavity"]["position"], dtype=float)
        choice = None
        for psi in self.show_cavity_yaws:
            Tw = np.eye(4)
            Tw[:3, :3], Tw[:3, 3] = rot_z(psi), target
            pose = Pose.from_matrix(Tw @ np.linalg.inv(Tc))
            if choice is None:
                choice = (pose, psi)
            if self.geometry is None:
                break
            if self.geometry.ik("catcher", pose, self.home["catcher"], self.home["picker"]).success:
                choice = (pose, psi)
                break
        with self._lock:
            self._cavity[shape] = choice
        return choice

    def cavity_centre(self) -> np.ndarray:
        """World position of the presented cavity's opening centre."""
        return np.array(self.world["show_cavity"]["position"], dtype=float)

    def insert_pose(self, shape: str) -> Pose:
        """TCP with the held piece's base at the cavity opening, tool x along the cavity x."""
        return tool_down(self.cavity_centre() + [0, 0, self.h / 2], self._insert_yaw(shape))

    def pre_ungrasp(self, shape: str) -> Pose:
        """``approach`` above :meth:`insert_pose`."""
        return tool_down(
            self.cavity_centre() + [0, 0, self.h / 2 + self.approach], self._insert_yaw(shape)
        )

    def _insert_yaw(self, shape: str) -> float:
        with self._lock:
            if shape in self._insert:
                return self._insert[shape]
        _, psi = self.show_cavity(shape)
        opts = sorted(
            yaw_options(psi, self.puzzle.shapes[shape].symmetry),
            key=lambda y: abs(wrap(y - self.grasp_yaw)),
        )
        yaw = opts[0]
        if self.geometry is not None:
            cat = self.geometry.ik("catcher", self.show_cavity(shape)[0], self.home["catcher"])
            for y in opts:
                p = tool_down(self.cavity_centre() + [0, 0, self.h / 2 + self.approach], y)
                other = cat.joints if cat.success else None
                if self.geometry.ik("picker", p, self.home["picker"], other).success:
                    yaw = y
                    break
        with self._lock:
            self._insert[shape] = yaw
        return yaw

    def show_cavity_joints(self, shape: str, seed: Sequence[float]) -> Tuple[float, ...]:
        """The catcher's joints presenting ``shape``'s cavity, by IK from ``seed`` with the picker
        home (the presentation itself is checked where the picker inserts).

        :raises KeyError: no geometry, or no IK solution (the message says which).
        """
        if self.geometry is None:
            raise KeyError("the catcher's cavity joints need the geometry")
        ik = self.geometry.ik("catcher", self.show_cavity(shape)[0], seed, self.home["picker"])
        if not ik.success:
            raise KeyError(f"no catcher joints present the {shape} cavity: {ik.error}")
        return tuple(float(v) for v in ik.joints)

    # ---- dispatch ------------------------------------------------------------------------------
    def target(self, arm: str, pose_id: PoseId, state: State) -> Tuple[str, object]:
        """``("joints", q)`` or ``("pose", Pose)`` for an arm and a pose id.

        :raises KeyError: unknown pose id or blob.
        """
        kind = pose_id[0]
        if kind == "home":
            return "joints", self.home[arm]
        if kind == "aside":
            q = state.joints.get(arm)
            if q is None:
                raise KeyError(f"{arm}'s joints unknown for {pose_id}")
            return "joints", part_way(q, self.home[arm], pose_id[1])
        if kind == "towards-cavity":
            q = state.joints.get(arm)
            if arm != "catcher" or q is None:
                raise KeyError(f"{pose_id} is the catcher's, from known joints")
            return "joints", part_way(q, self.show_cavity_joints(pose_id[1], q), pose_id[2])
        if arm == "catcher":
            if kind == "show-cavity":
                return "pose", self.show_cavity(pose_id[1])[0]
            raise KeyError(f"no catcher pose {pose_id}")
        if kind in ("pre-grasp", "post-grasp"):
            blob = pose_id[1]
            return "pose", self.pre_grasp(state.objects[blob], state.best_shape(blob))
        if kind == "push-stage":
            return "pose", self.push_plan(state, pose_id[1])[0][int(pose_id[2])]
        if kind == "close-look":
            return "pose", self.close_look()
        if kind in ("pre-ungrasp", "post-insert"):
            return "pose", self.pre_ungrasp(pose_id[-1])
        if kind == "above-location":
            x, y = pose_id[1] / 1000.0, pose_id[2] / 1000.0
            p = self.put_down(x, y)
            return "pose", Pose((x, y, p.position[2] + self.approach), p.orientation)
        raise KeyError(f"unknown pose id {pose_id}")
