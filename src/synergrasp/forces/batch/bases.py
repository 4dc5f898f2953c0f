"""Internal-force bases for a whole batch of synergy subsets at once.

Every subset ``S_sub`` (n, s) of the columns of one full synergy matrix shares the grasp's
``F = (I - G_K^R G) K J`` (13), so ``F_s = F S_sub`` (12) for all subsets of one size is one
stack (B, c, s) and their bases ``E_s`` come from one stacked SVD. The rank decision is the
core's (:mod:`synergrasp.linalg`): a singular value counts when it exceeds
``max(rtol * max(sigma_max, ||K J S_sub||_2), atol)``, exactly as in
:func:`synergrasp.model.subspaces.internal_forces`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...linalg import RankTol, _tol, numerical_rank, stacked_ranks
from ...model._threads import blas_single_thread
from ...model.subspaces import force_maps


@dataclass(frozen=True, eq=False)
class SharedModel:
    """What every synergy subset of one grasp shares.

    ``G`` (6, c), ``J`` (c, n) m/rad, ``K`` (c, c) N/m, ``G_KR`` (c, 6) (11), ``KJ = K J``
    (c, n) and ``F`` (c, n) N/rad (13), all in contact frames / the palm frame P as in
    :class:`~synergrasp.model.subspaces.InternalForces`; ``rank_G``; ``tol`` the rank tolerance.
    """

    G: np.ndarray
    J: np.ndarray
    K: np.ndarray
    G_KR: np.ndarray
    KJ: np.ndarray
    F: np.ndarray
    rank_G: int
    tol: RankTol

    @property
    def KJ_norm(self) -> float:
        """``||K J||_2``."""
        return float(np.linalg.norm(self.KJ, 2))


def shared_model(G, J, K, tol: RankTol | float | None = None) -> SharedModel:
    """The :class:`SharedModel` of a grasp's ``G`` (6, c), ``J`` (c, n), ``K`` (c, c)."""
    G, J, K = (np.asarray(a, dtype=float) for a in (G, J, K))
    tol = _tol(tol)
    G_KR, KJ, F = force_maps(G, J, K, tol)
    return SharedModel(G, J, K, G_KR, KJ, F, numerical_rank(G, tol), tol)


def subset_bases(
    model: SharedModel, S_full, subsets: Sequence[Sequence[int]]
) -> tuple[list[np.ndarray], np.ndarray]:
    """``E_s`` (c, e_s) for every subset, by stacked SVDs grouped by subset size.

    Parameters
    ----------
    model : SharedModel
    S_full : array_like, shape (n, n_syn)
        The full synergy matrix.
    subsets : sequence of sequences of int
        0-based column indices of ``S_full``, one sequence per subset (non-empty).

    Returns
    -------
    E : list of ndarray (c, e_s)
        Orthonormal bases of range(F S_sub), in the order of ``subsets``.
    e_s : ndarray of int, shape (B,)
    """
    return model_subset_bases([model], S_full, np.zeros(len(subsets), dtype=int), subsets)


def model_subset_bases(
    models: Sequence[SharedModel], S_full, which, subsets: Sequence[Sequence[int]]
) -> tuple[list[np.ndarray], np.ndarray]:
    """:func:`subset_bases` of pairs (model ``which[i]``, subset ``subsets[i]``) of several
    models of one hand (same ``c``, ``n`` and rank tolerance, e.g. the object offsets of a
    sweep), by stacked SVDs grouped by subset size across the models.

    BLAS is held at one thread (:func:`synergrasp.model._threads.blas_single_thread`): the
    stacked SVDs are one small LAPACK call per matrix, which a threaded BLAS only slows down
    (all 32,767 subsets of the power grasp: 0.66 s -> 0.53 s, same run, load ~3.5).
    """
    with blas_single_thread():
        return _model_subset_bases(models, S_full, which, subsets)


def _model_subset_bases(models, S_full, which, subsets) -> tuple[list[np.ndarray], np.ndarray]:
    S_full = np.asarray(S_full, dtype=float)
    which = np.asarray(which, dtype=int)
    B = len(subsets)
    E: list[np.ndarray | None] = [None] * B
    e_s = np.zeros(B, dtype=int)
    sizes = np.array([len(sub) for sub in subsets], dtype=int)
    ST = S_full.T
    tol = models[0].tol
    F = np.stack([m.F for m in models])  # (M, c, n)
    KJ_F = np.array([np.linalg.norm(m.KJ) for m in models])  # Frobenius >= 2-norm
    for s in np.unique(sizes):
        idx = np.nonzero(sizes == s)[0]
        cols = np.array([subsets[int(i)] for i in idx], dtype=int)  # (b, s)
        S_stack = np.swapaxes(ST[cols], 1, 2)  # (b, n, s)
        w = which[idx]
        F_s = (F[w[0]] @ S_stack) if np.all(w == w[0]) else np.matmul(F[w], S_stack)
        U, sv, _ = np.linalg.svd(F_s, full_matrices=False)
        # The reference ||K J S_sub||_2 matters only if a singular value lies between
        # rtol * sigma_max and rtol * ref; bound ref from above first, compute it where needed.
        ref_ub = KJ_F[w] * np.linalg.norm(S_stack, axis=(1, 2))
        r = stacked_ranks(sv, tol, ref_ub)
        unsure = np.nonzero(r != stacked_ranks(sv, tol))[0]
        if unsure.size:
            KJ = np.stack([models[int(m)].KJ for m in w[unsure]])
            ref = np.linalg.svd(KJ @ S_stack[unsure], compute_uv=False)[:, 0]
            r[unsure] = stacked_ranks(sv[unsure], tol, ref)
        for j, i in enumerate(idx):
            E[i] = U[j, :, : r[j]]
            e_s[i] = r[j]
    return E, e_s  # type: ignore[return-value]
