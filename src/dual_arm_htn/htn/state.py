"""The planning state of paper §V-A.

A :class:`State` holds what the HTN reasons about: the joints of both arms, the gripper, the held piece,
the pieces on the table (``objects``), the symbolic pose of each arm (``at``), the belief over
blob -> shape assignments (S and its Sinkhorn scaling P, :class:`~dual_arm_htn.perception.belief.Belief`,
whose columns are the ``available_shapes``) and the accumulated ``cost`` (expected execution seconds).

States are copied per branch (:meth:`State.copy`); the belief is immutable, so copies share it.
Nothing here imports ROS: :meth:`State.from_observation` takes the fields of ``Observe.srv``
duck-typed (the message objects or plain dicts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS, N_JOINTS, load_puzzle, load_world
from dual_arm_htn.perception.belief import Belief

#: A symbolic pose id, e.g. ("home",), ("pre-grasp", "3"), ("show-cavity", "hexagon").
PoseId = Tuple[Any, ...]
HOME: PoseId = ("home",)
UNKNOWN: PoseId = ("unknown",)
#: The picker holding a piece up to the camera for a close look.
CLOSE_LOOK: PoseId = ("close-look",)
#: Joints closer than this to home (rad, every joint) count as "at home".
HOME_TOLERANCE = 0.02


def pose_text(pose_id: PoseId) -> str:
    """A pose id as text: ``("show-cavity", "hexagon")`` -> ``"show-cavity hexagon"``."""
    return " ".join(str(p) for p in pose_id)


@dataclass(frozen=True)
class Obj:
    """A piece on the table as the planner believes it (from a blob of the ceiling view).

    :param id: blob id (text).
    :param colour: colour name of config/puzzle.yaml.
    :param position: (x, y, z) base centre in the world frame (m).
    :param yaw: in-plane orientation of the footprint about world z (rad).
    :param isolation: distance to the nearest other piece's outline (m).
    :param area: footprint area (m^2), used to estimate the piece's radius.
    :param yaws: (shape, yaw) pairs: the footprint's orientation as each candidate shape (rad); the
        best alignment of one shape says little about another's (a triangle's yaw is not a square's).
    """

    id: str
    colour: str
    position: Tuple[float, float, float]
    yaw: float = 0.0
    isolation: float = math.inf
    area: float = 0.0
    yaws: Tuple[Tuple[str, float], ...] = ()

    def yaw_as(self, shape: str) -> float:
        """The footprint's yaw if it is ``shape`` (the generic ``yaw`` when unknown)."""
        for s, y in self.yaws:
            if s == shape:
                return y
        return self.yaw

    @property
    def radius(self) -> float:
        """Radius of the circle of the footprint's area, enlarged 15 % for non-round shapes (m)."""
        return 1.15 * math.sqrt(max(self.area, 0.0) / math.pi) if self.area > 0 else 0.03


