"""Grasping force optimisation (paper Definition 2, (34)), Clarabel called directly.

Find the internal-force coordinates ``y`` that minimise a cost ``Psi`` of the contact forces::

    f = f0 + E_s y,        f0 = G_K^R w_E (+ P_s z for a given preload z)           (11)
    minimise Psi(f)  s.t.  every f_i in its friction cone (synergrasp.forces.cones),
                           f_n,i >= f_min,   optionally ||f_i|| <= f_max

with ``Psi`` (:class:`Cost`) one of ``||f||_2`` (f2), ``max_j |f_j|`` (finf, over every
component of ``f``), ``||J^T f||_2`` (tau2, joint torques) and ``||S^T J^T f||_2`` (eta2,
synergy forces). ``||f_i||`` in the ``f_max`` bound is the norm of the contact's force
``(f_t1, f_t2, f_n)`` (N); a soft finger's moment ``m_n`` is not part of it **(choice)**.

Formulation (Clarabel's ``min ½ x^T P x + q^T x, A x + s = b, s in K``):

- f2, tau2, eta2 are solved as the equivalent QP ``min ½ ||W f||²`` with ``W = I, J^T, S^T J^T``
  (same minimiser as ``min ||W f||``; ``P = E_s^T W^T W E_s``), ``x = y``; for tau2 and eta2
  ``W`` is divided by its Frobenius norm first (same minimiser, an objective of order one), and
  the duals are those of this scaled QP;
- finf as the LP ``min r  s.t.  -r <= f_j <= r``, ``x = (y, r)``;
- rows, in order: the cone vectors ``u = T f`` of all contacts (:class:`ContactCones`; SOC
  blocks, a nonnegative row per frictionless contact); ``f_n - f_min >= 0`` (k rows); for
  finf, ``r - f_j >= 0`` then ``r + f_j >= 0`` (2c rows); with ``f_max``, per contact the SOC
  ``(f_max, f_t1, f_t2, f_n)`` (frictionless: ``(f_max, f_n)``).

Status rule (shared with the batched sweeper): rank G < 6 or e_s = 0 → NOT_FORCE_CLOSURE with no
solver call; a primal-infeasible program → NOT_FORCE_CLOSURE if :func:`force_closure_arrays`
says the grasp is not force-closure, else INFEASIBLE (e.g. ``f_max`` too small for ``f_min``,
or ``w_E`` too large); Clarabel "Solved" → OPTIMAL, "AlmostSolved" → INACCURATE, anything else
→ SOLVER_FAILURE — each after the retry policy of :mod:`synergrasp.forces.conic` (a non-final status
of the reused solver is retried once by a fresh solver; ``solver_attempt`` says which answered). Without an optimum the arrays are None and the cost is None: never NaN.
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..checks import check_array, check_nonnegative, check_rank_G, check_vector, parse_choice
from ..errors import InputError
from .closure import ClosureStatus, _closure, structural_reason
from .cones import NONNEG, SOC, ContactCones, contact_cones
from .conic import DEFAULT_CACHE, ConicPattern, SolverCache


class Cost(enum.Enum):
    """The cost ``Psi`` of (34); ``value`` is the name on the command line and in JSON."""

    F2 = "f2"
    FINF = "finf"
    TAU2 = "tau2"
    ETA2 = "eta2"

    @classmethod
    def parse(cls, value) -> Cost:
        return parse_choice(cls, value, "cost")


class GFOStatus(enum.Enum):
    """Outcome of a force optimisation; ``value`` is the name in JSON output."""

    OPTIMAL = "optimal"
    INACCURATE = "inaccurate"
    INFEASIBLE = "infeasible"
    NOT_FORCE_CLOSURE = "not_force_closure"
    SOLVER_FAILURE = "solver_failure"

    @property
    def has_solution(self) -> bool:
        return self in (GFOStatus.OPTIMAL, GFOStatus.INACCURATE)


@dataclass(frozen=True, eq=False)
class ForceOptimum:
    """Result of a grasping force optimisation (34).

    Arrays are None when ``status`` has no solution. Shapes: c components, k contacts, e_s
    internal-force coordinates, n hand coordinates, s synergies.

    Attributes
    ----------
    status : GFOStatus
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
    """

    status: GFOStatus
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


def cost_weight(cost: Cost, c: int, J=None, S=None) -> np.ndarray | None:
    """``W`` (r, c) with ``Psi = ||W f||_2`` (None for f2, meaning ``I``, and for finf):
    ``J^T`` for tau2, ``S^T J^T`` for eta2."""
    if cost in (Cost.F2, Cost.FINF):
        return None
    if J is None:
        raise InputError(f"cost {cost.value}: expected the hand Jacobian J (c x n), got none")
    J = check_array(J, "J", (c, None))
    if cost is Cost.TAU2:
        return J.T
    if S is None:
        raise InputError("cost eta2: expected the synergy matrix S (n x s), got none")
    S = check_array(S, "S", (J.shape[1], None))
    return S.T @ J.T


@dataclass(frozen=True, eq=False)
class GFOPlan:
    """The fixed part of the GFO program of one (cost, contacts, mu, mu_t, e_s, f_max bound)
    pattern, in Clarabel's form with ``x = y`` (or ``(y, r)`` for finf)::

        A = [L E_s, A_extra],   b = -L f0 + b_const(f_min, f_max)

    ``L`` (m, c) maps a force to the rows (see the module doc for their order), so every row is
    affine in ``f = f0 + E_s y``. ``fmin_rows`` and ``fmax_rows`` are where ``-f_min`` and
    ``f_max`` enter ``b``; ``fmax_duals`` (k, 4) the rows of each contact's ``f_max`` SOC
    (-1 padding for frictionless contacts).
    """

    cost: Cost
    cones: ContactCones
    e: int
    has_f_max: bool
    blocks: tuple
    L: np.ndarray
    A_extra: np.ndarray
    fmin_rows: np.ndarray
    fmax_rows: np.ndarray
    fmax_duals: np.ndarray
    pattern: ConicPattern

    @property
    def nvar(self) -> int:
        return self.e + self.A_extra.shape[1]

    def program(self, E_s, f0, f_min, f_max, W=None):
        """Dense ``(P, q, A, b)``; ``P`` None for finf. ``W`` (r, c) weights tau2/eta2."""
        m = self.L.shape[0]
        A = np.empty((m, self.nvar))
        A[:, : self.e] = self.L @ E_s
        A[:, self.e :] = self.A_extra
        b = -(self.L @ f0)
        b[self.fmin_rows] -= f_min
        b[self.fmax_rows] = f_max
        if self.cost is Cost.FINF:
            q = np.zeros(self.nvar)
            q[self.e] = 1.0
            return None, q, A, b
        if W is None:
            return E_s.T @ E_s, E_s.T @ f0, A, b
        WE = W @ E_s
        return WE.T @ WE, WE.T @ (W @ f0), A, b


def _layout(cones: ContactCones, cost: Cost, has_f_max: bool):
    """Cone blocks of the GFO program."""
    blocks = [*cones.cone_blocks(), (NONNEG, cones.k)]
    if cost is Cost.FINF:
        blocks.append((NONNEG, 2 * cones.c))
    if has_f_max:
        blocks += [(SOC, 2 if t.size == 1 else 4) for t in cones.types]
    return blocks


@functools.lru_cache(maxsize=512)
def gfo_plan(cost: Cost, cones: ContactCones, e: int, has_f_max: bool) -> GFOPlan:
    """The :class:`GFOPlan` of a pattern (cached)."""
    c, k = cones.c, cones.k
    blocks = _layout(cones, cost, has_f_max)
    m = sum(size for _, size in blocks)
    L = np.zeros((m, c))
    L[np.arange(c), cones.perm] = -cones.scale  # cone vectors u = T f
    L[c + np.arange(k), cones.normal] = -1.0  # f_n - f_min >= 0
    r = c + k
    A_extra = np.zeros((m, 1 if cost is Cost.FINF else 0))
    if cost is Cost.FINF:  # r - f_j >= 0, then r + f_j >= 0
        L[r + np.arange(c), np.arange(c)] = 1.0
        L[r + c + np.arange(c), np.arange(c)] = -1.0
        A_extra[r : r + 2 * c, 0] = -1.0
        r += 2 * c
    fmax_rows, fmax_duals = [], -np.ones((k, 4), dtype=int)
    if has_f_max:  # (f_max, f_t1, f_t2, f_n) in SOC
        for i in range(k):
            rows = cones.force_rows[cones.force_owner == i]
            fmax_rows.append(r)
            fmax_duals[i, : 1 + rows.size] = np.arange(r, r + 1 + rows.size)
            L[r + 1 + np.arange(rows.size), rows] = -1.0
            r += 1 + rows.size
    mask = np.hstack([(np.abs(L) @ np.ones((c, e))) != 0.0, A_extra != 0.0])
    P_mask = None if cost is Cost.FINF else np.ones((e, e), dtype=bool)
    return GFOPlan(
        cost=cost, cones=cones, e=e, has_f_max=has_f_max, blocks=tuple(blocks), L=L,
        A_extra=A_extra, fmin_rows=c + np.arange(k), fmax_rows=np.array(fmax_rows, dtype=int),
        fmax_duals=fmax_duals, pattern=ConicPattern(mask, blocks, P_mask),
    )  # fmt: skip


def _check_limits(f_min, f_max) -> tuple[float, float]:
    if not (isinstance(f_min, float) and math.isfinite(f_min) and f_min >= 0.0):
        f_min = check_nonnegative(f_min, "f_min")  # the slow path, with its error message
    f_max = math.inf if f_max is None else float(f_max)
    if math.isnan(f_max) or f_max <= 0.0:
        raise InputError(f"f_max: expected a number > 0 (N) or inf for none, got {f_max}")
    if f_min > f_max:
        raise InputError(f"f_min, f_max: expected f_min <= f_max, got {f_min} > {f_max}")
    return f_min, f_max


def optimize_forces_arrays(
    E_s,
    types: Sequence,
    mu: float,
    mu_t: float,
    rank_G: int,
    cost: Cost | str = Cost.F2,
    f0=None,
    f_min: float = 0.1,
    f_max: float = math.inf,
    J=None,
    S=None,
    cache: SolverCache | None = None,
) -> ForceOptimum:
    """Grasping force optimisation (34) from arrays.

    Parameters
    ----------
    E_s : array_like, shape (c, e_s)
        Active internal-force basis, contact frames.
    types : sequence of ContactType or str, length k
    mu, mu_t : float
        Friction (dimensionless) and torsional friction (m) coefficients.
    rank_G : int
        Rank of G (< 6: NOT_FORCE_CLOSURE, no solve).
    cost : Cost or str
        ``"f2"``, ``"finf"``, ``"tau2"`` (needs J) or ``"eta2"`` (needs J and S).
    f0 : array_like, shape (c,), optional
        Particular force ``G_K^R w_E (+ P_s z)`` (N), zero if omitted.
    f_min : float
        Least normal force (N).
    f_max : float
        Largest contact force norm (N); ``inf`` for no bound.
    J : array_like, shape (c, n), optional
        Hand Jacobian; gives ``tau`` and enables tau2/eta2.
    S : array_like, shape (n, s), optional
        Synergy matrix; gives ``eta`` and enables eta2.
    cache : SolverCache, optional
        Reusable solvers (module default if omitted): one per (cost, contact types, e_s,
        f_max bound or not); ``mu``, ``mu_t``, ``E_s``, ``f0`` and the limits are data.

    Returns
    -------
    ForceOptimum
        ``f_palm``, ``m_palm``, ``delta_sigma`` and ``delta_xi_E`` are None at this level.
    """
    cost = Cost.parse(cost)
    cones = contact_cones(types, mu, mu_t)
    E_s = check_array(E_s, "E_s", (cones.c, None))
    f0 = np.zeros(cones.c) if f0 is None else check_vector(f0, "f0", cones.c)
    f_min, f_max = _check_limits(f_min, f_max)
    W = cost_weight(cost, cones.c, J, S)
    return _optimize(cones, E_s, check_rank_G(rank_G), cost, f0, f_min, f_max, W, J, S, cache)


def _optimize(cones, E_s, rank_G, cost, f0, f_min, f_max, W, J, S, cache) -> ForceOptimum:
    e = E_s.shape[1]
    why = structural_reason(rank_G, e)
    if why is not None:
        return ForceOptimum(GFOStatus.NOT_FORCE_CLOSURE, cost, why)
    cache = DEFAULT_CACHE if cache is None else cache
    has_f_max = math.isfinite(f_max)
    plan = gfo_plan(cost, cones, e, has_f_max)
    solver = cache.get(("gfo", cost.value, cones.pattern, e, has_f_max), lambda: plan.pattern)
    # Scale the QP's cost to order one (same minimiser): ||J^T f|| is ~100 times smaller than
    # ||f||, and Clarabel's gap tolerances are absolute for objectives below one.
    W_unit = None if W is None else W / (np.linalg.norm(W) or 1.0)
    P, q, A, b = plan.program(E_s, f0, f_min, f_max, W_unit)
    sol = solver.solve(q, A, b, P)
    info: dict[str, Any] = dict(solver_status=sol.status, iterations=sol.iterations, solve_time=sol.solve_time,
                solver_attempt=sol.attempt)  # fmt: skip
    if sol.infeasible:
        closure = _closure(cones, E_s, rank_G, cache)
        if closure.status is ClosureStatus.NOT_FORCE_CLOSURE:
            return ForceOptimum(GFOStatus.NOT_FORCE_CLOSURE, cost, closure.reason, **info)
        return ForceOptimum(
            GFOStatus.INFEASIBLE, cost,
            "no internal force meets the cones, f_n >= f_min"
            + (" and ||f_i|| <= f_max" if has_f_max else "")
            + " while balancing w_E",
            **info,
        )  # fmt: skip
    if not sol.solved:
        return ForceOptimum(
            GFOStatus.SOLVER_FAILURE, cost, f"Clarabel stopped with status {sol.status}", **info
        )
    status = GFOStatus.OPTIMAL if sol.status == "Solved" else GFOStatus.INACCURATE
    y = sol.x[:e]
    f = f0 + E_s @ y
    c, k = cones.c, cones.k
    z = sol.z
    if cost is Cost.FINF:
        value = float(np.max(np.abs(f)))
    else:
        value = float(np.sqrt(f @ f)) if W is None else float(np.linalg.norm(W @ f))
    dual_f_max = None
    if has_f_max:
        idx = plan.fmax_duals
        dual_f_max = np.where(idx >= 0, z[np.maximum(idx, 0)], 0.0)
    tau = None if J is None else np.asarray(J).T @ f
    eta = None if (tau is None or S is None) else np.asarray(S).T @ tau
    return ForceOptimum(
        status=status, cost=cost, reason="optimal" if status is GFOStatus.OPTIMAL else
        "Clarabel reached only reduced accuracy", value=value, y=y, f=f,
        f_contact=cones.split(f), tau=tau, eta=eta,
        cone_violation=float(np.max(cones.cone_residuals(f))),
        normal_margin=float(np.min(f[cones.normal]) - f_min),
        force_excess=float(np.max(cones.force_norms(f)) - f_max) if has_f_max else -math.inf,
        dual_cone=z[:c], dual_f_min=z[c : c + k], dual_f_max=dual_f_max, **info,
    )  # fmt: skip


def particular_force(model, w_E=None, z=None) -> np.ndarray:
    """``f0 = G_K^R w_E + P_s z`` (c,) N (11) for an :class:`InternalForces` model."""
    f0 = np.zeros(model.c) if w_E is None else model.G_KR @ check_vector(w_E, "w_E", 6)
    if z is not None:
        z = check_vector(z, "preload z", model.p_s)
        f0 = f0 + model.P_s @ z
    return f0


def palm_forces(contacts, f) -> tuple[np.ndarray, np.ndarray]:
    """Each contact's force (k, 3) N and moment (k, 3) N·m in the palm frame from ``f`` (c,)."""
    k = len(contacts)
    f_P, m_P = np.zeros((k, 3)), np.zeros((k, 3))
    o = 0
    for i, ct in enumerate(contacts):
        fi = f[o : o + ct.size]
        o += ct.size
        if ct.size == 1:
            f_P[i] = fi[0] * ct.normal
            continue
        f_P[i] = ct.R_PC @ fi[:3]
        if ct.size == 4:
            m_P[i] = fi[3] * ct.normal
    return f_P, m_P


