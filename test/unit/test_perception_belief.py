"""Unit tests of the belief: Sinkhorn-Knopp scaling, normalised entropy, delete-and-rescale."""

import math

import numpy as np
import pytest

from dual_arm_htn.perception.belief import (
    Belief,
    ScalingError,
    delete_and_rescale,
    floor_in_colour,
    normalized_entropy,
    sinkhorn,
)

TOL = 1e-9  # belief.DEFAULT_TOL, the tolerance on row and column sums


def _block_matrix(rng, sizes=(3, 3, 2, 2), floor=1e-3):
    n = sum(sizes)
    S = np.zeros((n, n))
    k = 0
    for m in sizes:
        S[k : k + m, k : k + m] = np.maximum(floor, rng.random((m, m)) ** 3)
        k += m
    return S


@pytest.mark.parametrize("seed", range(5))
def test_random_positive_is_doubly_stochastic(seed):
    rng = np.random.default_rng(seed)
    S = rng.random((10, 10)) + 1e-3
    P = sinkhorn(S)
    assert np.abs(P.sum(axis=0) - 1).max() <= TOL
    assert np.abs(P.sum(axis=1) - 1).max() <= TOL
    assert (P > 0).all()


@pytest.mark.parametrize("seed", range(5))
def test_block_structured_keeps_blocks(seed):
    rng = np.random.default_rng(seed)
    S = _block_matrix(rng)
    P = sinkhorn(S)
    assert np.abs(P.sum(axis=0) - 1).max() <= TOL
    assert np.abs(P.sum(axis=1) - 1).max() <= TOL
    assert np.array_equal(P > 0, S > 0)  # zero pattern (other colours) preserved


def test_scaling_invariance():
    rng = np.random.default_rng(7)
    S = _block_matrix(rng)
    a = rng.uniform(0.1, 10, len(S))
    b = rng.uniform(0.1, 10, len(S))
    np.testing.assert_allclose(sinkhorn(np.diag(a) @ S @ np.diag(b)), sinkhorn(S), atol=1e-8)


def test_no_total_support_is_reported_not_looped():
    # [[1, 1], [0, 1]] has a perfect matching (the diagonal) but entry (0, 1) lies on none: plain
    # Sinkhorn would only converge in the limit.
    with pytest.raises(ScalingError) as e:
        sinkhorn(np.array([[1.0, 1.0], [0.0, 1.0]]), max_iter=10**9)
    assert e.value.reason == "no_total_support"


