"""What to do next after a grasp that closed on nothing (no ROS).

The gripper closes at a blob's centre; when nothing is held there, the ceiling view most likely saw
two pieces that touch as one blob (the centre lies between them), or the piece is not where it was
seen. The same grasp again would find nothing again, so the executive changes something first, as
an operator would (:func:`next_candidates`):

1. another piece first, while there is one: taking a neighbour away changes the clutter, and the
   next view may show the blob apart;
2. when only such blobs are left, each is planned as not isolated (a push, where one gives it more
   room, moves it before the next grasp), and a fresh view is taken anyway;
3. a blob whose grasps closed on nothing :data:`MAX_EMPTY_GRASPS` times where it still lies is not
   tried there again; when no other piece is left, the run ends saying so.

A blob seen elsewhere (pushed, or taken apart from its neighbour) is a new grasp and is tried. A
blob perception itself flags as pieces that touch (Blob.msg ``merged``) is treated as one whose
grasp there already found nothing.

Example::

    >>> from dual_arm_htn.perception.book import BeliefBook
    >>> book = BeliefBook()
    >>> book.grasped_nothing("3", (0.5, 0.2, 0.7))
    >>> spots = {"3": (0.5, 0.2, 0.7), "4": (0.3, 0.1, 0.7)}
    >>> next_candidates(book, spots, None).pieces
    ['4']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Set

from dual_arm_htn.perception.book import BeliefBook, blob_id

#: A blob lying this near (m) where a grasp of it closed on nothing gets the same grasp: the
#: ceiling's positions vary by a few millimetres between views of a piece that did not move.
SAME_SPOT = 0.01
#: Grasps that closed on nothing at one spot after which a blob is not tried there again.
MAX_EMPTY_GRASPS = 2


@dataclass
class Choice:
    """The pieces to plan next.

    :ivar pieces: candidate blobs (None: every piece, as the strategy chooses).
    :ivar push: blobs to plan as not isolated (a push first where one helps).
    :ivar stop: why nothing more can be tried ("" while something can).
    :ivar note: what was decided, for the progress line ("" when nothing changed).
    """

    pieces: Optional[List[str]] = None
    push: List[str] = field(default_factory=list)
    stop: str = ""
    note: str = ""


def merged_blobs(blobs) -> Set[str]:
    """The ids of the blobs perception says cannot be one piece (Blob.msg ``merged``: pieces that
    touch seen as one; its centre may be a gap), from dicts or Blob messages (False when the field
    is absent)."""
    out = set()
    for b in blobs:
        flag = b.get("merged", False) if isinstance(b, Mapping) else getattr(b, "merged", False)
        if flag:
            out.add(blob_id(b))
    return out


def next_candidates(
    book: BeliefBook,
    spots: Mapping[str, Sequence[float]],
    pieces: Optional[Sequence[str]],
    same_spot: float = SAME_SPOT,
    max_empty: int = MAX_EMPTY_GRASPS,
    merged: Iterable[str] = (),
) -> Choice:
    """The next plan's candidates after the empty grasps booked in ``book``.

    :param spots: blob -> where it lies now (world xyz, m), for every piece still to insert.
    :param pieces: the candidates otherwise (None: every piece).
    :param merged: blobs perception sees as pieces that touch: treated as a grasp there already
        closed on nothing (the other pieces first, then a push where one helps).
    """
    wanted = list(pieces) if pieces else list(spots)
    merged = set(merged)
    empty: Dict[str, int] = {
        b: book.empty_grasps_at(b, spots[b], same_spot) + (b in merged)
        for b in wanted
        if b in spots
    }
    empty = {b: n for b, n in empty.items() if n > 0}
    if not empty:
        return Choice(list(pieces) if pieces else None)
    others = [b for b in wanted if b not in empty]
    names = ", ".join(sorted(empty))
    if others:
        return Choice(others, note=f"a grasp of {names} found nothing there: another piece first")
    left = [b for b in wanted if empty[b] < max_empty]
    if not left:
        return Choice(
            [],
            stop=f"no piece left to grasp: grasps of {names} closed on nothing "
            f"{max(empty.values())} times where they lie",
        )
    return Choice(
        left,
        push=left,
        note=f"a grasp of {', '.join(left)} found nothing there: a push if one helps",
    )


__all__ = ["Choice", "MAX_EMPTY_GRASPS", "SAME_SPOT", "merged_blobs", "next_candidates"]