def optimize_forces(
    grasp,
    cost: Cost | str = Cost.F2,
    first: int | None = None,
    subset: Sequence[int] | None = None,
    S=None,
    z=None,
    cache: SolverCache | None = None,
) -> ForceOptimum:
    """Grasping force optimisation (34) of ``grasp`` with its ``mu``, ``mu_t``, ``f_min``,
    ``f_max`` and ``w_E``, the chosen synergies (``first``, 1-based ``subset`` or ``S`` (n, s))
    and an optional preload ``z`` (p_s,) on the passive internal forces ``P_s``.

    Fills every field of :class:`ForceOptimum`, including the palm-frame forces and the synergy
    command (23) and object motion (25) of the internal part ``E_s y`` (via
    :func:`~synergrasp.model.subspaces.synergy_response`).
    """
    from ..model.subspaces import synergy_response

    model = grasp.internal_forces(first=first, subset=subset, S=S)
    f0 = particular_force(model, grasp.w_E, z)
    res = optimize_forces_arrays(
        model.E_s, grasp.contact_types, grasp.mu, grasp.mu_t, model.rank_G, cost, f0,
        grasp.f_min, grasp.f_max, model.J, model.S, cache,
    )  # fmt: skip
    if not res.status.has_solution:
        return res
    resp = synergy_response(model, res.y, grasp.C_q_matrix)
    f_P, m_P = palm_forces(grasp.resolved_contacts, res.f)
    return replace(
        res, f_palm=f_P, m_palm=m_P, delta_sigma=resp.delta_sigma, delta_xi_E=resp.delta_xi_E
    )