@dataclass
class State:
    """The HTN state (paper §V-A). Mutate only copies (:meth:`copy`) inside operators.

    :ivar joints: arm -> 7 joint values (rad); ``None`` when unknown (symbolic planning).
    :ivar tool_status: ``"open"`` or ``"closed"`` (the picker's gripper).
    :ivar holding: blob id of the held piece, or ``None``.
    :ivar objects: blob id -> :class:`Obj` for the pieces on the table (the held piece is kept
        here too, with its last table pose, until it is inserted or put down elsewhere).
    :ivar at: arm -> symbolic pose id.
    :ivar belief: S and P with row labels (blob ids) and column labels (``available_shapes``).
    :ivar verified: blob -> shape confirmed by a (planned) examination.
    :ivar inserted: blob ids inserted in this plan, in order.
    :ivar must_examine: blobs whose ceiling view proved wrong about their pose (a release that did
        not fit): they get a close look however certain their shape seems.
    :ivar cost: accumulated expected execution time (simulated s).
    """

    joints: Dict[str, Optional[Tuple[float, ...]]]
    tool_status: str
    holding: Optional[str]
    objects: Dict[str, Obj]
    at: Dict[str, PoseId]
    belief: Belief
    verified: Dict[str, str] = field(default_factory=dict)
    inserted: Tuple[str, ...] = ()
    must_examine: Tuple[str, ...] = ()
    cost: float = 0.0

    # ---- paper names -------------------------------------------------------------------------
    @property
    def available_shapes(self) -> Tuple[str, ...]:
        """The shapes not inserted yet, in the column order of S and P."""
        return tuple(self.belief.cols)

    @property
    def S(self) -> np.ndarray:
        """Similarity matrix (blobs x available shapes)."""
        return self.belief.S

    @property
    def P(self) -> np.ndarray:
        """Assignment probabilities (Sinkhorn scaling of S)."""
        return self.belief.P

    def copy(self) -> "State":
        """A copy for a new branch (dicts copied; immutable belief and objects shared)."""
        return State(
            joints=dict(self.joints),
            tool_status=self.tool_status,
            holding=self.holding,
            objects=dict(self.objects),
            at=dict(self.at),
            belief=self.belief,
            verified=dict(self.verified),
            must_examine=self.must_examine,
            inserted=self.inserted,
            cost=self.cost,
        )

    # ---- queries -----------------------------------------------------------------------------
    def pieces(self) -> Tuple[str, ...]:
        """Blob ids still to insert (rows of the belief that have a table object), sorted."""
        return tuple(sorted((b for b in self.belief.rows if b in self.objects), key=_blob_key))

    def best_shape(self, blob: str) -> str:
        """The most likely shape of a blob: argmax of its P row."""
        return str(self.belief.best(blob))

    def entropy(self, blob: str) -> float:
        """Normalised entropy of the blob's P row over its colour."""
        return float(self.belief.entropy(blob))

    def similarity(self, blob: str, shape: str) -> float:
        """S[blob, shape]."""
        return float(self.belief.s(blob, shape))

    def other(self, arm: str) -> str:
        """The other arm's name."""
        return "catcher" if arm == "picker" else "picker"

    # ---- construction ------------------------------------------------------------------------
    @classmethod
    def from_observation(
        cls,
        blobs: Iterable[Any],
        S: Any,
        joints: Mapping[str, Optional[Sequence[float]]],
        P: Any = None,
        holding: Optional[str] = None,
        tool_status: Optional[str] = None,
        at: Optional[Mapping[str, PoseId]] = None,
        home: Optional[Mapping[str, Sequence[float]]] = None,
        held_object: Optional[Obj] = None,
    ) -> "State":
        """Build the state from a ceiling observation (the fields of ``Observe.srv``) and the arms.

        :param blobs: ``dual_arm_htn/Blob`` messages or dicts with ``id, colour, position (x, y, z or
            an object with .x .y .z), yaw, area, isolation``.
        :param S: the similarity matrix: a ``LabeledMatrix`` (``rows, cols, data``) message, a dict
            with those keys, or a :class:`Belief`. Rows are blob ids, columns the available shapes.
        :param joints: arm -> 7 joints (rad), e.g. from ``joint_states``.
        :param P: accepted for symmetry with ``Observe.srv`` but not used: P is always recomputed
            from S with the one Sinkhorn implementation, so that planner and perception agree.
        :param holding: blob id held by the picker (after a re-plan with a piece in the gripper:
            its S row is the close view and it needs not be among ``blobs``).
        :param tool_status: ``"open"``/``"closed"``; default closed when holding, else open.
        :param at: arm -> pose id; default ``("home",)`` for an arm at its home joints, else
            ``("unknown",)``.
        :param home: arm -> home joints used for that default (default: config/world.yaml).
        :param held_object: table pose of the held piece (kept so that a put-down knows its colour);
            when omitted, the held blob must be among ``blobs`` or get a placeholder.
        :raises ValueError: on missing or inconsistent input (wrong joint count, unknown labels).
        """
        del P  # Recomputed from S (see above).
        objects: Dict[str, Obj] = {}
        for b in blobs:
            o = _obj(b)
            objects[o.id] = o
        belief = _belief(S)
        if holding is not None:
            holding = str(holding)
            if holding not in belief.rows:
                raise ValueError(
                    f"held blob {holding!r} has no row in S (rows: {list(belief.rows)})"
                )
            if holding not in objects:
                objects[holding] = held_object or Obj(
                    holding, _colour_guess(belief, holding), (0, 0, 0)
                )
        missing = [r for r in belief.rows if r not in objects]
        if missing:
            raise ValueError(f"S rows {missing} have no blob")
        js: Dict[str, Optional[Tuple[float, ...]]] = {}
        for arm in ARMS:
            q = joints.get(arm)
            if q is not None:
                q = tuple(float(v) for v in q)
                if len(q) != N_JOINTS or not all(math.isfinite(v) for v in q):
                    raise ValueError(f"{arm} joints: need {N_JOINTS} finite values, got {q}")
            js[arm] = q
        if home is None:
            home = {a: load_world()["arms"][a]["home"] for a in ARMS}
        at_ = {}
        for arm in ARMS:
            if at and arm in at:
                at_[arm] = tuple(at[arm])
            elif (
                js[arm] is not None
                and np.max(np.abs(np.subtract(js[arm], home[arm]))) < HOME_TOLERANCE
            ):
                at_[arm] = HOME
            else:
                at_[arm] = UNKNOWN
        if tool_status is None:
            tool_status = "closed" if holding is not None else "open"
        if tool_status not in ("open", "closed"):
            raise ValueError(f"tool_status must be 'open' or 'closed', got {tool_status!r}")
        # Blobs without a row (a colour whose shapes are all inserted) are not pieces to handle.
        return cls(js, tool_status, holding, objects, at_, belief)


