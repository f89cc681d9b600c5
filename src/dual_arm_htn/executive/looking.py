"""What the executive learns by looking (no ROS): each view of the table settles the pieces let go at
the sphere (:mod:`~dual_arm_htn.executive.releases`), counts the pieces (a piece missing from a view
from home, none of it in sight, was taken away; more blobs than counted, two seen as one came apart),
and when the arms hide spots of the table it moves them out of the camera's view as far as uncovers
them (:mod:`~dual_arm_htn.executive.clearing`) before looking again.

:class:`Looking` is a part of :class:`~dual_arm_htn.executive.runner.Executive`: it uses the
executive's ``robot``, ``perception``, ``planner``, ``_progress``, ``_notify``, ``_replanned``,
``_watch``, ``_inserted``, ``_seen``/``_remember``, ``_pushed`` and ``_home``/``_home_by_arm``.
"""

from __future__ import annotations

import math
import time
from collections import Counter

from dual_arm_htn.executive.clearing import NUDGES, clearing_goal
from dual_arm_htn.executive.metrics import Metrics
from dual_arm_htn.executive.segments import PlanContext
from dual_arm_htn.htn.state import HOME_TOLERANCE, State
from dual_arm_htn.perception.book import BeliefBook, Observation, blob_id

#: A missing piece is taken as gone only when no blob is seen this near where it lay (m): two
#: pieces a few millimetres apart may be seen as one blob, whose centre is within this of either.
VANISHED_CLEARANCE = 0.06


