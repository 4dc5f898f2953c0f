"""Optimal contact forces for the view: one GFO solution (paper (34)) per synergy count."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..grasp import Grasp
from .scene import ForceFrame, contact_forces_in_palm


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
    cost : str or synergrasp.optimize.Cost
        ``"f2"``, ``"finf"``, ``"tau2"`` or ``"eta2"``.
    synergies : int, optional
        N, the largest number of synergies engaged (default: all).

    A count at which the program has no solution gives a frame with ``forces = None`` and the
    solver's status; it is drawn without arrows.
    """
    from ..optimize import Cost, optimize_grasp_forces

    cost = Cost.parse(cost)
    frames = []
    for s in synergy_counts(grasp, synergies):
        res = optimize_grasp_forces(grasp, cost, first=s)
        status = res.status.value
        if res.f is None:
            frames.append(ForceFrame(s, status, None, None, None, f"s = {s}: {status}"))
            continue
        forces, moments = contact_forces_in_palm(grasp, res.f)
        label = f"s = {s}, {cost.value} = {res.value:.4g} ({status})"
        frames.append(ForceFrame(s, status, float(res.value), forces, moments, label))
    return frames
