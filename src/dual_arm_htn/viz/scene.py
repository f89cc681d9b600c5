"""The run as RViz shows it: what the executive saw, believes, plans and does, kept up to date from
its observer calls, and turned into :class:`~dual_arm_htn.viz.markers.Marker` s on demand.

Namespaces (one per kind, each toggled on its own in RViz's MarkerArray display):

- ``pieces``, ``piece_edges``, ``piece_labels``: every observed blob as its most likely footprint
  extruded, at its estimated pose (base centre, the yaw of that shape's alignment), in its colour,
  with its id, most likely shape, that shape's probability (P, the Sinkhorn scaling of S) and the
  row's normalised entropy; below that what happened to it (examined, pushed, misfit). They are
  stamped with the observation's time (the image they come from).
- ``held``: the piece in the picker's gripper, in the ``picker_tool`` frame (RViz moves it with the
  arm through TF).
- ``cavities``, ``cavity_fill``, ``cavity_labels``: each cavity of the sphere at its pose from
  config/puzzle.yaml, in the ``catcher_tool`` frame (the sphere frame), its outline draped over the
  sphere, dark while open, filled with its piece's colour once inserted.
- ``plan``: each arm's tool path of every step of the current plan (a line strip through the forward
  kinematics of the trajectories' points); ``plan_current``: the step being executed, thick;
  ``status``: the step (``move_j_both(pre-ungrasp ..., show-cavity hexagon) 6.2 s``) and the run's
  counters.

Each section is rebuilt only when something it shows changed; unchanged sections hand back the same
marker objects, so that a converter may cache what it made of them.
"""

from __future__ import annotations

import math
import zlib
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from dual_arm_htn.config import ARMS, Puzzle, load_puzzle
from dual_arm_htn.executive.observer import PIECE_EVENTS
from dual_arm_htn.htn.registry import STRATEGIES
from dual_arm_htn.perception.belief import Belief, ScalingError
from dual_arm_htn.transforms import yaw_quat
from dual_arm_htn.viz import markers as mk
from dual_arm_htn.viz.cavities import CavityMarkers
from dual_arm_htn.viz.labels import label_levels
from dual_arm_htn.viz.markers import TEXT_RGBA, WORLD, Marker
from dual_arm_htn.wam import joint_names

#: The frame the held piece rides in (the picker's tool frame, the URDF's link name).
PICKER_TOOL = "picker_tool"
#: Path colours per arm, and the line widths (m).
ARM_RGB = {"picker": (0.15, 0.55, 1.0), "catcher": (1.0, 0.25, 0.75)}
PATH_WIDTH, CURRENT_WIDTH = 0.004, 0.012
#: Trajectory points kept per segment for a drawn path (a line strip needs no more to look smooth).
PATH_POINTS = 20
LABEL_HEIGHT, STATUS_HEIGHT = 0.025, 0.04
#: Where the status text stands (world, m): high above the table, left of the middle of the default
#: RViz view (config/dual_arm_htn.rviz) so that the longest step (a move_j_both) fits in it, and
#: below-left of the close-look pose.
STATUS_POSITION = (0.41, -0.16, 1.85)
#: An arm whose joints all move less than this (rad) over a step has no path in it (a held arm's
#: joints in a two-arm trajectory; 1 mrad is under a millimetre at the tool).
STILL = 1e-3

Fk = Callable[[str, Sequence[float]], np.ndarray]


def _get(o, key: str, default=None):
    """A field of a message or a dict."""
    if isinstance(o, Mapping):
        return o.get(key, default)
    return getattr(o, key, default)


def _xyz(p) -> Tuple[float, float, float]:
    if isinstance(p, (list, tuple, np.ndarray)):
        v = [float(x) for x in p] + [0.0] * (3 - len(p))
        return (v[0], v[1], v[2])
    return (float(p.x), float(p.y), float(p.z))


def marker_id(blob: str) -> int:
    """A blob's marker id: its number, or a stable 31-bit hash of a non-numeric id."""
    s = str(blob)
    return int(s) if s.isdigit() and int(s) < 2**31 else zlib.crc32(s.encode()) & 0x7FFFFFFF


