"""Stacked kernels of the grasp model: G, J, K and E_s of B grasps in array code.

The same formulas as the per-grasp functions, evaluated for B instances with k contacts at once
(every array has a leading B axis; inputs are already checked float arrays):

- G (6, c), (43)-(46) (:func:`~synergrasp.model.grasp_matrix.grasp_matrix`): the contact's
  block ``[R_PC ; [p_PC - p_PE]x R_PC]`` (plus ``[0 ; n]`` for a soft finger, the normal column
  only for a frictionless one), built for all contacts as one (B, k, 6, 4) array and gathered to
  the columns the contact types keep;
- J (c, n), (48)-(52) (:func:`~synergrasp.model.hand_jacobian.hand_jacobian`): per contact
  ``R_PC^T Jv`` (and ``n^T Jw``), ``Jv_j = z_j × (p_PC - o_j)`` for the revolute joints moving
  the contact's link (``z_j`` for a prismatic one), times the coupling C;
- K (c, c), (6) (:func:`~synergrasp.model.stiffness.contact_stiffness`):
  ``K = (C_s + J C_q J^T)^-1`` (plus ``J S C_z S^T J^T`` for compliant synergies,
  :mod:`synergrasp.model.compliance`), by stacked Cholesky;
- E_s (c, e_s), (12)-(13) (:func:`~synergrasp.model.subspaces.internal_forces`): an
  orthonormal basis of range ``F_s``, ``F_s = (I - G_K^R G) K J S``, from the null space of
  ``G W`` (``K = W W^T``) and an (h, s) SVD, h = dim null(G) (:func:`stacked_active_basis`):
  SVDs of (6, c) and (h, s) matrices only, never of a (c, s) or (c, c) one.
"""

from __future__ import annotations

import numpy as np

from ..linalg import RankTol, stacked_ranks
from .contacts import ContactType
from .placement_batch import cross

_COLS = {ContactType.HARD_FINGER: (0, 1, 2), ContactType.SOFT_FINGER: (0, 1, 2, 3)}
_COLS[ContactType.FRICTIONLESS] = (2,)


def component_index(types) -> tuple[np.ndarray, np.ndarray]:
    """``(contact, component)`` (c,) each: which of the 4 stacked components (t1, t2, n, spin)
    of which contact every row of J / column of G is."""
    kc = [(i, j) for i, t in enumerate(types) for j in _COLS[ContactType(t)]]
    return np.array([i for i, _ in kc], dtype=int), np.array([j for _, j in kc], dtype=int)


def stacked_G(p_PC, R_PC, p_PE, kidx, cidx) -> np.ndarray:
    """G (B, 6, c) from points (B, k, 3) m, frames (B, k, 3, 3) and centres (B, 3) m."""
    r = p_PC - p_PE[:, None, :]
    Rt = np.swapaxes(R_PC, -1, -2)  # rows t1, t2, n
    full = np.zeros(R_PC.shape[:2] + (4, 6))  # (B, k, component, wrench)
    full[..., :3, :3] = Rt
    full[..., :3, 3:] = cross(r[:, :, None, :], Rt)
    full[..., 3, 3:] = R_PC[..., 2]
    return np.swapaxes(full[:, kidx, cidx], 1, 2)


def stacked_Jq(z, o, moves, revolute, p_PC, R_PC, kidx, cidx) -> np.ndarray:
    """J_q (B, c, n_joints) from joint axes z and points o (B or 1, n_joints, 3), the mask
    ``moves`` (k, n_joints) of joints moving each contact's link, the revolute mask (n_joints,),
    contact points (B, k, 3) m and frames (B, k, 3, 3)."""
    rev = (moves & revolute)[..., None]
    pri = (moves & ~revolute)[..., None]
    zk = z[:, None]  # (B, 1, nq, 3)
    Jv = np.where(rev, cross(zk, p_PC[:, :, None, :] - o[:, None]), 0.0)
    if pri.any():
        Jv = Jv + np.where(pri, zk, 0.0)
    rows = np.empty(Jv.shape[:2] + (4, Jv.shape[2]))  # (B, k, component, nq)
    rows[:, :, :3] = np.swapaxes(R_PC, -1, -2) @ np.swapaxes(Jv, -1, -2)
    rows[:, :, 3] = np.where(rev[..., 0], (z[:, None] @ R_PC[..., 2:3])[..., 0], 0.0)
    return rows[:, kidx, cidx]


