"""Synergies from recorded postures: principal component analysis (Santello et al. 1998).

Given N postures ``Q`` (N, n) in rad, the synergies are the principal directions of the centred
postures ``Q - 1 q_mean^T``: with joint weights ``w`` (n,) > 0 (e.g. to give a joint measured
in other units or with more noise less say) the principal directions of
``(Q - 1 q_mean^T) diag(sqrt(w))``, mapped back by ``diag(1 / sqrt(w))``::

    (Q - 1 q_mean^T) W^(1/2) = U Sigma V^T,     S = W^(-1/2) V[:, :k],
    explained variance lambda_i = Sigma_ii^2 / (N - 1)   (rad², weighted)

Without weights ``S`` is orthonormal; with weights ``S^T W S = I`` (orthonormal in the weighted
metric). Column signs are fixed so that each column's largest-magnitude entry is positive.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..checks import check_array
from ..errors import InputError, SynergyWarning
from .synergies import SynergyBasis

#: ``max |S^T S - I|`` above which a synergy matrix counts as not orthonormal.
ORTHONORMAL_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class SynergyPCA:
    """Synergies fitted to postures by :func:`synergies_from_postures`.

    - ``S`` (n, k): synergies, rad per unit activation (S1 first, decreasing variance);
    - ``q_mean`` (n,) rad: the mean posture;
    - ``explained_variance`` (k,) rad²: variance along each synergy (weighted if ``weights``);
    - ``explained_ratio`` (k,): its fraction of the total variance;
    - ``weights`` (n,) or None; ``coordinate_names`` (n names) or ().
    """

    S: np.ndarray
    q_mean: np.ndarray
    explained_variance: np.ndarray
    explained_ratio: np.ndarray
    weights: np.ndarray | None
    coordinate_names: tuple[str, ...] = ()

    def basis(self, name: str = "pca") -> SynergyBasis:
        """The :class:`SynergyBasis` (S, q_mean) for a :class:`~synergrasp.model.grasp.Grasp`."""
        names = self.coordinate_names or tuple(f"q{i + 1}" for i in range(self.S.shape[0]))
        return SynergyBasis(S=self.S, q_mean=self.q_mean, coordinate_names=names, name=name)


def synergies_from_postures(Q, k: int, weights=None, coordinate_names=()) -> SynergyPCA:
    """The first ``k`` principal synergies of postures ``Q`` (N, n) in rad (module doc).

    Parameters
    ----------
    Q : array_like, shape (N, n)
        One posture per row, N >= 2.
    k : int
        Number of synergies, 1 <= k <= min(N - 1, n).
    weights : array_like, shape (n,), optional
        Positive joint weights.
    coordinate_names : sequence of str, optional
    """
    Q = check_array(Q, "postures", (None, None))
    N, n = Q.shape
    if N < 2:
        raise InputError(f"postures: expected at least 2 postures (rows), got {N}")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= min(N - 1, n):
        raise InputError(
            f"k: expected a number of synergies 1..{min(N - 1, n)} (at most one fewer than the "
            f"{N} postures and at most the {n} joints), got {k!r}"
        )
    if weights is None:
        w = np.ones(n)
    else:
        w = check_array(weights, "weights", (n,))
        if np.any(w <= 0):
            raise InputError(f"weights: expected positive joint weights, got min {w.min():g}")
    names = tuple(coordinate_names or ())
    if names and len(names) != n:
        raise InputError(f"coordinate_names: expected {n} names, got {len(names)}")
    q_mean = Q.mean(axis=0)
    sw = np.sqrt(w)
    _, sig, Vt = np.linalg.svd((Q - q_mean) * sw, full_matrices=False)
    V = Vt[:k].T
    sign = np.sign(V[np.argmax(np.abs(V), axis=0), np.arange(k)])
    V = V * np.where(sign == 0, 1.0, sign)
    var = sig**2 / (N - 1)
    total = float(var.sum())
    return SynergyPCA(
        S=V / sw[:, None],
        q_mean=q_mean,
        explained_variance=var[:k],
        explained_ratio=var[:k] / total if total > 0 else np.zeros(k),
        weights=None if weights is None else w,
        coordinate_names=names,
    )


def warn_if_not_orthonormal(S, source: str = "synergies") -> float:
    """Warn (:class:`SynergyWarning`) if the columns of ``S`` (n, s) are not orthonormal; return
    ``max |S^T S - I|``.

    What it changes: the paper builds ``S`` from columns of an orthogonal matrix, so that a unit
    activation moves the reference posture by 1 rad and synergies do not overlap. With other
    columns the subspaces (``E_s``, ``P_s``) and ranks are unchanged (they depend on range(S)
    only) but synergy commands, synergy forces ``eta = S^T tau`` and the ``||sigma||``-based
    quantities (manipulability) are in the columns' own scale.
    """
    S = np.asarray(S, dtype=float)
    dev = float(np.max(np.abs(S.T @ S - np.eye(S.shape[1])))) if S.size else 0.0
    if dev > ORTHONORMAL_TOL:
        warnings.warn(
            f"{source}: the synergy columns are not orthonormal (max |S^T S - I| = {dev:.3g}); "
            "ranks and internal-force subspaces depend only on their span, but synergy "
            "commands, synergy forces eta = S^T tau and manipulability are in the columns' own "
            "scale; orthonormalise them (numpy.linalg.qr) to use the paper's convention",
            SynergyWarning,
            stacklevel=2,
        )
    return dev
