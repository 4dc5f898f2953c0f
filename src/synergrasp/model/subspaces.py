"""Internal forces of a synergy-actuated grasp: the paper's (11)-(31).

The contact forces that balance an external wrench ``w_E`` are (11)::

    f = G_K^R w_E + E_s y + P_s z

- ``G_K^R = K G^T (G K G^T)^-1``, the K-weighted right pseudoinverse of G (c, 6);
- ``E_s``, a basis of the *active* internal forces the synergies control: range of
  ``F_s = F S`` with ``F = (I - G_K^R G) K J`` (12)-(13);
- ``P_s``, a basis of the *passive* (preload) internal forces:
  ``null(G) ∩ null((J S)^T)``;
- ``A``, a basis of all internal forces ``null(G)``.

:func:`efficient_internal_forces` computes ``E_s`` by the paper's efficient algorithm (19)-(25)
from the null space of ``Q_s = [A, -K J S, K G^T]``; :func:`synergy_response` maps an internal
force ``E_s y`` back to the synergy command and the hand's and object's motion (23)-(28).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_array, check_vector
from ..errors import InputError
from ..linalg import (
    RankTol,
    _tol,
    column_basis,
    null_space,
    numerical_rank,
    pinv,
    subspace_intersection_dim,
)
from .stiffness import check_symmetric


def weighted_pseudoinverse(G, K, tol: RankTol | float | None = None) -> np.ndarray:
    """``G_K^R = K G^T (G K G^T)^+`` (c, 6), the K-weighted pseudoinverse of G (11).

    With rank(G) = 6 it is a right inverse, ``G G_K^R = I_6``; otherwise ``G G_K^R`` is the
    projector onto range(G). ``G_K^R w_E`` are the contact forces that balance ``w_E`` with the
    least elastic energy.
    """
    G = np.asarray(G, dtype=float)
    try:
        L = np.linalg.cholesky(np.asarray(K, dtype=float))
    except np.linalg.LinAlgError:
        raise InputError(
            "K: expected a positive definite contact stiffness (N/m), got a matrix that is not; "
            "build it with synergrasp.model.stiffness.contact_stiffness (6)"
        ) from None
    # K G^T (G K G^T)^+ = L (G L)^+ with K = L L^T: the rank decision sees G L, not its square.
    return L @ pinv(G @ L, tol)


def internal_force_map(G, J, K, tol: RankTol | float | None = None) -> np.ndarray:
    """``F = (I - G_K^R G) K J`` (c, n) (13): internal contact forces (N) per reference joint
    displacement (rad) of a fully actuated hand."""
    G, J, K = (np.asarray(a, dtype=float) for a in (G, J, K))
    return force_maps(G, J, K, _tol(tol))[2]


def force_maps(G: np.ndarray, J: np.ndarray, K: np.ndarray, tol: RankTol):
    """``(G_KR, KJ, F)``: ``G_K^R`` (c, 6) (11), ``K J`` (c, n) N/rad and
    ``F = (I - G_K^R G) K J`` (c, n) N/rad (13), from float arrays ``G`` (6, c), ``J`` (c, n),
    ``K`` (c, c); shared by :func:`internal_forces` and :func:`synergrasp.forces.batch.shared_model`."""
    G_KR = weighted_pseudoinverse(G, K, tol)
    KJ = K @ J
    return G_KR, KJ, (np.eye(G.shape[1]) - G_KR @ G) @ KJ


@dataclass(frozen=True, eq=False)
class InternalForces:
    """The subspaces of internal forces of a grasp driven by synergies ``S``.

    Arrays (shapes; c contact components, n hand coordinates, s synergies):

    - ``G`` (6, c), ``J`` (c, n), ``K`` (c, c) N/m, ``S`` (n, s);
    - ``G_KR`` (c, 6): ``G_K^R`` (11); ``F`` (c, n) N/rad (13); ``F_s`` (c, s) (12);
    - ``A`` (c, h): orthonormal basis of null(G), all internal forces;
    - ``E`` (c, e), ``P`` (c, p): active and passive bases of the fully actuated hand (S = I);
    - ``E_s`` (c, e_s), ``P_s`` (c, p_s): active and passive bases with synergies.

    Bases have orthonormal columns (N per unit coordinate). Ranks: ``rank_G``; ``h = dim null G``;
    ``e = rank F``; ``e_s = rank F_s``; ``p``, ``p_s``; ``n``, ``s``, ``c``.
    """

    G: np.ndarray
    J: np.ndarray
    K: np.ndarray
    S: np.ndarray
    G_KR: np.ndarray
    F: np.ndarray
    F_s: np.ndarray
    A: np.ndarray
    E: np.ndarray
    P: np.ndarray
    E_s: np.ndarray
    P_s: np.ndarray
    rank_G: int
    tol: RankTol

    @property
    def c(self) -> int:
        return self.G.shape[1]

    @property
    def n(self) -> int:
        return self.J.shape[1]

    @property
    def s(self) -> int:
        return self.S.shape[1]

    @property
    def h(self) -> int:
        return self.A.shape[1]

    @property
    def e(self) -> int:
        return self.E.shape[1]

    @property
    def e_s(self) -> int:
        return self.E_s.shape[1]

    @property
    def p(self) -> int:
        return self.P.shape[1]

    @property
    def p_s(self) -> int:
        return self.P_s.shape[1]

    def ranks(self) -> dict[str, int]:
        """The sizes and subspace dimensions as a dict (keys as in ``analyze --json``)."""
        return {
            "c": self.c,
            "n": self.n,
            "s": self.s,
            "rank_G": self.rank_G,
            "h": self.h,
            "e": self.e,
            "e_s": self.e_s,
            "p": self.p,
            "p_s": self.p_s,
        }

    def rank_bounds(self) -> dict[str, int | bool]:
        """The paper's rank relations (29)-(31), each evaluated independently.

        ``e_s_formula = s - dim(null(F) ∩ range(S))`` (29) and the bounds
        ``max(0, e + s - n) <= e_s <= min(e, s)`` (30)-(31).
        """
        N_F = null_space(self.F, self.tol, _norm2(self.K @ self.J))
        inter = subspace_intersection_dim(N_F, self.S, self.tol)
        e_s_formula = self.s - inter
        return {
            "e_s_formula": e_s_formula,
            "lower": max(0, self.e + self.s - self.n),
            "upper": min(self.e, self.s),
            "holds": bool(
                e_s_formula == self.e_s
                and max(0, self.e + self.s - self.n) <= self.e_s <= min(self.e, self.s)
            ),
        }


def _check_model_arrays(G, J, K, S):
    G = check_array(G, "G", (6, None))
    c = G.shape[1]
    J = check_array(J, "J", (c, None))
    K = check_symmetric(K, "K", c)
    n = J.shape[1]
    S = check_array(S, "S", (None, None))
    if S.shape[0] != n:
        raise InputError(
            f"S: expected a synergy matrix with {n} rows (one per hand coordinate), got "
            f"{S.shape[0]} rows; select synergies in the hand's coordinates"
        )
    return G, J, K, S


def internal_forces(G, J, K, S=None, tol: RankTol | float | None = None) -> InternalForces:
    """All internal-force subspaces of a grasp, by the definitions (11)-(18).

    Parameters
    ----------
    G : array_like, shape (6, c)
        Grasp matrix.
    J : array_like, shape (c, n)
        Hand Jacobian in the hand's coordinates (m/rad).
    K : array_like, shape (c, c)
        Contact stiffness (N/m), symmetric positive definite.
    S : array_like, shape (n, s), optional
        Synergy matrix; identity (fully actuated) if omitted.
    tol : RankTol or float, optional
        Rank tolerance (see :mod:`synergrasp.linalg`).
    """
    if S is None:
        S = np.eye(np.asarray(J).shape[1])
    G, J, K, S = _check_model_arrays(G, J, K, S)
    tol = _tol(tol)
    G_KR, KJ, F = force_maps(G, J, K, tol)
    F_s = F @ S
    A = null_space(G, tol)
    # Rank references: the size F and F_s would have without the cancellation by (I - G_K^R G).
    ref_F, ref_Fs = _norm2(KJ), _norm2(KJ @ S)
    return InternalForces(
        G=G,
        J=J,
        K=K,
        S=S,
        G_KR=G_KR,
        F=F,
        F_s=F_s,
        A=A,
        E=column_basis(F, tol, ref_F),
        P=_passive_basis(G, J, tol),
        E_s=column_basis(F_s, tol, ref_Fs),
        P_s=_passive_basis(G, J @ S, tol),
        rank_G=numerical_rank(G, tol),
        tol=tol,
    )


def _norm2(M: np.ndarray) -> float:
    return float(np.linalg.norm(M, 2)) if M.size else 0.0


def _passive_basis(G: np.ndarray, JS: np.ndarray, tol) -> np.ndarray:
    """Basis of null(G) ∩ null((J S)^T), each block scaled to unit norm first."""
    blocks = [B / _norm2(B) for B in (G, JS.T) if _norm2(B) > 0.0]
    return null_space(np.vstack(blocks), tol) if blocks else np.eye(G.shape[1])


@dataclass(frozen=True, eq=False)
class EfficientBasis:
    """The paper's efficient algorithm (19)-(22).

    - ``Q_s`` (c, h + s + 6) ``= [A, -K J S, K G^T]``;
    - ``B_s`` (h + s + 6, b), a basis of null(Q_s), split by rows into ``B_s1`` (h, b),
      ``B_s2`` (s, b), ``B_s3`` (6, b). It is computed as an orthonormal null basis of ``Q_s``
      with each of its three blocks scaled to unit norm (for a scale-free rank decision) and
      mapped back, so ``Q_s B_s = 0`` but ``B_s`` is not orthonormal;
    - ``E_s`` (c, e_s) ``= colbasis(A B_s1)`` (22);
    - ``AB1_pinv`` (b, c): ``(A B_s1)^+``.
    """

    Q_s: np.ndarray
    B_s: np.ndarray
    B_s1: np.ndarray
    B_s2: np.ndarray
    B_s3: np.ndarray
    E_s: np.ndarray
    AB1_pinv: np.ndarray


def efficient_internal_forces(
    G, J, K, S, A=None, tol: RankTol | float | None = None
) -> EfficientBasis:
    """Active internal forces by the efficient algorithm (19)-(22).

    Parameters as :func:`internal_forces`; ``A`` (c, h) a basis of null(G) if already known.
    """
    G, J, K, S = _check_model_arrays(G, J, K, S)
    if A is None:
        A = null_space(G, tol)
    h, s = A.shape[1], S.shape[1]
    KJS, KGt = K @ J @ S, K @ G.T
    Q_s = np.hstack([A, -KJS, KGt])
    scale = np.concatenate(
        [np.ones(h), np.full(s, _norm2(KJS) or 1.0), np.full(6, _norm2(KGt) or 1.0)]
    )
    B_s = null_space(Q_s / scale, tol) / scale[:, None]
    B1, B2, B3 = B_s[:h], B_s[h : h + s], B_s[h + s :]
    AB1 = A @ B1
    return EfficientBasis(
        Q_s=Q_s,
        B_s=B_s,
        B_s1=B1,
        B_s2=B2,
        B_s3=B3,
        E_s=column_basis(AB1, tol, 1.0),
        AB1_pinv=pinv(AB1, tol, 1.0),
    )


@dataclass(frozen=True, eq=False)
class SynergyResponse:
    """What produces the internal force ``f = E_s y`` (23)-(28), all in the palm frame P.

    - ``f`` (c,) N: the internal force;
    - ``delta_sigma`` (s,): synergy command (23);
    - ``delta_q_r`` (n,) rad: reference posture change (24);
    - ``delta_xi_E`` (6,) m, rad: object displacement ``(delta p_E, delta phi)`` (25);
    - ``delta_q`` (n,) rad: actual joint displacement (26);
    - ``delta_tau`` (n,) N·m: joint torques (27); ``delta_eta`` (s,): synergy forces (28).
    """

    f: np.ndarray
    delta_sigma: np.ndarray
    delta_q_r: np.ndarray
    delta_xi_E: np.ndarray
    delta_q: np.ndarray
    delta_tau: np.ndarray
    delta_eta: np.ndarray


def synergy_response(
    model: InternalForces, y, C_q, basis: EfficientBasis | None = None
) -> SynergyResponse:
    """Synergy command and motions that yield the internal force ``E_s y`` (23)-(28).

    Parameters
    ----------
    model : InternalForces
    y : array_like, shape (e_s,)
        Coordinates of the internal force in ``model.E_s``.
    C_q : array_like, shape (n, n)
        Joint compliance (rad/(N·m)) used for ``K``.
    basis : EfficientBasis, optional
        From :func:`efficient_internal_forces`; computed if omitted.
    """
    y = check_vector(y, "y", model.e_s)
    C_q = check_array(C_q, "C_q", (model.n, model.n))
    if basis is None:
        basis = efficient_internal_forces(model.G, model.J, model.K, model.S, model.A, model.tol)
    f = model.E_s @ y
    beta = basis.AB1_pinv @ f
    d_sigma = basis.B_s2 @ beta
    d_qr = model.S @ d_sigma
    d_xi = basis.B_s3 @ beta
    d_tau = model.J.T @ model.F @ d_qr
    d_q = d_qr - C_q @ d_tau
    return SynergyResponse(
        f=f,
        delta_sigma=d_sigma,
        delta_q_r=d_qr,
        delta_xi_E=d_xi,
        delta_q=d_q,
        delta_tau=d_tau,
        delta_eta=model.S.T @ d_tau,
    )
