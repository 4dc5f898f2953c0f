"""Internal-force bases for a whole batch of synergy subsets at once.

Every subset ``S_sub`` (n, s) of the columns of one full synergy matrix shares the grasp's
``F = (I - G_K^R G) K J`` (13), so ``F_s = F S_sub`` (12) of a subset is its prefix's ``F_s``
and one more column. Bases ``E_s`` of ``range(F_s)`` come from Gram-Schmidt over the prefixes
(:func:`_prefix_bases`, ``O(c s)`` per subset) wherever ``F_s`` is certified of full column
rank by the core's rule, and from one stacked SVD per subset size for the rest (rank-deficient
or nearly so). The rank decision is the core's (:mod:`synergrasp.linalg`): a singular value
counts when it exceeds ``max(rtol * max(sigma_max, ||K J S_sub||_2), atol)``, exactly as in
:func:`synergrasp.model.subspaces.internal_forces`. All 32,767 subsets of the power grasp:
0.54-0.62 s by SVDs alone, 0.08-0.12 s now (the 121 subsets of 13 or more synergies, whose
``F_s`` has rank 12, go to the SVDs).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...linalg import RankTol, _tol, column_basis, numerical_rank, stacked_ranks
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
    """``E_s`` (c, e_s) for every subset (Gram-Schmidt where certified, else stacked SVDs).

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
    sweep), batched across the models (Gram-Schmidt where certified, else stacked SVDs).

    BLAS is held at one thread (:func:`synergrasp.model._threads.blas_single_thread`): the
    stacked SVDs are one small LAPACK call per matrix, which a threaded BLAS only slows down
    (all 32,767 subsets of the power grasp: 0.66 s -> 0.53 s, same run, load ~3.5).
    """
    with blas_single_thread():
        return _model_subset_bases(models, S_full, which, subsets)


#: A Gram-Schmidt basis is kept only where the certified lower bound on ``sigma_min(F S_sub)``
#: exceeds this multiple of the rank threshold's upper bound (:func:`_prefix_bases`); the
#: factor covers the round-off of the bound itself (relative ``~ s eps cond``, below 1e-5 for
#: any certified subset, whose condition number is below ``1 / (CERTIFY_FACTOR rtol)``).
CERTIFY_FACTOR = 10.0
#: Use the Gram-Schmidt path where it is certified (False: stacked SVDs for every subset, the
#: former path; kept for ``benchmarks/bench_sweep.py``'s same-run baseline and the tests).
PREFIX_BASES = True
#: Subsets spanning all of ``range(F)`` share one basis object (:func:`_share_full_range`).
SHARE_FULL_RANGE = True


def _model_subset_bases(models, S_full, which, subsets) -> tuple[list[np.ndarray], np.ndarray]:
    S_full = np.asarray(S_full, dtype=float)
    which = np.asarray(which, dtype=int)
    B = len(subsets)
    E: list[np.ndarray | None] = [None] * B
    e_s = np.zeros(B, dtype=int)
    sizes = np.array([len(sub) for sub in subsets], dtype=int)
    smax = int(sizes.max()) if B else 0
    flat = np.fromiter(itertools.chain.from_iterable(subsets), dtype=int, count=int(sizes.sum()))
    n_syn = S_full.shape[1]
    if flat.size and (flat.min() < 0 or flat.max() >= n_syn):
        bad = int(flat[(flat < 0) | (flat >= n_syn)][0])
        raise InputError(
            f"subsets: expected 0-based column indices of S_full (0 to {n_syn - 1}), got {bad}; "
            "pass each subset as the columns it engages"
        )
    P = np.full((B, smax), -1, dtype=int)  # the subsets' columns, row by row, -1 after the end
    P[np.arange(smax) < sizes[:, None]] = flat
    tol = models[0].tol
    F = np.stack([m.F for m in models])  # (M, c, n)
    KJ_F = np.array([np.linalg.norm(m.KJ) for m in models])  # Frobenius >= 2-norm
    done = (
        _prefix_bases(F @ S_full, S_full, KJ_F, tol, which, P, sizes, E, e_s)
        if PREFIX_BASES
        else np.zeros(B, dtype=bool)
    )
    rest = np.nonzero(~done)[0]
    ST = S_full.T
    for s in np.unique(sizes[rest]):
        idx = rest[sizes[rest] == s]
        S_stack = np.swapaxes(ST[P[idx, :s]], 1, 2)  # (b, n, s)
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
    if SHARE_FULL_RANGE:
        _share_full_range(models, which, E, e_s)
    return E, e_s  # type: ignore[return-value]


def _share_full_range(models, which, E, e_s) -> None:
    """Give every subset whose ``e_s`` equals ``rank F`` its model's basis of ``range(F)``
    (the core's ``E``, :func:`synergrasp.linalg.column_basis` of ``F`` with the reference
    ``||K J||_2``), one array object per model: ``range(F S_sub)`` lies in ``range(F)``, so
    with the same dimension (both ranks by the core's rule) they are the same subspace, and
    such subsets pose the same programs (the batched solvers solve an ``E_s`` object shared by
    several instances once, :meth:`.instances.Instances.duplicates`)."""
    # rank F >= every e_s of the model: only a model with two or more subsets at its largest
    # e_s can share (a sweep over object offsets has one subset per model: no SVD of F there)
    e_max = np.zeros(len(models), dtype=int)
    np.maximum.at(e_max, which, e_s)
    at_max = e_s == e_max[which]
    n_at_max = np.bincount(which[at_max], minlength=len(models))
    for m in np.nonzero(n_at_max >= 2)[0].tolist():
        model = models[m]
        U = column_basis(model.F, model.tol, float(np.linalg.norm(model.KJ, 2)))
        if U.shape[1] == e_max[m]:
            for i in np.nonzero(at_max & (which == m))[0].tolist():
                E[i] = U


def _prefix_bases(FS, S_full, KJ_F, tol: RankTol, which, P, sizes, E, e_s) -> np.ndarray:
    """Bases of the subsets whose ``F S_sub`` is certified of full column rank, by Gram-Schmidt
    over their prefixes; fills ``E`` and ``e_s`` there and returns where (B,) bool.

    A subset ``(j_1, ..., j_s)`` (columns of ``S_full``) extends its prefix ``(j_1, ...,
    j_{s-1})`` by one column ``v = F S_full[:, j_s]`` (c,): with the prefix's orthonormal ``Q``
    (c, s - 1), ``p = Q^T v`` and ``rho = ||v - Q p||`` (classical Gram-Schmidt, applied twice,
    which keeps ``Q`` orthonormal to round-off), ``F S_sub = [Q, q] R`` with ``R = [[R', p],
    [0, rho]]``. The same recurrence updates ``R^-1`` and ``||R^-1||_F``, and
    ``sigma_min(F S_sub) = 1 / ||R^-1||_2 >= 1 / ||R^-1||_F``. The core's rule
    (:func:`synergrasp.model.subspaces.internal_forces`, :mod:`synergrasp.linalg`) counts a
    singular value when it exceeds ``max(rtol * max(sigma_max, ||K J S_sub||_2), atol)``; with
    ``sigma_max <= ||F S_sub||_F`` and ``||K J S_sub||_2 <= ||K J||_F ||S_sub||_F`` that
    threshold is bounded above, and where the lower bound on ``sigma_min`` exceeds
    :data:`CERTIFY_FACTOR` times the upper bound on the threshold, the rank is ``s`` by the core's
    rule and ``Q`` (c, s) is an orthonormal basis of ``range(F S_sub)`` (the core's ``E_s`` up to
    an orthogonal change of coordinates, which no program's optimum depends on). A subset whose
    prefix is not certified is not either (its rank is decided by the SVD path). Costs
    ``O(c s)`` per subset and prefix instead of an SVD each.
    """
    B = P.shape[0]
    done = np.zeros(B, dtype=bool)
    c, n_col = FS.shape[1], FS.shape[2]
    s_norm2 = np.sum(S_full * S_full, axis=0)  # (n_syn,)
    prev_of_row = np.full(B, -1, dtype=int)
    Q = np.zeros((1, c, 0))
    Rinv = np.zeros((1, 0, 0))
    nf2 = fro2 = s2 = np.zeros(1)
    cert = np.ones(1, dtype=bool)
    for k in range(1, P.shape[1] + 1):
        rows = np.nonzero(sizes >= k)[0]
        # a prefix is (its parent prefix, its last column): one integer key per row
        up = which[rows] if k == 1 else prev_of_row[rows]
        _, first, inv = np.unique(
            up * n_col + P[rows, k - 1], return_index=True, return_inverse=True
        )
        inv = inv.reshape(-1)
        parent = np.zeros(first.size, dtype=int) if k == 1 else up[first]
        m, j = which[rows[first]], P[rows[first], k - 1]
        ok = cert[parent]
        Qp, Rp = Q[parent], Rinv[parent]  # (b, c, k - 1), (b, k - 1, k - 1)
        v = FS[m, :, j]  # (b, c)
        p = np.einsum("bck,bc->bk", Qp, v)
        w = v - np.einsum("bck,bk->bc", Qp, p)
        p2 = np.einsum("bck,bc->bk", Qp, w)
        w -= np.einsum("bck,bk->bc", Qp, p2)
        p += p2
        rho = np.sqrt(np.einsum("bc,bc->b", w, w))
        ok &= rho > 0.0
        inv_rho = 1.0 / np.where(ok, rho, 1.0)
        Rp_p = np.einsum("bij,bj->bi", Rp, p)
        Q = np.concatenate([Qp, (w * inv_rho[:, None])[:, :, None]], axis=2)
        Rinv = np.zeros((first.size, k, k))
        Rinv[:, : k - 1, : k - 1] = Rp
        Rinv[:, : k - 1, k - 1] = -Rp_p * inv_rho[:, None]
        Rinv[:, k - 1, k - 1] = inv_rho
        nf2 = nf2[parent] + (np.einsum("bi,bi->b", Rp_p, Rp_p) + 1.0) * inv_rho**2
        fro2 = fro2[parent] + np.einsum("bc,bc->b", v, v)
        s2 = s2[parent] + s_norm2[j]
        thr_ub = np.maximum(tol.rtol * np.maximum(np.sqrt(fro2), KJ_F[m] * np.sqrt(s2)), tol.atol)
        cert = ok & np.isfinite(nf2) & (1.0 / np.sqrt(nf2) > CERTIFY_FACTOR * thr_ub)
        prev_of_row[:] = -1
        prev_of_row[rows] = inv
        ends = rows[sizes[rows] == k]
        ends = ends[cert[prev_of_row[ends]]]
        for i, node in zip(ends.tolist(), prev_of_row[ends].tolist(), strict=True):
            E[i] = Q[node]
        e_s[ends] = k
        done[ends] = True
    return done
