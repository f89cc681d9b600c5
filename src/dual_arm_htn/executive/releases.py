"""What became of the pieces let go at the sphere, learnt by looking (no ROS).

No gripper says whether a release inserted its piece: a piece that did not go in falls back to the
table, where the next ceiling view shows it again. :class:`ReleaseWatch` keeps the released pieces
until a look settles them:

- the piece is among the blobs seen: it did not go in (``"out"``);
- it is not, and the spot where it lay is in the camera's view past the arms: it went in (``"in"``);
- it is not, but an arm hides that spot: it is taken as in for now (``"in?"``, the count of pieces
  agrees) and looked for at every later view, until a view of the spot confirms it
  (``"confirmed"``) or shows it on the table after all (``"back"``).

A run is not over while a piece is only taken as in: the executive then looks from home.

Example::

    >>> watch = ReleaseWatch()
    >>> watch.released("3", "square")
    >>> watch.settle(rows=["1"], sees=lambda spot: True)
    [('3', 'square', 'in')]
"""

from __future__ import annotations

from typing import Callable, Dict, Iterable, List, Sequence, Tuple

#: (blob, shape, verdict) with verdict "out", "in", "in?", "confirmed" or "back".
Verdict = Tuple[str, str, str]


class ReleaseWatch:
    """The released pieces not yet settled.

    :ivar pending: blob -> shape of pieces released since the last look.
    :ivar provisional: blob -> shape of pieces taken as in while their spot was hidden.
    :ivar seen_at: blob -> where it was last seen (world xyz, m).
    """

    def __init__(self):
        self.pending: Dict[str, str] = {}
        self.provisional: Dict[str, str] = {}
        self.seen_at: Dict[str, Tuple[float, float, float]] = {}

    def released(self, blob: str, shape: str) -> None:
        """``blob`` was let go at ``shape``'s cavity."""
        self.pending[blob] = shape

    def saw(self, blobs: Iterable[Tuple[str, Sequence[float]]]) -> None:
        """Remember where each (blob, position) of a view lies: a piece that does not go in falls
        back there."""
        for blob, xyz in blobs:
            self.seen_at[blob] = tuple(float(v) for v in xyz)

    def settle(self, rows: Sequence[str], sees: Callable[[tuple], bool]) -> List[Verdict]:
        """The verdicts a view with blobs ``rows`` gives.

        :param sees: whether that view shows the table at a spot (world xyz, m).
        """
        out: List[Verdict] = []
        rows = set(rows)
        for blob, shape in list(self.pending.items()):
            del self.pending[blob]
            if blob in rows:
                out.append((blob, shape, "out"))
            elif self._spot_seen(blob, sees):
                out.append((blob, shape, "in"))
            else:
                self.provisional[blob] = shape
                out.append((blob, shape, "in?"))
        for blob, shape in list(self.provisional.items()):
            if any(v[0] == blob for v in out):
                continue  # taken as in by this very view
            if blob in rows:
                del self.provisional[blob]
                out.append((blob, shape, "back"))
            elif self._spot_seen(blob, sees):
                del self.provisional[blob]
                out.append((blob, shape, "confirmed"))
        return out

    def _spot_seen(self, blob: str, sees) -> bool:
        spot = self.seen_at.get(blob)
        # Never seen (held since the start): nowhere known to look, absence is all there is.
        return spot is None or bool(sees(spot))
