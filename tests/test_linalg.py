"""The batched rank rule (`linalg.stacked_ranks`) against the per-matrix one (`numerical_rank`)."""

import numpy as np
import pytest

from synergrasp.linalg import RankTol, numerical_rank, stacked_ranks


def _matrices(rng, B=200, m=6, n=9):
    """Seeded matrices of every rank 0..m, some scaled far down (the absolute floor decides)."""
    out = []
    for b in range(B):
        r = b % (m + 1)
        A = rng.normal(size=(m, r)) @ rng.normal(size=(r, n))
        A += 1e-14 * rng.normal(size=(m, n)) * (b % 3 == 0)  # round-off below the threshold
        out.append(A * (1e-13 if b % 17 == 0 else 1.0))
    return np.array(out)


@pytest.mark.parametrize("ref", [0.0, 5.0])
def test_stacked_ranks_equal_numerical_rank_matrix_by_matrix(ref):
    rng = np.random.default_rng(11)
    A = _matrices(rng)
    tol = RankTol()
    sv = np.linalg.svd(A, compute_uv=False)
    got = stacked_ranks(sv, tol, ref)
    want = np.array([numerical_rank(a, tol, ref) for a in A])
    np.testing.assert_array_equal(got, want)
    assert set(got.tolist()) >= {0, 3, 6}  # the cases span the ranks, not one value


def test_stacked_ranks_per_instance_reference():
    rng = np.random.default_rng(12)
    A = _matrices(rng, B=60)
    tol = RankTol()
    ref = rng.uniform(0.0, 1e3, size=len(A))
    got = stacked_ranks(np.linalg.svd(A, compute_uv=False), tol, ref)
    want = [numerical_rank(a, tol, float(r)) for a, r in zip(A, ref, strict=True)]
    np.testing.assert_array_equal(got, want)
    assert np.any(got != stacked_ranks(np.linalg.svd(A, compute_uv=False), tol))


def test_stacked_ranks_zero_matrix_is_rank_zero():
    assert stacked_ranks(np.zeros((2, 6)), RankTol()).tolist() == [0, 0]