def stacked_K(J, C_s, C_q, JS=None, k_z=np.inf) -> tuple[np.ndarray, np.ndarray]:
    """``K = (C_s + J C_q J^T [+ J S S^T J^T / k_z])^-1`` (B, c, c) N/m for J (B, c, n) m/rad,
    C_s (c, c) m/N, C_q (n, n) rad/(N·m) (6), and a square factor W (B, c, c) with
    ``K = W W^T`` (``W = L^-T`` for the Cholesky factor L of ``K^-1``)."""
    M = (J @ C_q) @ np.swapaxes(J, -1, -2) + C_s
    if JS is not None and np.isfinite(k_z):
        M = M + (JS @ np.swapaxes(JS, -1, -2)) / k_z
    M = 0.5 * (M + np.swapaxes(M, -1, -2))
    Linv = np.linalg.inv(np.linalg.cholesky(M))
    W = np.swapaxes(Linv, -1, -2)
    return W @ Linv, W


def stacked_active_basis(G, W, JS, tol: RankTol) -> tuple[np.ndarray, np.ndarray]:
    """``E_s`` of B grasps (12)-(13) from G (B, 6, c), a factor W (B, c, c) of the contact
    stiffness ``K = W W^T`` (N/m) and ``J S`` (B, c, s) m/rad.

    With ``G_K^R = W (G W)^+`` (11) (any square factor of K gives it, and ``G W`` has the
    singular values of ``(G K G^T)^1/2`` whichever it is), ``I - G_K^R G = W N N^T W^-1`` for
    an orthonormal basis N (c, h) of null(G W), so::

        F_s = (I - G_K^R G) K J S = (W N) (N^T W^T J S)

    and with ``W N = Q R`` (thin QR, Q (c, h)) ``F_s = Q (R N^T W^T J S)``: the singular values
    and left singular vectors of F_s come from the (h, s) matrix ``R N^T W^T J S`` (h = c -
    rank G, 3 for the cherry), never from a (c, s) or (c, c) SVD. ``E_s = Q U[:, :e_s]``; ranks
    by the rule of :mod:`synergrasp.linalg`, rank G W with reference 0 (as ``pinv``), e_s with
    reference ``||K J S||_2`` (as ``internal_forces``; bounded from above by the Frobenius norm,
    computed exactly only where the bound could change the rank).

    Returns ``E`` (B, c, min(c, s)) with orthonormal columns ``E[b, :, :e_s[b]]`` (the rest
    zero) and ``e_s`` (B,) int.
    """
    B, c, s = JS.shape
    E = np.zeros((B, c, min(c, s)))
    e_s = np.zeros(B, dtype=int)
    if c == 0 or s == 0:
        return E, e_s
    _, sv, Vt = np.linalg.svd(G @ W, full_matrices=True)
    rank_G = stacked_ranks(sv, tol)
    WtJS = np.swapaxes(W, -1, -2) @ JS
    KJS = W @ WtJS
    ref_ub = np.sqrt(np.sum(KJS * KJS, axis=(1, 2)))  # Frobenius >= 2-norm
    for r in np.unique(rank_G) if B > 1 else rank_G:
        idx = np.flatnonzero(rank_G == r) if B > 1 else np.zeros(1, dtype=int)
        if r >= c:
            continue  # null(G) = {0}: no internal force
        N = np.swapaxes(Vt[idx, r:], -1, -2)  # (b, c, h)
        Q, R = np.linalg.qr(W[idx] @ N)
        U, sv_F, _ = np.linalg.svd(R @ (np.swapaxes(N, -1, -2) @ WtJS[idx]), full_matrices=False)
        e = stacked_ranks(sv_F, tol, ref_ub[idx])
        unsure = np.flatnonzero(e != stacked_ranks(sv_F, tol))
        if unsure.size:
            ref = np.linalg.svd(KJS[idx[unsure]], compute_uv=False)[:, 0]
            e[unsure] = stacked_ranks(sv_F[unsure], tol, ref)
        basis = Q @ U  # (b, c, min(h, s))
        k = basis.shape[2]
        E[idx, :, :k] = np.where(np.arange(k) < e[:, None, None], basis, 0.0)
        e_s[idx] = e
    return E, e_s
