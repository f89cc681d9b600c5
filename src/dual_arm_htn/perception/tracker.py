"""Blob ids kept across the table views of one run, by nearest position.

A track is kept while its blob is out of view: a piece picked up and held (or lifted for a close
look) is not on the table, and when it comes back near where it was last seen (a release that did
not go in puts it back where it was picked up) it gets its old id again. That is how the executive
learns whether a release inserted the piece: an id that stays away went in.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np


class BlobTracker:
    """Keeps blob ids stable between observations of one run: each new blob takes the id of the
    nearest previous blob of its colour within ``gate`` (closest pairs first); others get new ids.
    """

    def __init__(self, gate: float):
        self.gate = gate
        self.tracks: Dict[int, Tuple[str, np.ndarray]] = {}
        self._next = 0

    def reset(self) -> None:
        """Forget every track (a new run)."""
        self.tracks.clear()
        self._next = 0

    def assign(self, colours: Sequence[str], positions: Sequence[np.ndarray]) -> List[int]:
        """Ids for the blobs of one observation; updates the tracks."""
        pairs = []
        for i, (c, p) in enumerate(zip(colours, positions)):
            for tid, (tc, tp) in self.tracks.items():
                if tc == c:
                    d = float(np.linalg.norm(np.asarray(p)[:2] - tp[:2]))
                    if d <= self.gate:
                        pairs.append((d, i, tid))
        pairs.sort()
        ids: List[Optional[int]] = [None] * len(colours)
        used = set()
        for _d, i, tid in pairs:
            if ids[i] is None and tid not in used:
                ids[i] = tid
                used.add(tid)
        for i in range(len(ids)):
            if ids[i] is None:
                while self._next in self.tracks:
                    self._next += 1
                ids[i] = self._next
                self._next += 1
        for i, tid in enumerate(ids):
            self.tracks[tid] = (colours[i], np.asarray(positions[i], dtype=float))
        return ids  # type: ignore[return-value]
