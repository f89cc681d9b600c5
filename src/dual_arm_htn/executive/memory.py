"""The pieces the arms hide from the ceiling camera, as it last saw them (no ROS).

After an insertion the catcher's sphere stands right under the camera and hides the pieces near the
table's centre line. Moving the arms out of the view to see them again costs seconds of every piece;
but a piece that lies where an arm is predicted to hide it, with nothing seen changed around it,
still lies where it was last seen. :class:`SeenBlobs` keeps the last view of every blob (its Blob
and its S row) and :meth:`SeenBlobs.fill` adds the hidden ones to a view, so that the next plan
starts from where the arms are. Whether that is sound is the executive's to decide (every missing
piece predicted hidden by an arm, no blob it has not seen before, the last plan ended as planned);
a piece that is not where it was remembered makes its grasp fail, and the re-plan looks again.

Example (blobs as dicts; blob "2" hidden now)::

    >>> from dual_arm_htn.perception.book import Observation
    >>> seen = SeenBlobs()
    >>> b = lambda i, x: {"id": i, "colour": "green", "position": (x, 0.1, 0.7), "area": 0.002,
    ...                   "isolation": 0.2}
    >>> seen.saw(Observation([b(1, 0.4), b(2, 0.5)], ["1", "2"], ["hexagon"], [[0.9], [0.8]]))
    >>> now = Observation([b(1, 0.4)], ["1"], ["hexagon"], [[0.9]])
    >>> full = seen.fill(now, ["2"])
    >>> full.rows, full.S.tolist()
    (['1', '2'], [[0.9], [0.8]])
    >>> round(full.blobs[0]["isolation"], 3)  # blob 1 is near the hidden blob 2
    0.042
"""

from __future__ import annotations

import copy
import math
from typing import Dict, List, Sequence, Tuple

import numpy as np

from dual_arm_htn.perception.book import Observation, blob_id


def _field(blob, name: str, default=None):
    if isinstance(blob, dict):
        return blob.get(name, default)
    return getattr(blob, name, default)


def _xy(blob) -> Tuple[float, float]:
    p = _field(blob, "position")
    return (p[0], p[1]) if isinstance(p, (tuple, list)) else (p.x, p.y)


def _radius(blob) -> float:
    """The radius the planner takes for a footprint (:attr:`dual_arm_htn.htn.state.Obj.radius`)."""
    area = float(_field(blob, "area", 0.0) or 0.0)
    return 1.15 * math.sqrt(area / math.pi) if area > 0 else 0.03


def _gap(blob, others) -> float:
    """The estimated outline gap from ``blob`` to the nearest of ``others`` (m; inf: none)."""
    return min(
        (math.dist(_xy(blob), _xy(o)) - _radius(blob) - _radius(o) for o in others),
        default=math.inf,
    )


def _with_isolation(blob, isolation: float):
    """A copy of ``blob`` (dict or message) with another ``isolation``."""
    out = copy.copy(blob)
    if isinstance(out, dict):
        out["isolation"] = isolation
    else:
        out.isolation = isolation
    return out


#: How near a remembered blob must lie to the spot where its piece was last seen (m): the two come
#: from the same view unless the piece was seen since where this memory did not look.
SPOT_AGREEMENT = 0.01


