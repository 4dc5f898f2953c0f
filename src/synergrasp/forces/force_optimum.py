"""The result of a grasping force optimisation (34): :class:`ForceOptimum`.

Its own module so that :mod:`synergrasp.forces.optimize` (the solution paths) stays small; it is
re-exported there and from :mod:`synergrasp.forces`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gfo_program import Cost
from .status import Status


@dataclass(frozen=True, eq=False)
class ForceOptimum:
    """Result of a grasping force optimisation (34).

    Arrays are None when ``status`` has no solution. Shapes: c components, k contacts, e_s
    internal-force coordinates, n hand coordinates, s synergies.

    Attributes
    ----------
    status : Status
        OPTIMAL, INACCURATE, INFEASIBLE, NOT_FORCE_CLOSURE or SOLVER_FAILURE.
    cost : Cost
    reason : str
    value : float or None
        ``Psi`` at the optimum: N for f2 and finf, N·m for tau2 and eta2.
    y : ndarray (e_s,)
    f : ndarray (c,)
        Contact forces ``f0 + E_s y`` (N; soft-finger ``m_n`` in N·m), contact frames.
    f_contact : tuple of k ndarrays
        ``f`` per contact, in its contact frame.
    f_palm : ndarray (k, 3) or None
        Each contact's force in the palm frame P (N) (grasp-level call only).
    m_palm : ndarray (k, 3) or None
        Each contact's moment ``m_n n`` in P (N·m), zero for non-soft contacts (grasp level).
    tau : ndarray (n,) or None
        ``J^T f`` (N·m), when J is known.
    eta : ndarray (s,) or None
        ``S^T J^T f``, when J and S are known.
    delta_sigma : ndarray (s,) or None
        Synergy command (23) producing the internal part ``E_s y`` (grasp level).
    delta_xi_E : ndarray (6,) or None
        Object displacement (25) (m, rad) that goes with it (grasp level).
    cone_violation : float or None
        ``max_i`` cone residual (N): ``<= 0`` when every force is in its cone.
    normal_margin : float or None
        ``min_i (f_n,i - f_min)`` (N): ``>= 0`` when every normal force is at least f_min.
    force_excess : float or None
        ``max_i (||f_i|| - f_max)`` (N), ``-inf`` without an upper bound.
    dual_cone : ndarray (c,) or None
        Duals of the cone rows (cone-vector coordinates ``u = T f``, per-contact blocks).
    dual_f_min : ndarray (k,) or None
        Duals of ``f_n >= f_min`` (>= 0; zero where the bound is slack).
    dual_f_max : ndarray (k, 4) or None
        Duals of the ``f_max`` SOC rows, zero-padded for frictionless contacts.
    solver_status : str
    iterations : int
    solve_time : float
        Clarabel's own solve time (s).
    solver_attempt : int
        Which attempt produced the answer (1: the reused solver, 2: the fresh retry of
        :mod:`synergrasp.forces.conic`; 0 without a solve).
    torque_excess : float or None
        ``max_j (|tau_j| - tau_max_j)`` (N·m) over the limited coordinates: ``<= 0`` when every
        limit holds; None without limits (or without a solution).
    dual_tau_max : ndarray (n, 2) or None
        Duals of ``tau_j <= tau_max_j`` and ``-tau_j <= tau_max_j`` (>= 0, zero where slack and
        for unlimited coordinates); None without limits.
    method : str
        The path that answered: ``"clarabel"``, ``"fast"`` or ``"structured"``
        (:func:`~synergrasp.forces.optimize.solve_gfo`).
    fallback : str or None
        Why a ``method="fast"`` (or ``"structured"``) call was answered by another path than
        the one asked for (None otherwise).
    """

    status: Status
    cost: Cost
    reason: str
    value: float | None = None
    y: np.ndarray | None = None
    f: np.ndarray | None = None
    f_contact: tuple | None = None
    f_palm: np.ndarray | None = None
    m_palm: np.ndarray | None = None
    tau: np.ndarray | None = None
    eta: np.ndarray | None = None
    delta_sigma: np.ndarray | None = None
    delta_xi_E: np.ndarray | None = None
    cone_violation: float | None = None
    normal_margin: float | None = None
    force_excess: float | None = None
    dual_cone: np.ndarray | None = None
    dual_f_min: np.ndarray | None = None
    dual_f_max: np.ndarray | None = None
    solver_status: str = "not called"
    iterations: int = 0
    solve_time: float = 0.0
    solver_attempt: int = 0
    torque_excess: float | None = None
    dual_tau_max: np.ndarray | None = None
    method: str = "clarabel"
    fallback: str | None = None


__all__ = ["ForceOptimum"]