class Looking:
    """The executive's looks at the table (see the module docstring)."""

    def _look(self, m: Metrics, book: BeliefBook, strategy: str) -> Observation:
        """Observe the table, and learn from it what became of the pieces released at the sphere
        (:mod:`~dual_arm_htn.executive.releases`).

        The arms may hide pieces from the ceiling camera: when fewer pieces are seen than there
        must be and the last plan ended as planned, the pieces predicted hidden by the arms are
        taken as last seen (:meth:`_fill_hidden`); otherwise the arms that hide where they were
        last seen move out of the view as far as uncovers them (:meth:`_clear_view`), or both go
        home, and the camera looks again.
        """
        obs = self.perception.observe()
        self._forget_pushed(obs)
        self._settle(obs, m, book)
        obs = self._fill_hidden(obs, m)
        # First only the arms predicted to hide where the missing pieces were, only as far as
        # uncovers them (by the cheapest move that hides no piece in view: a turn of one joint
        # that hid one would have the next view complete it from memory, or miss it); then, if
        # pieces are still missing, both arms home.
        for spots in (self._missing_spots(obs, m), ()):
            if len(obs.rows) >= m.pieces - m.inserted - len(m.vanished):
                break
            moved = self._clear_view(m, obs, book, strategy, spots, nudges=NUDGES if spots else ())
            if moved:
                obs = self.perception.observe()
                self._forget_pushed(obs)
                # The latest view of what the clearing uncovered (a pushed piece where the push
                # left it) is remembered; the pieces the arms still hide are completed as before.
                obs = self._fill_hidden(obs, m)
            if moved or self._at_home():
                self._settle(obs, m, book, in_view=self._at_home())
        self._note_vanished(obs, m, book)
        # More pieces than counted: two that lay close and were seen as one blob came apart (a
        # push, a failed grasp): the run has that many more to insert. Never more than the kit
        # holds: more blobs of a colour than its shapes left are one piece seen as two.
        m.pieces = max(m.pieces, m.inserted + len(m.vanished) + self._pieces_in_view(obs, book))
        self._watch.saw((blob_id(b), _position(b)) for b in obs.blobs)
        return obs

    def _forget_pushed(self, obs: Observation) -> None:
        """A pushed piece that moved further than the tracker follows a blob is seen under a new
        id, and its old id is missing from every view since: when a view lacks a pushed blob and
        shows exactly one blob of its colour never seen before, that blob is the pushed piece,
        and the old id's spot is forgotten (else it would count as a piece the arms hide, and
        every later view short of it would clear the arms for a piece that is not there)."""
        rows = set(obs.rows)
        new = [b for b in obs.blobs if blob_id(b) in rows and blob_id(b) not in self._watch.seen_at]
        for old in sorted(self._pushed):
            if old in rows or old in self._inserted or old not in self._watch.seen_at:
                self._pushed.discard(old)  # seen again, or settled: nothing to forget
                continue
            same = [b for b in new if _colour(b) == self._colour_of(old)]
            if len(same) != 1:
                continue  # still hidden, or which one it is cannot be told: keep it
            new.remove(same[0])
            self._pushed.discard(old)
            del self._watch.seen_at[old]
            self._seen.renamed(old, same[0])

    def _fill_hidden(self, obs: Observation, m: Metrics) -> Observation:
        """The view with the pieces the arms hide added as last seen, when the last plan ended as
        planned (:meth:`~dual_arm_htn.executive.memory.SeenBlobs.complete`); else the view as is."""
        short = m.pieces - m.inserted - len(m.vanished) - len(obs.rows)
        watch = self._watch
        missing = [
            b
            for b in self._missing_spots(obs, m, blobs=True)
            if b not in watch.provisional and b not in watch.pending
        ]
        # A pushed piece is not where it was last seen: it is looked for, never remembered.
        fill = [b for b in missing if b not in self._pushed]
        full = self._seen.complete(
            obs,
            fill if self._remember and short > 0 and len(missing) == short else [],
            [watch.seen_at[b] for b in fill],
            self.robot.joints(),
            getattr(self.perception, "hidden_by", None),
        )
        if full is not obs:
            self._progress("observe", "", f"{', '.join(fill)} hidden by the arms: as last seen", m)
        return full

    def _note_vanished(self, obs: Observation, m: Metrics, book: BeliefBook) -> None:
        """Fewer pieces than there must be in a view from home (no arm hides one), none of them
        released, and nothing seen within ``VANISHED_CLEARANCE`` of where the missing ones lay:
        someone took them away. The run goes on without them (as many of the missing
        blobs as the count lacks: a piece moved far has a new id, and its old one is missing
        too). The view must lack a piece of the missing blob's colour too: when it shows as many
        blobs of that colour as the kit has pieces of it left, the missing id is a piece seen under
        another (moved, or seen as two blobs), not one taken away."""
        short = m.pieces - m.inserted - len(m.vanished) - len(obs.rows)
        if short <= 0 or not self._at_home() or self._watch.pending or self._watch.provisional:
            return
        # A blob seen near its spot may be it and a neighbour seen as one (clutter): not gone.
        seen = [_position(b) for b in obs.blobs]
        in_view = Counter(_colour(b) for b in obs.blobs)
        gone = Counter(self._colour_of(v) for v in m.vanished)
        empty = [
            blob
            for blob in self._missing_spots(obs, m, blobs=True)
            if all(
                math.dist(self._watch.seen_at[blob][:2], xyz[:2]) > VANISHED_CLEARANCE
                for xyz in seen
            )
            and in_view[self._colour_of(blob)]
            < self._left_of(self._colour_of(blob), book) - gone[self._colour_of(blob)]
        ]
        for blob in empty[:short]:
            m.vanished.append(blob)
            self._progress("observe", blob, f"piece {blob} is gone from the table: not inserted", m)

    def _left_of(self, colour: str, book: BeliefBook) -> float:
        """How many pieces of ``colour`` the kit has that are not in yet (infinite for a colour the
        puzzle does not know: no bound)."""
        shapes = self._colour_shapes.get(colour)
        if shapes is None:
            return math.inf
        return sum(
            1
            for s in shapes
            if (book.in_play is None or s in book.in_play) and s not in book.inserted_shapes
        )

    def _colour_of(self, blob: str) -> str:
        """The colour a blob was last seen with ("" if never seen)."""
        seen = self._seen.blobs.get(blob)
        return _colour(seen) if seen is not None else ""

    def _pieces_in_view(self, obs: Observation, book: BeliefBook) -> int:
        """How many pieces the blobs of ``obs`` can be: per colour, no more than the kit's pieces
        of that colour not in yet (a piece on its side, or cut by an arm's edge, may be seen as two
        blobs)."""
        rows = set(obs.rows)
        per = Counter(_colour(b) for b in obs.blobs if blob_id(b) in rows)
        return int(sum(min(n, self._left_of(c, book)) for c, n in per.items()))

    def _missing_spots(self, obs: Observation, m: Metrics, blobs: bool = False) -> list:
        """Where the pieces not seen now were last seen (the pieces known to be in, or gone,
        excepted); with ``blobs``, their ids."""
        rows = set(obs.rows)
        return [
            blob if blobs else xyz
            for blob, xyz in self._watch.seen_at.items()
            if blob not in rows and blob not in self._inserted and blob not in m.vanished
        ]

    def _confirm_from_home(self, m: Metrics, book: BeliefBook, strategy: str) -> Observation:
        """Nothing left on the table, but a piece taken as in lay where an arm hid it: uncover its
        spot (the arms that hide it, as far as needed; else from home) and look (if the arms
        cannot go there, nothing seen is all there is)."""
        self._progress("observe", "", "a released piece's spot was hidden: looking from home", m)
        obs = self.perception.observe()
        spots = [
            self._watch.seen_at[b] for b in self._watch.provisional if b in self._watch.seen_at
        ]
        # Only as far as uncovers their spots (the cheapest move that does, a turn of one joint
        # among them), if that can be predicted; else home.
        for where in (spots, ()):
            if self._clear_view(m, obs, book, strategy, where, nudges=NUDGES if where else ()):
                obs = self.perception.observe()
            if self._at_home():
                break
            self._settle(obs, m, book)
            if not self._watch.provisional:
                break
        self._settle(obs, m, book, in_view=self._at_home())
        self._watch.saw((blob_id(b), _position(b)) for b in obs.blobs)
        return obs

    def _peek(self, ctx: PlanContext) -> None:
        """Between two steps, look for the pieces taken as in: the arms have moved, the spots they
        hid may be in view now (a look costs no robot time)."""
        obs = self.perception.observe()
        self._settle(obs, ctx.metrics, ctx.book)

    def _settle(self, obs: Observation, m: Metrics, book: BeliefBook, in_view: bool = False):
        """Book the verdicts a view gives on the released pieces."""
        if not (self._watch.pending or self._watch.provisional):
            return
        sees = (lambda spot: True) if in_view else self.perception.in_view
        for blob, shape, verdict in self._watch.settle(obs.rows, sees):
            if verdict == "confirmed":
                self._inserted.add(blob)
                book.settled(blob)
            if verdict in ("out", "back"):
                if verdict == "back":
                    m.inserted -= 1
                    book.took_out(shape)
                book.did_not_go_in(blob, shape)
                self._notify("piece", blob, "misfit")
                self._replanned(
                    m, blob, f"piece {blob} is on the table again: it did not go in as {shape}"
                )
            elif verdict in ("in", "in?"):
                book.went_in(blob, shape)
                if verdict == "in":
                    self._inserted.add(blob)
                    book.settled(blob)
                m.inserted += 1
                # More in than counted: the count was of a view that saw two pieces as one blob.
                m.pieces = max(m.pieces, m.inserted + len(m.vanished))
                self._notify("piece", blob, "inserted")
                hidden = " (its spot is hidden: it is looked for again)" if verdict == "in?" else ""
                self._progress(
                    (
                        "done"
                        if m.inserted == m.pieces - len(m.vanished) and verdict == "in"
                        else "execute"
                    ),
                    blob,
                    f"piece {blob} went in as {shape} ({m.inserted}/{m.pieces}){hidden}",
                    m,
                )
            else:
                self._progress("execute", blob, f"piece {blob} did go in: its spot is clear", m)

    def _at_home(self) -> bool:
        q = self.robot.joints()
        start = tuple(q["picker"]) + tuple(q["catcher"])
        return max(abs(a - b) for a, b in zip(start, self._home)) < HOME_TOLERANCE

    def _clear_view(
        self, m: Metrics, obs: Observation, book: BeliefBook, strategy: str, spots=(), nudges=()
    ) -> bool:
        """Move the arms out of the ceiling camera's view; True when they moved. With ``spots``
        (where missing pieces were last seen) and a prediction of what each arm hides
        (``perception.hidden_by``), only the arms that hide one, only as far as uncovers them
        (:func:`~dual_arm_htn.executive.clearing.clearing_goal`; with ``nudges``, by a turn of one
        joint where that is cheaper than part of the way home, else part of the way home if the
        motion planner finds no way to the turned joints); otherwise both arms home."""
        if getattr(self.planner, "geometry", None) is None:
            return False
        # The planning scene may still hold what the last plan predicted (a piece in the gripper):
        # show it what is on the table now, and an empty gripper.
        blobs, S = book.similarity(obs)
        try:
            if not S["rows"]:
                raise ValueError("nothing seen")
            self.planner.domain(strategy).sync_scene(
                State.from_observation(blobs, S, self.robot.joints())
            )
        except ValueError:
            # Nothing plannable in view (the arms may hide the last pieces): an empty table and
            # gripper for the way home.
            self.planner.geometry.update_scene([])
        if self._at_home():
            return False
        q = self.robot.joints()
        start = tuple(q["picker"]) + tuple(q["catcher"])
        hidden_by = getattr(self.perception, "hidden_by", None)
        keep = [_position(b) for b in obs.blobs]
        what, res = "arms home to clear the camera's view", None
        t0 = time.perf_counter()
        # The cheapest point that uncovers the spots; if the motion planner finds no way to a
        # turned joint, part of the way home alone (unless that is the same point).
        tries = ([nudges, ()] if nudges else [()]) if hidden_by else []
        tried = None
        for turns in tries:
            part = clearing_goal(q, self._home_by_arm, spots, hidden_by, nudges=turns, keep=keep)
            if part is None or part == tried:
                break
            tried = part
            moving = [a for a in part if part[a] != tuple(q[a])]
            res = self.planner.geometry.plan(
                "both", start, goal=tuple(part["picker"]) + tuple(part["catcher"])
            )
            what = f"{' and '.join(moving)} out of the camera's view of {len(spots)} hidden spot(s)"
            if res.success:
                break
        if res is None or not res.success:  # no prediction, or its point is out of reach: home
            what = "arms home to clear the camera's view"
            res = self.planner.geometry.plan("both", start, goal=self._home)
        m.plan_s += time.perf_counter() - t0
        if not res.success:
            self._progress("observe", "", f"cannot clear the camera's view: {res.error}", m)
            return False
        ok, err = self.robot.execute(res.trajectory)
        self._progress("observe", "", what if ok else f"clearing the view failed: {err}", m)
        return ok


def _colour(blob) -> str:
    """A blob's colour from a dict or a Blob message ("" when it has none)."""
    return str(
        (blob.get("colour") if isinstance(blob, dict) else getattr(blob, "colour", "")) or ""
    )


def _position(blob) -> tuple:
    """A blob's (x, y, z) from a dict or a Blob message."""
    p = blob["position"] if isinstance(blob, dict) else blob.position
    return tuple(p) if isinstance(p, (tuple, list)) else (p.x, p.y, p.z)
