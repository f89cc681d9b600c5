"""The belief over blob -> shape assignments (paper §IV): the similarity matrix S, its Sinkhorn-Knopp
scaling P, the normalised entropy of a row, and the deletion of an inserted blob's row and shape's
column followed by a rescale.

This is the ONE implementation shared by the perception node and the HTN planner; it has no ROS in it.

S is blob x shape with values in [0, 1]. Shapes of different colours never compete (each colour has
its own disjoint set of shapes), so S is block-structured: a blob's row is zero outside its colour's
shapes. The perception keeps every in-colour entry strictly positive (a floor), so that every block is
a fully positive matrix and the scaling exists (total support).

P is obtained by alternately normalising rows and columns. For a square matrix this converges to the
doubly stochastic matrix with the same zero pattern when S has *total support* (every positive entry
lies on a perfect matching of the positive entries). When a colour block is not square no doubly
stochastic matrix exists:

- fewer blobs than shapes (r < c: some pieces of that colour are out of view, inserted unbeknown, or
  not in this scenario): every blob row sums to 1 and every column to AT MOST 1 (each shape is one
  piece); P = D1 S D2 is the closest such matrix to S (Kullback-Leibler), found by row normalisations
  alternating with capped column scalings. A lone blob of a three-shape colour thus keeps the
  proportions of its similarities.
- more blobs than shapes (r > c: a spurious blob, e.g. a piece split by an occluding arm): every row
  sums to 1 and every column of the block to r / c.

Example::

    >>> S = np.array([[0.9, 0.2], [0.3, 0.8]])
    >>> P = sinkhorn(S)
    >>> bool(np.allclose(P.sum(axis=0), 1) and np.allclose(P.sum(axis=1), 1))
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Hashable, Iterable, List, Optional, Sequence, Tuple

import numpy as np

#: Tolerance on row and column sums (absolute): far below any difference the planner acts on.
DEFAULT_TOL = 1e-9
#: Bound on the alternating normalisations; a fully positive 10x10 matrix needs a few dozen.
DEFAULT_MAX_ITER = 20000
#: Floor kept on every in-colour similarity so that the blocks are fully positive (total support).
DEFAULT_FLOOR = 1e-3


class ScalingError(ValueError):
    """The matrix cannot be scaled to the requested row and column sums.

    :ivar reason: ``"no_support"`` (no assignment of the positive entries exists, e.g. a zero row),
        ``"no_total_support"`` (some positive entry lies on no assignment: the scaling would only
        converge in the limit, driving it to 0), ``"not_converged"`` (iteration bound reached) or
        ``"invalid"`` (negative, NaN or wrongly shaped input).
    """

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def _components(support: np.ndarray) -> List[Tuple[np.ndarray, np.ndarray]]:
    """Connected components of the bipartite graph of the positive entries: (rows, cols) pairs.

    Rows or columns with no positive entry form components of their own (with an empty other side).
    """
    n, m = support.shape
    row_seen = np.zeros(n, bool)
    col_seen = np.zeros(m, bool)
    comps = []
    for start in range(n):
        if row_seen[start]:
            continue
        rows = np.zeros(n, bool)
        rows[start] = True
        cols = np.zeros(m, bool)
        while True:
            new_cols = support[rows].any(axis=0) & ~cols
            cols |= new_cols
            new_rows = support[:, cols].any(axis=1) & ~rows
            if not new_rows.any() and not new_cols.any():
                break
            rows |= new_rows
        row_seen |= rows
        col_seen |= cols
        comps.append((np.flatnonzero(rows), np.flatnonzero(cols)))
    for c in np.flatnonzero(~col_seen):
        comps.append((np.zeros(0, int), np.array([c])))
    return comps


def _perfect_matching(support: np.ndarray) -> Optional[np.ndarray]:
    """A perfect matching of a square boolean matrix (Kuhn's augmenting paths): ``match[row] = col``,
    or ``None`` when there is none."""
    n = support.shape[0]
    col_owner = -np.ones(n, int)

    def augment(r: int, seen: np.ndarray) -> bool:
        for c in np.flatnonzero(support[r]):
            if seen[c]:
                continue
            seen[c] = True
            if col_owner[c] < 0 or augment(col_owner[c], seen):
                col_owner[c] = r
                return True
        return False

    for r in range(n):
        if not augment(r, np.zeros(n, bool)):
            return None
    match = np.empty(n, int)
    match[col_owner] = np.arange(n)
    return match


def _check_total_support(support: np.ndarray) -> None:
    """Raise :class:`ScalingError` unless the square boolean ``support`` has total support.

    Given one perfect matching M, an entry (i, j) with j = M(k) lies on some perfect matching iff i == k
    or row k reaches row i in the graph "row a -> row b when a can take b's matched column" (the swap
    along that cycle is another perfect matching that uses (i, j)).
    """
    if support.all():
        return
    match = _perfect_matching(support)
    if match is None:
        raise ScalingError(
            "no_support",
            "S cannot be scaled: no one-to-one assignment of blobs to shapes uses only positive "
            "similarities (a blob with no candidate shape, or more blobs than shapes of a colour)",
        )
    n = support.shape[0]
    owner = np.empty(n, int)
    owner[match] = np.arange(n)
    # adj[a, b]: row a can take the column matched to row b.
    adj = support[:, match]
    reach = adj | np.eye(n, dtype=bool)
    for _ in range(max(1, math.ceil(math.log2(max(n, 2))))):
        reach = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
    i, j = np.nonzero(support)
    k = owner[j]
    bad = ~reach[k, i]
    if bad.any():
        pairs = ", ".join(f"({a}, {b})" for a, b in zip(i[bad][:5], j[bad][:5]))
        raise ScalingError(
            "no_total_support",
            f"S has no total support: positive entries {pairs} lie on no one-to-one assignment; "
            "floor every in-colour similarity to keep the blocks fully positive",
        )


def sinkhorn(
    S: np.ndarray, tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER
) -> np.ndarray:
    """Sinkhorn-Knopp scaling of a non-negative matrix: P = D1 S D2 with every row summing to 1 and
    every column of a square block (connected component of the positive entries) summing to 1 (P is
    doubly stochastic); non-square blocks as the module docstring says.

    :param S: (n, m) non-negative similarities; zeros are structural (other colour).
    :param tol: largest absolute deviation of any row or column sum from its target.
    :param max_iter: bound on row/column normalisation sweeps.
    :returns: P, same shape as S, zero where S is zero.
    :raises ScalingError: invalid input, no (total) support, or no convergence within ``max_iter``.

    Scaling invariance: ``sinkhorn(diag(a) @ S @ diag(b)) == sinkhorn(S)`` for positive a, b.
    """
    S = np.asarray(S, dtype=float)
    if S.ndim != 2:
        raise ScalingError("invalid", f"S must be a matrix, got shape {S.shape}")
    if not np.all(np.isfinite(S)) or (S < 0).any():
        raise ScalingError("invalid", "S must hold finite non-negative values")
    if not (tol > 0 and max_iter >= 1):
        raise ScalingError("invalid", f"need tol > 0 and max_iter >= 1 (got {tol}, {max_iter})")
    P = np.zeros_like(S)
    if S.size == 0:
        return P
    support = S > 0
    for rows, cols in _components(support):
        if len(rows) == 0 or len(cols) == 0 or not support[np.ix_(rows, cols)].any():
            what = f"row {rows[0]}" if len(rows) else f"column {cols[0]}"
            if len(rows) == 0:
                # A shape that no blob resembles: its column stays zero (nothing to scale). This is
                # allowed: the piece of that shape may be out of view.
                continue
            raise ScalingError("no_support", f"S cannot be scaled: {what} has no positive entry")
        block = S[np.ix_(rows, cols)]
        r, c = block.shape
        if r < c:
            P[np.ix_(rows, cols)] = _scale_capped(block, tol, max_iter)
        else:
            P[np.ix_(rows, cols)] = _scale_block(block, r / c, tol, max_iter)
    return P


def _scale_capped(A: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """Rows to 1, columns to at most 1 (a block with fewer rows than columns).

    Fixed point of r = 1 / (A c), c_j = min(1, c_j / colsum_j): rows exact, every column sum <= 1, and
    a column scaled below 1 sums to exactly 1 -- the optimality (KKT) conditions of the KL projection
    of A onto {rows = 1, columns <= 1}.
    """
    A = A / A.max()
    At = np.ascontiguousarray(A.T)
    c = np.ones(A.shape[1])
    err = math.inf
    for _ in range(max_iter):
        r = 1.0 / (A @ c)
        col = c * (At @ r)
        # Violation: a column above 1, or a column held below its cap that does not sum to 1.
        err = max(
            float(np.max(col - 1.0)), float(np.max(np.where(c < 1.0, np.abs(col - 1.0), 0.0)))
        )
        if err <= tol:
            return A * r[:, None] * c[None, :]
        c = np.minimum(1.0, c / col)
    raise ScalingError(
        "not_converged",
        f"capped Sinkhorn did not reach tolerance {tol} within {max_iter} iterations "
        f"(error {err:.3g})",
    )


#: Plain Sinkhorn sweeps before switching to Newton's method (see :func:`_scale_block`).
_SINKHORN_WARM_START = 30


def _scale_block(A: np.ndarray, col_target: float, tol: float, max_iter: int) -> np.ndarray:
    """Scale one connected block: rows to 1, columns to ``col_target``.

    Alternating (Sinkhorn-Knopp) normalisations first. They converge linearly, at a rate that tends
    to 1 as the block approaches a permutation matrix, which is what a confident perception gives
    (e.g. 1 on the diagonal, 1e-3 floors elsewhere: hundreds of sweeps to 1e-9). So after a warm start
    the same equations are solved by Newton's method on the log-scalings, which converges
    quadratically from there; every Newton step is checked (backtracking) and counts as an iteration
    against ``max_iter``.
    """
    n, m = A.shape
    if n == m:
        _check_total_support(A > 0)
    # Normalise the scale first so that the tolerance means the same for any input magnitude.
    A = A / A.max()
    At = np.ascontiguousarray(A.T)
    r = np.ones(n)
    c = np.full(m, col_target / n)
    err = math.inf
    warm = min(max_iter, _SINKHORN_WARM_START)
    for it in range(warm + 1):
        # With rows exact (r from the last c), column j sums to c_j * (A^T r)_j: the same product
        # gives the next column scaling, so each sweep costs two matrix-vector products.
        s = At @ r
        if it > 0:
            d = c * s - col_target
            err = max(d.max(), -d.min())  # = max |d|, cheaper than np.max(np.abs(d)) on tiny d
            if err <= tol:
                return A * r[:, None] * c[None, :]
        if it == warm:
            break
        c = col_target / s
        r = 1.0 / (A @ c)
    target = np.concatenate([np.ones(n), np.full(m, col_target)])

    def residual(lr, lc):
        P = A * np.exp(lr)[:, None] * np.exp(lc)[None, :]
        return P, np.concatenate([P.sum(axis=1), P.sum(axis=0)]) - target

    lr, lc = np.log(r), np.log(c)
    P, g = residual(lr, lc)
    err = float(np.abs(g).max())
    for _ in range(max_iter - warm):
        if err <= tol:
            return P
        # J = [[diag(row sums), P], [P^T, diag(col sums)]] in (log r, log c); singular along
        # (1, -1) (r*k, c/k is the same P), so log c of the last column is held fixed, and the
        # redundant last equation (the totals of rows and columns agree) dropped.
        J = np.block([[np.diag(P.sum(axis=1)), P], [P.T, np.diag(P.sum(axis=0))]])
        try:
            step = np.linalg.solve(J[:-1, :-1], -g[:-1])
        except np.linalg.LinAlgError:
            break
        t = 1.0
        while t > 1e-4:
            nlr, nlc = lr + t * step[:n], lc + t * np.append(step[n:], 0.0)
            nP, ng = residual(nlr, nlc)
            nerr = float(np.abs(ng).max())
            if np.isfinite(nerr) and nerr < err:
                lr, lc, P, g, err = nlr, nlc, nP, ng, nerr
                break
            t /= 2.0
        else:
            break  # no step improves: numerically stuck, report it below
    if err <= tol:
        return P
    raise ScalingError(
        "not_converged",
        f"Sinkhorn did not reach tolerance {tol} within {max_iter} iterations "
        f"(row/column sum error {err:.3g}); S is probably close to lacking total support",
    )


def normalized_entropy(row: Sequence[float], support: Optional[Sequence[bool]] = None) -> float:
    """Normalised Shannon entropy H(p) / log(n) of one row of P over its colour block.

    :param row: probabilities (need not sum exactly to 1: renormalised over the block).
    :param support: which entries belong to the block (default: the positive entries, which are the
        in-colour shapes since perception floors them); n = number of entries in the block.
    :returns: value in [0, 1]; 0 when n = 1 (a colour with a single available shape is certain).
    :raises ValueError: empty block or all-zero row.
    """
    p = np.asarray(row, dtype=float)
    mask = p > 0 if support is None else np.asarray(support, dtype=bool)
    p = p[mask]
    n = p.size
    if n == 0 or p.sum() <= 0 or not np.all(np.isfinite(p)):
        raise ValueError("normalized_entropy: the row has no positive entry in its block")
    if n == 1:
        return 0.0
    p = p / p.sum()
    nz = p[p > 0]
    h = -float(np.sum(nz * np.log(nz)))
    return min(1.0, max(0.0, h / math.log(n)))


def floor_in_colour(row: Sequence[float], in_colour: Sequence[bool], floor: float = DEFAULT_FLOOR):
    """A similarity row with in-colour entries clipped to [floor, 1] and other entries 0.

    :param row: raw similarities.
    :param in_colour: mask of the shapes of the blob's colour.
    :param floor: smallest in-colour value kept (keeps the block fully positive, total support).
    """
    row = np.asarray(row, dtype=float)
    mask = np.asarray(in_colour, dtype=bool)
    return np.where(mask, np.clip(row, floor, 1.0), 0.0)


def delete_and_rescale(
    S: np.ndarray,
    row_labels: Sequence[Hashable],
    col_labels: Sequence[Hashable],
    row: Optional[Hashable] = None,
    col: Optional[Hashable] = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
) -> Tuple[np.ndarray, np.ndarray, List[Hashable], List[Hashable]]:
    """Delete one blob's row and/or one shape's column of S (after an insertion) and rescale.

    :param S: (n, m) similarity matrix.
    :param row_labels: n blob labels; ``row`` is looked up among them (None: delete no row).
    :param col_labels: m shape labels; ``col`` is looked up among them (None: delete no column).
    :returns: (S', P', row_labels', col_labels'), P' = :func:`sinkhorn` (S').
    :raises KeyError: unknown row or column label.
    :raises ScalingError: S' cannot be scaled.
    """
    S = np.asarray(S, dtype=float)
    rows = list(row_labels)
    cols = list(col_labels)
    if S.shape != (len(rows), len(cols)):
        raise ValueError(f"S is {S.shape} but there are {len(rows)} row and {len(cols)} col labels")
    keep_r = np.ones(len(rows), bool)
    keep_c = np.ones(len(cols), bool)
    if row is not None:
        if row not in rows:
            raise KeyError(f"unknown row {row!r}; rows: {rows}")
        keep_r[rows.index(row)] = False
    if col is not None:
        if col not in cols:
            raise KeyError(f"unknown column {col!r}; columns: {cols}")
        keep_c[cols.index(col)] = False
    S2 = S[np.ix_(keep_r, keep_c)]
    P2 = sinkhorn(S2, tol, max_iter)
    return (
        S2,
        P2,
        [r for r, k in zip(rows, keep_r) if k],
        [c for c, k in zip(cols, keep_c) if k],
    )


@dataclass(frozen=True)
class Belief:
    """Labelled S and P (immutable: every change returns a new Belief, so planner branches may share
    one safely).

    :param rows: blob labels (e.g. blob ids as strings), one per row.
    :param cols: shape names, one per column (the available shapes, in the planner's order).
    :param S: (len(rows), len(cols)) similarities.
    :param P: its scaling; computed by :meth:`from_similarity`.
    """

    rows: Tuple[Hashable, ...]
    cols: Tuple[Hashable, ...]
    S: np.ndarray
    P: np.ndarray

    @classmethod
    def from_similarity(
        cls,
        rows: Iterable[Hashable],
        cols: Iterable[Hashable],
        S: np.ndarray,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
    ) -> "Belief":
        """Build from labels and S, computing P by :func:`sinkhorn`.

        :raises ValueError: labels and S disagree in size, or duplicate labels.
        :raises ScalingError: S cannot be scaled.
        """
        rows, cols = tuple(rows), tuple(cols)
        S = np.array(S, dtype=float)
        if S.shape != (len(rows), len(cols)):
            raise ValueError(f"S is {S.shape} but there are {len(rows)} rows and {len(cols)} cols")
        if len(set(rows)) != len(rows) or len(set(cols)) != len(cols):
            raise ValueError("row and column labels must be unique")
        P = sinkhorn(S, tol, max_iter)
        S.setflags(write=False)
        P.setflags(write=False)
        return cls(rows, cols, S, P)

    def _r(self, row: Hashable) -> int:
        try:
            return self.rows.index(row)
        except ValueError:
            raise KeyError(f"unknown blob {row!r}; blobs: {list(self.rows)}") from None

    def _c(self, col: Hashable) -> int:
        try:
            return self.cols.index(col)
        except ValueError:
            raise KeyError(f"unknown shape {col!r}; shapes: {list(self.cols)}") from None

    def s(self, row: Hashable, col: Hashable) -> float:
        """S[row, col] by labels."""
        return float(self.S[self._r(row), self._c(col)])

    def p(self, row: Hashable, col: Hashable) -> float:
        """P[row, col] by labels."""
        return float(self.P[self._r(row), self._c(col)])

    def p_row(self, row: Hashable) -> Dict[Hashable, float]:
        """P's row of one blob over its colour block (shape -> probability)."""
        i = self._r(row)
        return {c: float(self.P[i, j]) for j, c in enumerate(self.cols) if self.S[i, j] > 0}

    def entropy(self, row: Hashable) -> float:
        """Normalised entropy of the blob's P row over its colour block (positive entries of S)."""
        i = self._r(row)
        return normalized_entropy(self.P[i], self.S[i] > 0)

    def best(self, row: Hashable) -> Hashable:
        """The most probable shape of the blob (argmax of its P row)."""
        return self.cols[int(np.argmax(self.P[self._r(row)]))]

    def delete(self, row: Optional[Hashable] = None, col: Optional[Hashable] = None) -> "Belief":
        """A new Belief without the blob's row and/or the shape's column, rescaled."""
        S2, P2, r2, c2 = delete_and_rescale(self.S, self.rows, self.cols, row, col)
        S2.setflags(write=False)
        P2.setflags(write=False)
        return Belief(tuple(r2), tuple(c2), S2, P2)

    def with_row(self, row: Hashable, similarity: Dict[Hashable, float]) -> "Belief":
        """A new Belief with the blob's S row replaced (e.g. by the close look), rescaled.

        :param similarity: shape -> value; shapes not given get 0 (other colours).
        :raises KeyError: unknown blob or shape.
        """
        i = self._r(row)
        new = np.zeros(len(self.cols))
        for shape, v in similarity.items():
            new[self._c(shape)] = float(v)
        S = np.array(self.S)
        S[i] = new
        return Belief.from_similarity(self.rows, self.cols, S)