def _blob_key(b: str):
    return (0, int(b), "") if str(b).lstrip("-").isdigit() else (1, 0, str(b))


def _get(o: Any, key: str, default: Any = None) -> Any:
    if isinstance(o, Mapping):
        return o.get(key, default)
    return getattr(o, key, default)


def _obj(b: Any) -> Obj:
    pos = _get(b, "position")
    if pos is None:
        raise ValueError(f"blob {b!r} has no position")
    if isinstance(pos, (list, tuple, np.ndarray)):
        xyz = tuple(float(v) for v in pos)
        if len(xyz) == 2:
            xyz = xyz + (0.0,)
    else:
        xyz = (float(pos.x), float(pos.y), float(pos.z))
    iso = _get(b, "isolation", math.inf)
    shapes, yaws = _get(b, "shapes", None), _get(b, "yaws", None)
    per_shape = (
        tuple(zip((str(s) for s in shapes), (float(y) for y in yaws))) if shapes and yaws else ()
    )
    return Obj(
        id=str(_get(b, "id")),
        colour=str(_get(b, "colour", "")),
        position=xyz,
        yaw=float(_get(b, "yaw", 0.0) or 0.0),
        isolation=float(iso) if iso is not None else math.inf,
        area=float(_get(b, "area", 0.0) or 0.0),
        yaws=per_shape,
    )


def _belief(S: Any) -> Belief:
    if isinstance(S, Belief):
        return S
    rows = [str(r) for r in _get(S, "rows")]
    cols = [str(c) for c in _get(S, "cols")]
    data = np.asarray(_get(S, "data"), dtype=float)
    if data.size != len(rows) * len(cols):
        raise ValueError(f"S has {data.size} values for {len(rows)} rows x {len(cols)} cols")
    return Belief.from_similarity(rows, cols, data.reshape(len(rows), len(cols)))


def _colour_guess(belief: Belief, blob: str) -> str:
    puzzle = load_puzzle()
    return puzzle.shapes[str(belief.best(blob))].colour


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


def moved(obj: Obj, **changes: Any) -> Obj:
    """A copy of an object with some fields changed."""
    return replace(obj, **changes)


__all__ = [
    "State",
    "Obj",
    "PoseId",
    "HOME",
    "UNKNOWN",
    "CLOSE_LOOK",
    "pose_text",
    "examination_passes",
    "moved",
]