class SeenBlobs:
    """The last view of every blob: its Blob and its S row (shape -> similarity)."""

    def __init__(self):
        self.blobs: Dict[str, object] = {}
        self.rows: Dict[str, Dict[str, float]] = {}
        #: blob -> its outline gap to the nearest other blob of its view, estimated (m).
        self.gaps: Dict[str, float] = {}

    def saw(self, obs: Observation) -> None:
        """Remember every blob of ``obs`` as it shows it."""
        S = np.asarray(obs.S, dtype=float).reshape(len(obs.rows), len(obs.cols))
        by_id = {blob_id(b): b for b in obs.blobs}
        for i, r in enumerate(obs.rows):
            if r in by_id:
                self.blobs[r] = by_id[r]
                self.rows[r] = {c: float(S[i, j]) for j, c in enumerate(obs.cols)}
                self.gaps[r] = _gap(by_id[r], [b for k, b in by_id.items() if k != r])

    def renamed(self, blob: str, now) -> None:
        """``blob``'s piece is seen as the blob ``now`` (a Blob or dict) of another id: forget the
        old id, and know the new one (its row comes with the next :meth:`saw`)."""
        for d in (self.blobs, self.rows, self.gaps):
            d.pop(blob, None)
        self.blobs[blob_id(now)] = now

    def complete(self, obs: Observation, missing, spots, joints, hidden_by) -> Observation:
        """Remember ``obs``; then ``obs`` with the ``missing`` blobs added as last seen
        (:meth:`fill`) when that is sound: every one of them was seen before, so was every blob of
        ``obs``, and each of their ``spots`` (where they lay, world xyz) is predicted hidden by an
        arm in ``joints`` (``hidden_by(joints, spots)`` -> arm -> indices, as
        :meth:`~dual_arm_htn.executive.robot.Perception.hidden_by`), and each remembered blob
        lies within ``SPOT_AGREEMENT`` of its spot. Otherwise ``obs`` itself.
        """
        known = all(r in self.blobs for r in list(obs.rows) + list(missing))
        self.saw(obs)
        if not (missing and known and hidden_by is not None):
            return obs
        # A remembered blob away from where it was last seen is the view of an older pose (the
        # piece was seen elsewhere since, e.g. where a push left it): grasping there grasps air.
        if any(
            math.dist(_xy(self.blobs[b]), tuple(s[:2])) > SPOT_AGREEMENT
            for b, s in zip(missing, spots)
        ):
            return obs
        who = hidden_by(joints, spots)
        if who is None or len(set(who.get("picker", [])) | set(who.get("catcher", []))) < len(
            spots
        ):
            return obs
        return self.fill(obs, missing)

    def fill(self, obs: Observation, hidden: Sequence[str]) -> Observation:
        """``obs`` with the ``hidden`` blobs added as last seen (their S rows; zeros for the
        shapes of other colours), the isolation of every blob of the view no larger than its
        outline's distance to a hidden one (the view alone cannot see a hidden neighbour), and
        that of a hidden one moved by the change of its nearest neighbour's distance since."""
        hidden = [h for h in hidden if h in self.blobs and h not in obs.rows]
        cols: List[str] = list(obs.cols)
        for h in hidden:
            cols += [c for c in self.rows[h] if c not in cols]
        S0 = np.asarray(obs.S, dtype=float).reshape(len(obs.rows), len(obs.cols))
        S = np.zeros((len(obs.rows) + len(hidden), len(cols)))
        S[: len(obs.rows), : len(obs.cols)] = S0
        for i, h in enumerate(hidden, start=len(obs.rows)):
            for c, v in self.rows[h].items():
                S[i, cols.index(c)] = v
        blobs = []
        for b in obs.blobs:
            iso = float(_field(b, "isolation", math.inf))
            blobs.append(_with_isolation(b, min(iso, _gap(b, [self.blobs[h] for h in hidden]))))
        # A hidden blob's isolation as its view measured it, moved by how much nearer or farther
        # its nearest neighbour is now (one seen then may have gone in since).
        for h in hidden:
            others = blobs + [self.blobs[k] for k in hidden if k != h]
            now, then = _gap(self.blobs[h], others), self.gaps.get(h, math.inf)
            iso = float(_field(self.blobs[h], "isolation", math.inf))
            if math.isfinite(then) and math.isfinite(iso):
                iso = iso + now - then if math.isfinite(now) else math.inf
            blobs.append(_with_isolation(self.blobs[h], iso))
        return Observation(blobs, list(obs.rows) + hidden, cols, S, obs.stamp)


__all__ = ["SeenBlobs"]
