"""Optimal contact forces for the view: one GFO solution (paper (34)) per synergy count."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.grasp import Grasp
from .scene import ForceFrame


def synergy_counts(grasp: Grasp, synergies: int | None) -> list[int]:
    """Synergy counts 1..N the view steps through (N = all synergies if not given)."""
    n_syn = grasp.S_full.shape[1]
    if synergies is None:
        return list(range(1, n_syn + 1))
    if isinstance(synergies, bool) or not isinstance(synergies, int | np.integer):
        raise InputError(f"synergies: expected a whole number 1..{n_syn}, got {synergies!r}")
    if not 1 <= synergies <= n_syn:
        raise InputError(
            f"synergies: expected a number of synergies 1..{n_syn}, got {synergies}; "
            "the grasp has that many synergies"
        )
    return list(range(1, int(synergies) + 1))


def optimal_force_frames(grasp: Grasp, cost, synergies: int | None = None) -> list[ForceFrame]:
    """One :class:`ForceFrame` per synergy count s = 1..N: the GFO optimum (34) for ``cost``.

    Parameters
    ----------
    grasp : Grasp
        Its ``mu``, ``mu_t``, ``f_min``, ``f_max`` and ``w_E`` set the problem.
    cost : str or synergrasp.forces.optimize.Cost
        ``"f2"``, ``"finf"``, ``"tau2"`` or ``"eta2"``.
    synergies : int, optional
        N, the largest number of synergies engaged (default: all).

    A count at which the problem has no solution (infeasible, not force-closure) gives a frame
    with ``forces = None``, the status and its reason; it is drawn without arrows.
    """
    from ..forces.optimize import Cost, optimize_forces

    cost = Cost.parse(cost)
    frames = []
    for s in synergy_counts(grasp, synergies):
        res = optimize_forces(grasp, cost, first=s)
        status = res.status.value
        if not res.status.has_solution or res.value is None:
            label = f"s = {s}: {status} ({res.reason})" if res.reason else f"s = {s}: {status}"
            frames.append(ForceFrame(s, status, None, None, None, label))
            continue
        unit = "N" if cost in (Cost.F2, Cost.FINF) else "N·m"
        label = f"s = {s}, {cost.value} = {res.value:.4g} {unit} ({status})"
        frames.append(ForceFrame(s, status, float(res.value), res.f_palm, res.m_palm, label))
    return frames
