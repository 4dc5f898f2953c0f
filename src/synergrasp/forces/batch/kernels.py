"""Dense linear-algebra kernels of the compiled interior-point method (:mod:`.ipm`).

Small dense problems (``nx`` up to ~20 variables, ``m`` up to ~100 rows) solved one per thread:
plain loops compiled by numba beat BLAS calls at these sizes. Every kernel writes into an
output array the caller owns (no allocation in the iteration). Compiled with
``error_model="numpy"``: a division by zero gives ``inf``/``nan`` (which the driver detects and
reports as a status) instead of raising inside a parallel loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def _cholesky(H, L):
    """Lower-triangular ``L`` with ``L L^T = H`` (n, n); False at a pivot ``<= 0`` (or NaN):
    ``H`` is not positive definite to working precision."""
    n = H.shape[0]
    for j in range(n):
        t = H[j, j]
        for k in range(j):
            t -= L[j, k] * L[j, k]
        if not t > 0.0:
            return False
        L[j, j] = np.sqrt(t)
        for i in range(j + 1, n):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@njit(cache=True, error_model="numpy")
def _chol_solve(L, b, x):
    """``x = (L L^T)^-1 b`` by forward and back substitution."""
    n = L.shape[0]
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]


@njit(cache=True, error_model="numpy")
def _gemv(A, v, b, alpha, out):
    """``out = b + alpha A v``."""
    for i in range(A.shape[0]):
        t = 0.0
        for j in range(A.shape[1]):
            t += A[i, j] * v[j]
        out[i] = b[i] + alpha * t


@njit(cache=True, error_model="numpy")
def _gemv_t(A, v, b, alpha, out):
    """``out = b + alpha A^T v``."""
    for j in range(A.shape[1]):
        t = 0.0
        for i in range(A.shape[0]):
            t += A[i, j] * v[i]
        out[j] = b[j] + alpha * t


@njit(cache=True, error_model="numpy")
def _gram(A, H):
    """``H = A^T A``."""
    n = A.shape[1]
    for i in range(n):
        for j in range(i + 1):
            t = 0.0
            for r in range(A.shape[0]):
                t += A[r, i] * A[r, j]
            H[i, j] = t
            H[j, i] = t
