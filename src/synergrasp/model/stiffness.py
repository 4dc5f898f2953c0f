"""Compliance and contact stiffness (paper (5)-(7)).

SI throughout: the paper's ``k_stru = 1 N/mm`` is ``1000 N/m`` and ``k_ss = 100 N·mm/rad`` is
``0.1 N·m/rad``.
"""

from __future__ import annotations

import numpy as np

from ..checks import check_array, check_positive
from ..errors import InputError

#: The paper's nominal contact (structural) stiffness, 1 N/mm, in N/m.
K_STRU_NOMINAL = 1000.0
#: The paper's nominal joint stiffness, 100 N·mm/rad, in N·m/rad.
K_SS_NOMINAL = 0.1


def check_symmetric(M, name: str, size: int) -> np.ndarray:
    """Return ``M`` (size, size) after checking it is symmetric (to 1e-12 of its largest entry)."""
    M = check_array(M, name, (size, size))
    asym = float(np.max(np.abs(M - M.T))) if M.size else 0.0
    scale = float(np.max(np.abs(M))) if M.size else 1.0
    if asym > 1e-12 * max(scale, 1e-300):
        raise InputError(f"{name}: expected a symmetric matrix, got max|M - M^T| = {asym:.3g}")
    return M


def check_spd(M, name: str, size: int) -> np.ndarray:
    """Return ``M`` (size, size) after checking it is symmetric positive definite."""
    M = check_symmetric(M, name, size)
    if size and float(np.linalg.eigvalsh(M)[0]) <= 0.0:
        raise InputError(
            f"{name}: expected a positive definite matrix, got smallest eigenvalue "
            f"{float(np.linalg.eigvalsh(M)[0]):.3g}"
        )
    return M


def structural_compliance(c: int, k_stru: float = K_STRU_NOMINAL) -> np.ndarray:
    """``C_s = (1 / k_stru) I_c`` (c, c), in m/N; ``k_stru`` in N/m (7)."""
    return np.eye(c) / check_positive(k_stru, "k_stru")


def joint_compliance(n: int, k_ss: float = K_SS_NOMINAL) -> np.ndarray:
    """``C_q = (1 / k_ss) I_n`` (n, n), in rad/(N·m); ``k_ss`` in N·m/rad (7)."""
    return np.eye(n) / check_positive(k_ss, "k_ss")


def contact_stiffness(J, C_s, C_q) -> np.ndarray:
    """Contact stiffness ``K = (C_s + J C_q J^T)^-1`` (c, c) in N/m (6).

    Parameters
    ----------
    J : array_like, shape (c, n)
        Hand Jacobian (m/rad).
    C_s : array_like, shape (c, c)
        Structural (contact) compliance (m/N), symmetric positive definite.
    C_q : array_like, shape (n, n)
        Joint compliance (rad/(N·m)), symmetric positive semidefinite.

    Returns
    -------
    K : ndarray, shape (c, c)
        Symmetric positive definite.
    """
    J = check_array(J, "J", (None, None))
    c, n = J.shape
    C_s = check_spd(C_s, "C_s", c)
    C_q = check_array(C_q, "C_q", (n, n))
    M = C_s + J @ C_q @ J.T
    M = 0.5 * (M + M.T)
    L = np.linalg.cholesky(M)
    Linv = np.linalg.solve(L, np.eye(c))
    return Linv.T @ Linv