def _belief(S) -> Optional[Belief]:
    """The belief of the rows, cols and S the executive planned with (a LabeledMatrix-like dict or
    message, a (rows, cols, S) tuple or a Belief); None when it cannot be scaled."""
    if S is None or isinstance(S, Belief):
        return S
    if isinstance(S, tuple):
        rows, cols, data = S
    else:
        rows, cols, data = _get(S, "rows"), _get(S, "cols"), _get(S, "data")
    rows, cols = [str(r) for r in rows], [str(c) for c in cols]
    data = np.asarray(data, dtype=float).reshape(len(rows), len(cols))
    try:
        return Belief.from_similarity(rows, cols, data)
    except (ScalingError, ValueError):
        return None


class RunScene:
    """The picture of one run (see the module docstring).

    :param puzzle: config/puzzle.yaml (default: loaded).
    :param fk: ``fk(arm, q) -> 4x4`` world transform of the arm's tool frame.
    :param tool_positions: ``tool_positions(arm, qs) -> (N, 3)``: the tool's positions at N
        configurations at once (the tool paths; default: ``fk`` of each).
    """

    def __init__(
        self,
        fk: Fk,
        puzzle: Optional[Puzzle] = None,
        tool_positions: Optional[Callable[[str, np.ndarray], np.ndarray]] = None,
    ):
        self.puzzle = puzzle or load_puzzle()
        self.fk = fk
        self.tool_positions = tool_positions or (
            lambda arm, qs: np.asarray([fk(arm, q)[:3, 3] for q in qs], dtype=float)
        )
        self.blobs: Dict[str, dict] = {}
        self.belief: Optional[Belief] = None
        self.observed_at = 0.0  # simulated s of the image the blobs come from
        self.held: Optional[str] = None
        self.hidden: set = set()  # blobs not on the table where the last observation saw them
        self.marks: Dict[str, List[str]] = {}
        self.inserted: Dict[str, str] = {}  # shape -> blob
        self.plan = None
        self.current: Optional[int] = None
        self.current_stamp = 0.0
        #: The run's counters as the executive counts them (pieces: blobs of the first
        #: observation; re-plans: plans abandoned at a failed step, not counted for an automaton;
        #: mistakes: known only from the final metrics, as no robot knows them during the run).
        self.counters: Dict[str, Optional[int]] = {
            "inserted": 0,
            "pieces": None,
            "replans": 0,
            "mistakes": None,
        }
        self.phase = "observing"
        self._paths: Dict[int, Dict[str, np.ndarray]] = {}  # id(step) -> arm -> (N, 3)
        self._versions: Dict[str, int] = {}
        self._built: Dict[str, Tuple[int, List[Marker]]] = {}
        self._shape_mesh: Dict[str, Tuple[np.ndarray, np.ndarray]] = {}
        self._cavity_markers = CavityMarkers(self.puzzle)
        self._kept_pieces: Dict[tuple, List[Marker]] = {}
        self._kept_held: Tuple[tuple, List[Marker]] = ((), [])
        self._best: Dict[str, Tuple[str, float, float]] = {}  # of the belief now, per blob

    # ---- what happens -----------------------------------------------------------------------------
    def _touch(self, *sections: str) -> None:
        for s in sections:
            self._versions[s] = self._versions.get(s, 0) + 1

    def observed(self, observation, belief) -> None:
        """A ceiling observation (its ``blobs``) and the S the executive planned with."""
        self.blobs = {}
        for b in _get(observation, "blobs", []) or []:
            shapes, yaws = _get(b, "shapes", None) or (), _get(b, "yaws", None) or ()
            self.blobs[str(_get(b, "id"))] = {
                "colour": str(_get(b, "colour", "")),
                "position": _xyz(_get(b, "position")),
                "yaw": float(_get(b, "yaw", 0.0) or 0.0),
                "yaws": {str(s): float(y) for s, y in zip(shapes, yaws)},
            }
        self.belief = _belief(belief)
        self._best = {}
        self.observed_at = float(_get(observation, "stamp", 0.0) or 0.0)
        if self.counters["pieces"] is None:
            self.counters["pieces"] = len(self.blobs)
        self.hidden = {b for b in self.inserted.values()} | ({self.held} if self.held else set())
        self.phase = "planning"
        self._touch("pieces", "held", "status")

    def planned(self, plan) -> None:
        """A new plan (its steps with their trajectories): draw every step's tool paths."""
        self.plan = plan
        strategy = STRATEGIES.get(str(getattr(plan, "strategy", "")).upper())
        if strategy is not None and strategy.automaton:
            self.counters["replans"] = None
        self.current = None
        self._paths = {}
        for step in plan.steps:
            self._path_of(step)
        self.phase = "executing"
        self._touch("plan", "plan_current", "status", "held")

    def step_started(self, plan, index: int, stamp: float = 0.0) -> None:
        """Step ``index`` of ``plan`` starts (``stamp``: simulated seconds now)."""
        if plan is not self.plan:
            self.planned(plan)
        self.current = int(index)
        self.current_stamp = float(stamp)
        self._touch("plan_current", "status")

    def step_finished(self, plan, index: int, ok: bool) -> None:
        """Step ``index`` ended (``ok`` False: the plan is abandoned)."""
        if not ok:
            self.phase = "re-planning"
            if self.counters["replans"] is not None:
                self.counters["replans"] += 1
            self._touch("status")

    def piece(self, blob: str, event: str) -> None:
        """Something happened to a piece (one of the observer's ``PIECE_EVENTS``)."""
        if event not in PIECE_EVENTS:
            raise ValueError(f"piece event {event!r}; known: {', '.join(PIECE_EVENTS)}")
        blob = str(blob)
        if event == "picked":
            self.held = blob
            self.hidden.add(blob)
        elif event in ("released", "inserted", "misfit"):
            if self.held == blob:
                self.held = None
            if event == "misfit" and blob in self.blobs:
                self.hidden.discard(blob)  # the observation that told it shows it on the table
            else:
                self.hidden.add(blob)  # where it lands is seen by the next observation
        if event == "misfit":
            # Seen on the table again after it was taken as inserted (its spot was hidden then).
            for shape in [s for s, b in self.inserted.items() if b == blob]:
                del self.inserted[shape]
                self.counters["inserted"] -= 1
                self._touch("cavities")
        if event == "inserted":
            shape = self._shape_of(blob)
            if shape:
                self.inserted[shape] = blob
            self.counters["inserted"] += 1
            self._touch("cavities")
        if event in ("examined", "pushed", "misfit") and event not in self.marks.get(blob, []):
            self.marks.setdefault(blob, []).append(event)
        self._touch("pieces", "held", "status")

    def finished(self, metrics: Mapping) -> None:
        """The run ended with these metrics (their counters replace the ones counted here)."""
        solved = metrics.get("inserted") == metrics.get("pieces", -1)
        self.phase = "finished" if metrics.get("completed", solved) else "stopped"
        for k in self.counters:
            if k in metrics:
                self.counters[k] = metrics[k]
        self.current = None
        self._touch("plan_current", "status")

    # ---- what it believes ---------------------------------------------------------------------
    def best(self, blob: str) -> Tuple[str, float, float]:
        """(most likely shape, its probability, the row's normalised entropy); ("", nan, nan) when
        the belief has no row for the blob."""
        b = self.belief
        if b is None or blob not in b.rows:
            return "", math.nan, math.nan
        if blob not in self._best:  # the belief changes only with an observation
            shape = str(b.best(blob))
            self._best[blob] = (shape, b.p(blob, shape), b.entropy(blob))
        return self._best[blob]

    def _shape_of(self, blob: str) -> str:
        """The shape the plan handles the blob as, else the belief's best."""
        if self.plan is not None and blob in getattr(self.plan, "shapes", {}):
            return str(self.plan.shapes[blob])
        return self.best(blob)[0]

    def _colour_of(self, blob: str, shape: str) -> str:
        if blob in self.blobs and self.blobs[blob]["colour"]:
            return self.blobs[blob]["colour"]
        return self.puzzle.shapes[shape].colour if shape in self.puzzle.shapes else ""

    # ---- the markers ----------------------------------------------------------------------------
    @property
    def version(self) -> int:
        """A number that changes whenever the picture does."""
        return sum(self._versions.values())

    def markers(self) -> List[Marker]:
        """Every marker of the picture now (unchanged sections: the same objects as last time)."""
        return [m for section in self.sections() for m in section]

    def sections(self) -> List[List[Marker]]:
        """The picture now as its sections' markers (pieces, held, cavities, plan, current step,
        status): a section that did not change is the same list as last time."""
        out: List[List[Marker]] = []
        for section, build in (
            ("pieces", self._pieces),
            ("held", self._held),
            ("cavities", self._cavities),
            ("plan", self._plan),
            ("plan_current", self._plan_current),
            ("status", self._status),
        ):
            v = self._versions.get(section, 0)
            cached = self._built.get(section)
            if cached is None or cached[0] != v:
                cached = self._built[section] = (v, build())
            out.append(cached[1])
        return out

    def _mesh(self, shape: str) -> Tuple[np.ndarray, np.ndarray]:
        """(triangles, top outline) of a shape's prism, in the piece frame (base centre)."""
        if shape not in self._shape_mesh:
            s = self.puzzle.shapes[shape]
            self._shape_mesh[shape] = (
                mk.prism_triangles(s.polygon, s.height),
                mk.outline(s.polygon, s.height),
            )
        return self._shape_mesh[shape]

    def _piece_markers(
        self, ns: Tuple[str, str], mid: int, shape: str, colour: str, **pose
    ) -> List[Marker]:
        """Body and edges (namespaces ``ns``) of one piece drawn as ``shape``."""
        rgb = self.puzzle.rgb(colour) if colour in self.puzzle.colours else (0.6, 0.6, 0.6)
        tris, edge = self._mesh(shape)
        return [
            Marker(ns[0], mid, "triangles", points=tris, rgba=mk.rgba(rgb), **pose),
            Marker(
                ns[1],
                mid,
                "line_strip",
                points=edge,
                scale=(0.002, 0.0, 0.0),
                rgba=mk.rgba(mk.shade(rgb, 0.45)),
                **pose,
            ),
        ]

    def _label(self, blob: str, shape: str) -> str:
        _, p, h = self.best(blob)
        lines = [f"{blob} {shape or '?'}"]
        if not math.isnan(p):
            lines.append(f"p {p:.2f}  H {h:.2f}")
        marks = self.marks.get(blob, [])
        if marks:
            lines.append(", ".join(marks))
        return "\n".join(lines)

    def _pieces(self) -> List[Marker]:
        out: List[Marker] = []
        # A piece whose shape, colour and pose did not change keeps its body's marker objects (a
        # converter reuses what it made of them): a piece event redraws only what it is about.
        kept: Dict[tuple, List[Marker]] = {}
        shown = [(blob, b) for blob, b in self.blobs.items() if blob not in self.hidden]
        labels = []  # (id, top centre, text)
        for blob, b in shown:
            shape = self.best(blob)[0]
            if shape not in self.puzzle.shapes:
                # No belief row: the best ceiling similarity of its colour, else its colour's first.
                cands = [s for s in b["yaws"] if s in self.puzzle.shapes]
                shape = cands[0] if cands else self.puzzle.shapes_of(b["colour"])[0]
            yaw = b["yaws"].get(shape, b["yaw"])
            pose = dict(
                position=b["position"],
                orientation=tuple(float(v) for v in yaw_quat(yaw)),
                stamp=self.observed_at,
            )
            mid = marker_id(blob)
            key = (mid, shape, b["colour"]) + tuple(pose.values())
            kept[key] = self._kept_pieces.get(key) or self._piece_markers(
                ("pieces", "piece_edges"), mid, shape, b["colour"], **pose
            )
            out += kept[key]
            x, y, z = b["position"]
            labels.append((mid, (x, y, z + self.puzzle.height), self._label(blob, shape)))
        levels = label_levels([t for _, t, _ in labels], [s for _, _, s in labels], LABEL_HEIGHT)
        for (mid, (x, y, top), text), level in zip(labels, levels):
            out.append(
                Marker(
                    "piece_labels",
                    mid,
                    "text",
                    position=(x, y, top + level),
                    scale=(0.0, 0.0, LABEL_HEIGHT),
                    rgba=TEXT_RGBA,
                    text=text,
                    stamp=self.observed_at,
                )
            )
        self._kept_pieces = kept
        return out

    def _held(self) -> List[Marker]:
        shape = self._shape_of(self.held) if self.held is not None else ""
        if shape not in self.puzzle.shapes:
            return []
        colour = self._colour_of(self.held, shape)
        key = (self.held, shape, colour)
        if self._kept_held[0] == key:
            return self._kept_held[1]  # the same objects: nothing to convert again
        # As the planner models the grasp: base centre half the piece height beyond the tool centre
        # point, the piece's axis against the tool's z (htn/domain.py sync_scene).
        pose = dict(
            frame=PICKER_TOOL,
            position=(0.0, 0.0, self.puzzle.height / 2),
            orientation=(1.0, 0.0, 0.0, 0.0),
            frame_locked=True,
        )
        out = self._piece_markers(("held", "held_edges"), 0, shape, colour, **pose)
        out.append(
            Marker(
                "held",
                1,
                "text",
                frame=PICKER_TOOL,
                position=(0.0, 0.0, -0.06),
                scale=(0.0, 0.0, LABEL_HEIGHT),
                rgba=TEXT_RGBA,
                text=f"holding {self.held} as {shape}",
                frame_locked=True,
            )
        )
        self._kept_held = (key, out)
        return out

    def _cavities(self) -> List[Marker]:
        return self._cavity_markers(set(self.inserted))

    def _path_of(self, step) -> Dict[str, np.ndarray]:
        """arm -> (N, 3) tool positions through the step's trajectories (arms that move only)."""
        key = id(step)
        if key in self._paths:
            return self._paths[key]
        qs: Dict[str, List[np.ndarray]] = {a: [] for a in ARMS}
        for seg in getattr(step, "segments", []) or []:
            traj = getattr(seg, "trajectory", None)
            if seg.kind != "trajectory" or traj is None or not traj.points:
                continue
            column = {n: i for i, n in enumerate(traj.joint_names)}
            # Only the points drawn are read (a trajectory has hundreds).
            keep = mk.thin_indices(len(traj.points), PATH_POINTS)
            q = np.asarray([traj.points[i].positions for i in keep], dtype=float)
            for arm in ARMS:
                cols = [column[n] for n in joint_names(arm) if n in column]
                if len(cols) == 7 and np.ptp(q[:, cols], axis=0).max() > STILL:
                    qs[arm].extend(q[:, cols])
        paths = {
            arm: self.tool_positions(arm, np.asarray(q, dtype=float)) for arm, q in qs.items() if q
        }
        self._paths[key] = paths
        return paths

    def _plan(self) -> List[Marker]:
        if self.plan is None:
            return []
        out = []
        for i, step in enumerate(self.plan.steps):
            for arm, pts in sorted(self._path_of(step).items()):
                out.append(
                    Marker(
                        "plan",
                        2 * i + ARMS.index(arm),
                        "line_strip",
                        points=pts,
                        scale=(PATH_WIDTH, 0.0, 0.0),
                        rgba=mk.rgba(ARM_RGB[arm], 0.55),
                    )
                )
        return out

    def current_step(self):
        """The step being executed, or None."""
        if self.plan is None or self.current is None or self.current >= len(self.plan.steps):
            return None
        return self.plan.steps[self.current]

    def _plan_current(self) -> List[Marker]:
        step = self.current_step()
        if step is None:
            return []
        return [
            Marker(
                "plan_current",
                ARMS.index(arm),
                "line_strip",
                points=pts,
                scale=(CURRENT_WIDTH, 0.0, 0.0),
                rgba=mk.rgba(mk.shade(ARM_RGB[arm], 1.2)),
                stamp=self.current_stamp,
            )
            for arm, pts in sorted(self._path_of(step).items())
        ]

    def status_text(self) -> str:
        """The status lines: the step being executed (or the phase) and the counters."""
        step = self.current_step()
        if step is not None:
            n = len(self.plan.steps)
            head = f"step {self.current + 1}/{n}: {step.text()} {step.cost:.1f} s"
        else:
            head = self.phase
        c = {k: "-" if v is None else v for k, v in self.counters.items()}
        return (
            f"{head}\ninserted {c['inserted']}/{c['pieces']}"
            f"   re-plans {c['replans']}   mistakes {c['mistakes']}"
        )

    def _status(self) -> List[Marker]:
        return [
            Marker(
                "status",
                0,
                "text",
                frame=WORLD,
                position=STATUS_POSITION,
                scale=(0.0, 0.0, STATUS_HEIGHT),
                rgba=TEXT_RGBA,
                text=self.status_text(),
                stamp=self.current_stamp,
            )
        ]
