"""Rank decisions and subspace bases by singular value decomposition.

Every rank decision in synergrasp goes through one rule: a singular value ``sigma_i`` counts
when ``sigma_i > rtol * max(sigma_max, ref)`` and ``sigma_i > atol``. ``ref`` is the size the
matrix would have without cancellation: for ``F = (I - G_K^R G) K J`` it is ``||K J||``, so a
matrix that is zero up to round-off has rank 0 rather than the rank of its round-off. The default
``rtol = 1e-9`` is far above round-off (about ``1e-15 * max(m, n)``) and far below any physical
singular value of the paper's grasps (smallest about ``1e-3`` relative), so ranks are stable; a
caller studying a near-singular grasp can pass its own tolerance anywhere a ``rtol`` argument is
offered.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .errors import InputError

#: Default relative tolerance for rank decisions (see the module docstring).
RANK_RTOL = 1e-9


@dataclass(frozen=True)
class RankTol:
    """Tolerance for rank decisions: ``sigma_i`` counts if ``> max(rtol * sigma_max, atol)``."""

    rtol: float = RANK_RTOL
    atol: float = 0.0

    def __post_init__(self) -> None:
        # a tolerance <= 0 counts round-off as rank (e.g. e > h), one >= 1 counts nothing
        if not (isinstance(self.rtol, numbers.Real) and 0.0 < self.rtol < 1.0):
            raise InputError(
                f"rtol: expected a relative rank tolerance 0 < rtol < 1, got {self.rtol!r}; "
                f"the default is {RANK_RTOL:g}"
            )
        if not (isinstance(self.atol, numbers.Real) and 0.0 <= self.atol < math.inf):
            raise InputError(
                f"atol: expected an absolute rank tolerance >= 0 (a finite singular value), "
                f"got {self.atol!r}"
            )

    def threshold(self, sigma_max: float, ref: float = 0.0) -> float:
        return max(self.rtol * max(sigma_max, ref), self.atol)


def _tol(tol: RankTol | float | None) -> RankTol:
    if tol is None:
        return RankTol()
    if isinstance(tol, RankTol):
        return tol
    return RankTol(rtol=float(tol))


def _svd(A: np.ndarray):
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return (np.zeros((A.shape[0], 0)), np.zeros(0), np.zeros((0, A.shape[1])))
    return np.linalg.svd(A, full_matrices=True)


def _count(s: np.ndarray, tol: RankTol, ref: float = 0.0) -> int:
    if s.size == 0 or s[0] == 0.0:
        return 0
    return int(np.sum(s > tol.threshold(float(s[0]), ref)))


def stacked_ranks(sv: np.ndarray, tol: RankTol, ref: float | np.ndarray = 0.0) -> np.ndarray:
    """Ranks (B,) from the singular values ``sv`` (B, s) of B matrices (each row descending) by
    the rule of :func:`numerical_rank` (:meth:`RankTol.threshold`), ``ref`` a scalar or (B,):
    what the stacked builders of the batched paths share."""
    thr = np.maximum(tol.rtol * np.maximum(sv[:, 0], ref), tol.atol)
    return np.where(sv[:, 0] == 0.0, 0, np.sum(sv > thr[:, None], axis=1))


def numerical_rank(A, tol: RankTol | float | None = None, ref: float = 0.0) -> int:
    """Rank of ``A`` (m, n): the number of singular values above the tolerance."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return 0
    return _count(np.linalg.svd(A, compute_uv=False), _tol(tol), ref)


def column_basis(A, tol: RankTol | float | None = None, ref: float = 0.0) -> np.ndarray:
    """Orthonormal basis (m, r) of range(A) for ``A`` (m, n), r = rank(A)."""
    A = np.asarray(A, dtype=float)
    U, s, _ = _svd(A)
    return U[:, : _count(s, _tol(tol), ref)].copy()


def null_space(A, tol: RankTol | float | None = None, ref: float = 0.0) -> np.ndarray:
    """Orthonormal basis (n, n - r) of null(A) for ``A`` (m, n), r = rank(A)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[1]
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = _svd(A)
    r = _count(s, _tol(tol), ref)
    return Vt[r:].T.copy()


def subspace_intersection_dim(A, B, tol: RankTol | float | None = None) -> int:
    """dim(range(A) ∩ range(B)) = rank A + rank B - rank [A B]."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.shape[1] == 0 or B.shape[1] == 0:
        return 0
    tol = _tol(tol)
    return numerical_rank(A, tol) + numerical_rank(B, tol) - numerical_rank(np.hstack([A, B]), tol)


def projector(A, tol: RankTol | float | None = None) -> np.ndarray:
    """Orthogonal projector (m, m) onto range(A); two bases span one subspace iff projectors agree."""
    Q = column_basis(A, tol)
    return Q @ Q.T


def pinv(A, tol: RankTol | float | None = None, ref: float = 0.0) -> np.ndarray:
    """Moore–Penrose pseudoinverse with the same rank decision as :func:`numerical_rank`."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    r = _count(s, _tol(tol), ref)
    return (Vt[:r].T / s[:r]) @ U[:, :r].T


def complement_bases(u) -> np.ndarray:
    """Orthonormal bases (..., e, e - 1) of null(u^T) for unit vectors ``u`` (..., e).

    The Householder reflection ``H = I - 2 v v^T / (v^T v)``, ``v = u + sign(u_0) e_0``, maps
    ``e_0`` to ``-sign(u_0) u``; its other columns span the complement.
    """
    u = np.asarray(u, dtype=float)
    v = u.copy()
    v[..., 0] += np.where(u[..., 0] >= 0.0, 1.0, -1.0)
    w = v * (2.0 / (v * v).sum(axis=-1))[..., None]
    H = np.eye(u.shape[-1]) - w[..., :, None] * v[..., None, :]
    return np.ascontiguousarray(H[..., 1:])


def skew(v) -> np.ndarray:
    """Cross-product matrix [v]x (3, 3) with ``skew(v) @ u == np.cross(v, u)``."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