def test_no_support_is_reported():
    # Two blobs that can only be the same shape, in a square block: no one-to-one assignment.
    with pytest.raises(ScalingError) as e:
        sinkhorn(np.array([[1.0, 1.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    assert e.value.reason == "no_support"
    with pytest.raises(ScalingError) as e:
        sinkhorn(np.array([[1.0, 1.0], [0.0, 0.0]]))
    assert e.value.reason == "no_support"


def test_iteration_bound_is_reported():
    S = np.array([[1.0, 1.0, 1e-3], [1e-3, 1.0, 1.0], [1e-3, 1e-3, 1.0]])
    with pytest.raises(ScalingError) as e:
        sinkhorn(S, max_iter=2)
    assert e.value.reason == "not_converged"
    P = sinkhorn(S)
    assert np.abs(P.sum(axis=0) - 1).max() <= TOL


def test_invalid_input():
    for bad in (
        np.array([[1.0, -1.0], [1.0, 1.0]]),
        np.array([[np.nan, 1.0], [1.0, 1.0]]),
        np.ones(3),
    ):
        with pytest.raises(ScalingError) as e:
            sinkhorn(bad)
        assert e.value.reason == "invalid"


def test_fewer_blobs_than_shapes():
    # Two blobs seen of a three-shape colour: each blob is one shape, no shape more than once.
    S = np.array([[0.9, 0.2, 0.1], [0.1, 0.8, 0.3]])
    P = sinkhorn(S)
    np.testing.assert_allclose(P.sum(axis=1), 1, atol=TOL)
    assert (P.sum(axis=0) <= 1 + TOL).all()
    # A lone blob keeps the order of its similarities (not uniform).
    p = sinkhorn(np.array([[0.3, 0.01, 0.02]]))[0]
    np.testing.assert_allclose(p, np.array([0.3, 0.01, 0.02]) / 0.33, atol=TOL)
    # Two blobs that both look like shape 0: shape 0 is shared (its column sums to exactly 1).
    P = sinkhorn(np.array([[0.9, 0.2, 0.1], [0.8, 0.1, 0.3]]))
    assert P[:, 0].sum() == pytest.approx(1.0, abs=TOL)
    np.testing.assert_allclose(P.sum(axis=1), 1, atol=TOL)


def test_more_blobs_than_shapes():
    S = np.array([[0.9, 0.2], [0.1, 0.8], [0.5, 0.5]])
    P = sinkhorn(S)
    np.testing.assert_allclose(P.sum(axis=1), 1, atol=TOL)
    np.testing.assert_allclose(P.sum(axis=0), 1.5, atol=TOL)


def test_normalized_entropy():
    assert normalized_entropy([0.5, 0.5, 0.0]) == pytest.approx(1.0)
    assert normalized_entropy([1 / 3] * 3) == pytest.approx(1.0)
    assert normalized_entropy([1.0, 0.0, 0.0]) == 0.0  # one shape of its colour
    h = normalized_entropy([0.8, 0.1, 0.1])
    expected = -(0.8 * math.log(0.8) + 0.2 * math.log(0.1)) / math.log(3)
    assert h == pytest.approx(expected)
    # The block (not the zeros of other colours) sets n.
    assert normalized_entropy([0.9, 0.1, 0.0, 0.0]) == pytest.approx(normalized_entropy([0.9, 0.1]))
    assert normalized_entropy([0.9, 0.1, 0.0], support=[True, True, True]) < normalized_entropy(
        [0.9, 0.1]
    )
    with pytest.raises(ValueError):
        normalized_entropy([0.0, 0.0])


def test_floor_in_colour():
    row = floor_in_colour([0.0, 0.5, 0.7], [True, True, False], 1e-3)
    assert row.tolist() == [1e-3, 0.5, 0.0]


def test_delete_and_rescale():
    S = np.array([[0.9, 0.3, 0.0], [0.2, 0.8, 0.0], [0.0, 0.0, 1.0]])
    S2, P2, rows, cols = delete_and_rescale(S, ["a", "b", "c"], ["x", "y", "z"], "a", "x")
    assert rows == ["b", "c"] and cols == ["y", "z"]
    np.testing.assert_array_equal(S2, [[0.8, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(P2, np.eye(2), atol=TOL)
    with pytest.raises(KeyError):
        delete_and_rescale(S, ["a", "b", "c"], ["x", "y", "z"], "q", None)


def test_belief_is_immutable_and_consistent():
    S = np.array([[0.9, 0.5, 0.0], [0.5, 0.9, 0.0], [0.0, 0.0, 0.7]])
    b = Belief.from_similarity(["0", "1", "2"], ["tri", "hex", "circ"], S)
    assert b.best("0") == "tri" and b.best("1") == "hex"
    assert b.entropy("2") == 0.0
    assert 0 < b.entropy("0") < 1
    assert set(b.p_row("0")) == {"tri", "hex"}
    with pytest.raises(ValueError):
        b.S[0, 0] = 0.0  # read-only: branches of the planner may share it
    b2 = b.delete("0", "tri")
    assert b2.rows == ("1", "2") and b2.cols == ("hex", "circ")
    assert b2.p("1", "hex") == pytest.approx(1.0)
    assert b.rows == ("0", "1", "2")  # the original is unchanged
    # A decisive close look replaces the row.
    b3 = b.with_row("0", {"tri": 0.01, "hex": 1.0})
    assert b3.best("0") == "hex" and b3.best("1") == "tri"
    with pytest.raises(KeyError):
        b.entropy("9")
