"""The belief book: what a client of perception remembers between observations (no ROS).

A ceiling observation (:class:`Observation`, the fields of ``perception/observe``) says what the
camera sees now; the book keeps what the run has learnt since it started, and turns each new
observation into the blobs and S to plan with (:meth:`BeliefBook.similarity`):

- the shapes in play (the puzzle's kit, known before the run as the sphere's cavities are; a colour
  whose pieces are all on the table then forms a square block of S, and a lone piece of a colour
  whose other shapes are not in play is certain without a look, as the paper's §IV says);
- the shapes already inserted (their columns leave S);
- the close-view rows of examined blobs (a close look is better evidence than the ceiling view, so
  it replaces the blob's row for the rest of the run);
- the (blob, shape) pairs it released at the sphere without the piece going in (seen again on the
  table): whether the piece is not that shape or was misaligned nobody can tell, so the pair is
  doubted (its ceiling similarity scaled by :data:`DOUBT` for each such release) and the blob gets
  a close look however certain it seems (a close look made after the release is believed as is);
- how a held blob sits in the hand after a close look that did not confirm its shape;
- where a grasp of a blob closed on nothing (two pieces seen as one blob, grasped between them);
- which blobs did not go in although they were inserted as a close look saw them, and which held
  blobs a close look saw best as a shape no longer in play (inserted already, or not in the kit):
  their hold itself is wrong (a piece held on its side), so the held piece is put down and grasped
  again (:meth:`BeliefBook.hold_in_doubt`);
- that a held blob after a decisive close look is what that look saw best (:func:`_held_as_seen`).

The executive keeps one book per run; the htn_planner node keeps one for the kit in play.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

#: Factor on the ceiling similarity of a (blob, shape) pair for each release at that shape's cavity
#: that did not put the piece in: the likelihood ratio of that event, certain for a piece of another
#: shape, about one in four for a piece of this shape grasped with the ceiling's yaw (off by more
#: than the cavity's 15 deg that often for the octagram and the hexagon). A wrong shape drops behind
#: the next candidate; a clear shape, misaligned, keeps its lead.
DOUBT = 0.25
#: Factor on a held, closely seen piece's similarity to every shape but the one its close view saw
#: best (:func:`_held_as_seen`): no ceiling row of another piece outweighs that view.
HELD_OTHERS = 1e-4
#: A close look is decisive when its best similarity is at least this (config/htn.yaml's min_sim,
#: the examination's own bar) and the next one at most half of it.
DECISIVE = 0.6
#: A ceiling row whose best similarity is below this fits no shape of its colour well (a correct
#: match scores ~0.3-1 from the ceiling): an outline cut by a touching neighbour, a piece on its side.
#: Its shape in P then comes from the other rows through the scaling, not from its own view.
FAINT = 0.3
#: Times a piece is put down to be grasped again after its hold proved wrong (:meth:`BeliefBook.
#: hold_in_doubt`); beyond that it is inserted as its close look saw it.
MAX_PUT_DOWNS = 2


@dataclass
class Observation:
    """What perception/observe returned: blobs (dicts or Blob messages) and S with labels.

    :param blobs: the blobs of the ceiling view (``id``, ``colour``, ``position``, ... as Blob.msg).
    :param rows: S's row labels (blob ids as text).
    :param cols: S's column labels (shape names).
    :param S: the similarity matrix, rows x cols.
    :param stamp: simulated time of the image (s).
    """

    blobs: list
    rows: List[str]
    cols: List[str]
    S: np.ndarray
    stamp: float = 0.0


def blob_id(blob) -> str:
    """The id of a blob given as a dict or a Blob message, as text."""
    return str(blob["id"] if isinstance(blob, Mapping) else blob.id)


@dataclass
class BeliefBook:
    """What is remembered across observations (see the module docstring).

    :ivar in_play: the shapes of the kit (None: every shape of the colours seen).
    :ivar inserted_shapes: shapes whose piece went in.
    :ivar examined: blob -> its close view's row (shape -> similarity).
    :ivar doubted: blob -> shape -> releases at that shape's cavity that did not put it in.
    :ivar misfits: blobs released at the sphere that did not go in (they get a close look).
    :ivar in_hand: held blob -> (close-look tool pose, view yaw) of a close look that did not confirm
        the shape it examined: the re-plan inserts the shape it saw, corrected by that view's yaw.
    :ivar empty_grasps: blob -> the table spots (x, y, m) where a grasp of it closed on nothing.
    :ivar looked_misfits: blob -> releases that did not put it in although a close look of it
        preceded them (the insertion followed that look's shape and in-hand yaw).
    :ivar put_downs: blob -> times it was put down to be grasped again.
    :ivar spent_looks: blob -> the close view of a blob booked as in (:meth:`went_in`) until a view
        settles it: an insertion taken as in while its spot was hidden may yet prove a misfit, and
        that misfit followed a look (:meth:`did_not_go_in`).
    """

    in_play: Optional[List[str]] = None
    inserted_shapes: List[str] = field(default_factory=list)
    examined: Dict[str, Dict[str, float]] = field(default_factory=dict)
    doubted: Dict[str, Dict[str, int]] = field(default_factory=dict)
    misfits: List[str] = field(default_factory=list)
    in_hand: Dict[str, tuple] = field(default_factory=dict)
    empty_grasps: Dict[str, List[Tuple[float, float]]] = field(default_factory=dict)
    looked_misfits: Dict[str, int] = field(default_factory=dict)
    put_downs: Dict[str, int] = field(default_factory=dict)
    spent_looks: Dict[str, Dict[str, float]] = field(default_factory=dict)
    doubt: float = DOUBT

    def in_play_now(self, shape: str) -> bool:
        """Whether ``shape`` may still be a piece on the table or in the hand: in the kit (each
        shape once) and not inserted yet."""
        return (self.in_play is None or shape in self.in_play) and shape not in self.inserted_shapes

    def close_best(self, blob: str) -> str:
        """The shape the close view of ``blob`` saw best over every shape it compared, in play or
        not ("" without a close view)."""
        row = self.examined.get(blob)
        return max(row, key=row.get) if row else ""

    def look_fits_no_shape(self, blob: str) -> bool:
        """Whether the close view of ``blob`` saw it best as a shape no longer in play (inserted
        already, or not in the kit): the kit has each shape once, so the piece in the hand is not
        that shape; the view saw something else than a piece lying flat in the fingers (a piece
        on its side), and its yaw, measured for that shape, says nothing of how the piece sits."""
        best = self.close_best(blob)
        return bool(best) and not self.in_play_now(best)

    def grasped_nothing(self, blob: str, spot: Sequence[float]) -> None:
        """A grasp of ``blob`` where it lay (``spot``, world x y [z], m) closed on nothing."""
        self.empty_grasps.setdefault(blob, []).append((float(spot[0]), float(spot[1])))

    def empty_grasps_at(self, blob: str, spot: Sequence[float], radius: float) -> int:
        """How many grasps of ``blob`` closed on nothing within ``radius`` (m) of ``spot``: the
        same grasp again would most likely find nothing again."""
        x, y = float(spot[0]), float(spot[1])
        return sum(math.hypot(x - a, y - b) <= radius for a, b in self.empty_grasps.get(blob, ()))

    def went_in(self, blob: str, shape: str) -> None:
        """``blob`` was inserted as ``shape``: its column leaves S, its close view is spent (kept
        aside in :attr:`spent_looks` until :meth:`settled`: a view may yet find it on the table)."""
        if shape and shape not in self.inserted_shapes:
            self.inserted_shapes.append(shape)
        row = self.examined.pop(blob, None)
        if row is not None:
            self.spent_looks[blob] = row

    def settled(self, blob: str) -> None:
        """A view confirmed ``blob`` in: its spent close view can no longer precede a misfit."""
        self.spent_looks.pop(blob, None)

    def took_out(self, shape: str) -> None:
        """A shape booked as inserted was not after all: its column comes back."""
        if shape in self.inserted_shapes:
            self.inserted_shapes.remove(shape)

    def did_not_go_in(self, blob: str, shape: str) -> None:
        """``blob`` released at ``shape``'s cavity is on the table again: doubt the pair, and look
        closely next time (the close view that led there, if any, is spent)."""
        per = self.doubted.setdefault(blob, {})
        per[shape] = per.get(shape, 0) + 1
        # The look that led there is still booked, or was spent by a provisional "went in" (its
        # spot was hidden) that this view undoes: either way the insertion followed a look.
        looked = self.examined.pop(blob, None) is not None
        if self.spent_looks.pop(blob, None) is not None or looked:
            self.looked_misfits[blob] = self.looked_misfits.get(blob, 0) + 1
        if blob not in self.misfits:
            self.misfits.append(blob)

    def hold_in_doubt(self, held: str) -> bool:
        """Whether the held blob is to be put down and grasped again rather than inserted: its close
        look did not confirm a shape (:attr:`in_hand`) and either an insertion that followed such a
        look already did not go in, or that look saw it best as a shape no longer in play
        (:meth:`look_fits_no_shape`). The same insertion again would fail again whatever the
        look's shape and yaw (how it sits in the hand is what is wrong: a piece held on its side
        looks like no shape, or like another); on the table, a new grasp holds it anew. At most
        :data:`MAX_PUT_DOWNS` times a blob."""
        return (
            held in self.in_hand
            and (self.looked_misfits.get(held, 0) > 0 or self.look_fits_no_shape(held))
            and self.put_downs.get(held, 0) < MAX_PUT_DOWNS
        )

    def put_down(self, held: str) -> None:
        """``held`` is being put down to be grasped again: its close look and its failed
        insertions after looks are spent (a new grasp, a new look)."""
        self.put_downs[held] = self.put_downs.get(held, 0) + 1
        self.looked_misfits.pop(held, None)
        self.in_hand.pop(held, None)
        self.examined.pop(held, None)

    def faint(self, S: dict) -> List[str]:
        """The rows of ``S`` (as :meth:`similarity` returns it) whose own ceiling view hardly fits any
        shape (best similarity below :data:`FAINT`) while more than one shape is possible: whatever
        P says of them (the scaling hands them what the other rows leave), their shape is worth a
        close look. Rows of a close look are not the ceiling's and are left out."""
        data = np.asarray(S["data"], dtype=float).reshape(len(S["rows"]), len(S["cols"]))
        return [
            r
            for r, row in zip(S["rows"], data)
            if r not in self.examined and row.max(initial=0.0) < FAINT and (row > 0).sum() > 1
        ]

    def similarity(self, obs: Observation, held: Optional[str] = None) -> Tuple[list, dict]:
        """The blobs to plan with and S as a LabeledMatrix-like dict (``rows``, ``cols``, ``data``).

        Inserted shapes' columns are deleted; examined rows replace the ceiling rows; the ceiling's
        doubted pairs are scaled down. A held blob (not on the table, so not observed) keeps a row
        from its examination, reduced to the shape that examination saw best.
        """
        cols = [c for c in obs.cols if self.in_play_now(c)]
        keep = [obs.cols.index(c) for c in cols]
        rows = list(obs.rows)
        S = np.array(obs.S, dtype=float).reshape(len(obs.rows), len(obs.cols))[:, keep]
        if held is not None and held not in rows and held in self.examined:
            rows.append(held)
            S = np.vstack([S, np.zeros(len(cols))])
        for i, r in enumerate(rows):
            if r in self.examined:
                ex = self.examined[r]
                # The close view covers the blob's colour: its shapes take the close values.
                for j, c in enumerate(cols):
                    if c in ex:
                        S[i, j] = ex[c]
                if r == held:
                    _held_as_seen(S[i])
                continue
            for c, n in self.doubted.get(r, {}).items():
                if c in cols:
                    S[i, cols.index(c)] *= self.doubt**n
        # Blobs whose every available shape is gone (its shapes inserted, by another piece) cannot
        # be planned; keep only rows with support.
        ok = [i for i in range(len(rows)) if S[i].max(initial=0.0) > 0]
        rows = [rows[i] for i in ok]
        S = S[ok]
        # Columns no blob can be (their piece is held or was not seen) would break the scaling's
        # support only if some row needed them; drop the empty ones.
        used = [j for j in range(len(cols)) if S[:, j].max(initial=0.0) > 0]
        cols = [cols[j] for j in used]
        S = S[:, used]
        blobs = [b for b in obs.blobs if blob_id(b) in rows]
        return blobs, {"rows": rows, "cols": cols, "data": S.ravel().tolist()}


def _held_as_seen(row: np.ndarray) -> None:
    """A held piece's S row after a decisive close look, in place: the other shapes than the one that
    look saw best are scaled by :data:`HELD_OTHERS`. The piece is in the hand and was seen large; the
    ceiling rows of the pieces on the table are weaker evidence, and through the scaling they could
    otherwise turn the held piece's P row towards another shape (two pieces of one colour, the table
    one's doubted row claiming the shape the close view saw: the held one would be inserted as the
    other shape). Scaled, not zeroed: a zero in a colour's block can leave S without total support.
    A look that is not decisive (its best below :data:`DECISIVE`, or the runner-up above half of
    it) is left to be weighed with the other rows."""
    if row.size < 1 or row.max() < DECISIVE:
        return
    order = np.argsort(row)[::-1]
    best = int(order[0])
    if row.size > 1 and row[order[1]] > 0.5 * row[best]:
        return
    keep = row[best]
    row *= HELD_OTHERS
    row[best] = keep
