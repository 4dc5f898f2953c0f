"""Postural synergies: the full synergy matrix, its mean posture and column selections.

The paper (Section 3) builds a reduced synergy matrix ``S`` (n, s) by taking columns of an
orthogonal n x n matrix; the reference posture moves as ``delta q_r = S delta sigma`` (8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._data import load_json
from ..checks import check_array
from ..errors import InputError

#: Santello's 15 measured coordinates in the paper's order (LA relative to the ring finger).
SANTELLO_COORDINATES = (
    "TR",
    "TA",
    "TM",
    "TI",
    "IA",
    "IM",
    "IP",
    "MM",
    "MP",
    "RA",
    "RM",
    "RP",
    "LA",
    "LM",
    "LP",
)


@dataclass(frozen=True, eq=False)
class SynergyBasis:
    """A full synergy matrix with the posture it is centred on.

    Attributes
    ----------
    S : ndarray, shape (n, n_syn)
        Columns are synergies in the hand's coordinates (rad per unit activation), S1 first.
    q_mean : ndarray, shape (n,)
        The mean posture in the hand's coordinates (rad).
    coordinate_names : tuple of str
        Row names of ``S``.
    name : str
    """

    S: np.ndarray
    q_mean: np.ndarray
    coordinate_names: tuple[str, ...]
    name: str = "synergies"

    @property
    def n_synergies(self) -> int:
        return self.S.shape[1]

    def select(self, first: int | None = None, subset: Sequence[int] | None = None) -> np.ndarray:
        """The synergy matrix of the first ``first`` columns or of ``subset`` (1-based); see
        :func:`select_synergies`."""
        return select_synergies(self.S, first=first, subset=subset)

    def posture(self, sigma=None) -> np.ndarray:
        """Reference posture ``q_mean + S[:, :len(sigma)] sigma`` (n,) in rad."""
        if sigma is None:
            return self.q_mean.copy()
        sigma = check_array(sigma, "sigma", (None,))
        if sigma.size > self.n_synergies:
            raise InputError(
                f"sigma: expected at most {self.n_synergies} activations, got {sigma.size}"
            )
        return self.q_mean + self.S[:, : sigma.size] @ sigma


def santello_synergies() -> SynergyBasis:
    """Santello et al. (1998) synergies, orthonormal 15 x 15, rows in the paper's order.

    ``S`` is exactly orthonormal (``|S^T S - I| < 3e-15``); its rows are
    :data:`SANTELLO_COORDINATES`, with little-finger abduction ``LA`` measured relative to the
    ring finger, as Santello recorded it. Columns are in SynGrasp's order (taken as the order of
    explained variance). ``q_mean`` is the mean over all of Santello's grasps, not the posture of
    any one object. Source: SynGrasp 2.2 (see ``data/PROVENANCE.md``).
    """
    d = load_json("santello_synergies.json")
    S = np.array(d["S15x15_orthonormal"]["data"], dtype=float)
    qm = np.array(d["qm15_mean_posture"]["data"], dtype=float)
    return SynergyBasis(S=S, q_mean=qm, coordinate_names=SANTELLO_COORDINATES, name="santello")


def select_synergies(S_full, first: int | None = None, subset: Sequence[int] | None = None):
    """Columns of a full synergy matrix.

    Parameters
    ----------
    S_full : array_like, shape (n, n_syn)
    first : int, optional
        Take S1..S_first.
    subset : sequence of int, optional
        Take these synergies, 1-based (``[1, 3, 4]`` = S1, S3, S4), in the order given.
        Give exactly one of ``first`` and ``subset``; with neither, all columns.

    Returns
    -------
    S : ndarray, shape (n, s)
    """
    S_full = check_array(S_full, "synergy matrix", (None, None))
    n_syn = S_full.shape[1]
    if first is not None and subset is not None:
        raise InputError("synergies: expected either first=N or subset=[...], got both")
    if subset is not None:
        idx = list(subset)
        if not idx:
            raise InputError("subset: expected at least one synergy index, got an empty list")
        for i in idx:
            if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 1 <= i <= n_syn:
                raise InputError(f"subset: expected synergy indices 1..{n_syn}, got {i!r}")
        if len(set(idx)) != len(idx):
            raise InputError(f"subset: expected distinct synergy indices, got {idx}")
        return S_full[:, [int(i) - 1 for i in idx]]
    if first is None:
        return S_full.copy()
    if (
        isinstance(first, bool)
        or not isinstance(first, int | np.integer)
        or not 1 <= first <= n_syn
    ):
        raise InputError(f"synergies: expected a number of synergies 1..{n_syn}, got {first!r}")
    return S_full[:, : int(first)]
