"""Grasping force optimisation (paper Definition 2, (34)), Clarabel called directly.

Find the internal-force coordinates ``y`` that minimise a cost ``Psi`` of the contact forces::

    f = f0 + E_s y,        f0 = G_K^R w_E (+ P_s z for a given preload z)           (11)
    minimise Psi(f)  s.t.  every f_i in its friction cone (synergrasp.forces.cones),
                           f_n,i >= f_min,   optionally ||f_i|| <= f_max,
                           optionally |tau_j| <= tau_max_j,  tau = J^T f  (torque limits)

with ``Psi`` (:class:`Cost`) one of ``||f||_2`` (f2), ``max_j |f_j|`` (finf, over every
component of ``f``), ``||J^T f||_2`` (tau2, joint torques) and ``||S^T J^T f||_2`` (eta2,
synergy forces). ``||f_i||`` in the ``f_max`` bound is the norm of the contact's force
``(f_t1, f_t2, f_n)`` (N); a soft finger's moment ``m_n`` is not part of it **(choice)**.

The problem (``E_s``, ``f0``, the limits, ``J``, ``S``) is a
:class:`~synergrasp.forces.problem.ForceProblem`, built and validated once; :func:`solve_gfo`
takes it. The program in Clarabel's form (the QP / LP per cost, the order of the rows, the
torque rows) is :mod:`synergrasp.forces.gfo_program`. Torque limits are per hand coordinate
(see :mod:`synergrasp.forces.problem` for what that means for coupled joints).

Status rule (shared with the batched sweeper): rank G < 6 or e_s = 0 → NOT_FORCE_CLOSURE with no
solver call; a primal-infeasible program → NOT_FORCE_CLOSURE without a closure test where it
proves that itself (no load ``f0 = 0``, ``f_min > 0``, no ``f_max``, no torque limits:
:attr:`ForceProblem.infeasible_means_not_closure`), else NOT_FORCE_CLOSURE if
:func:`force_closure_arrays` says the grasp is not force-closure, else INFEASIBLE (e.g. ``f_max`` too small for ``f_min``,
``w_E`` too large, or ``tau_max`` too small); Clarabel "Solved" → OPTIMAL, "AlmostSolved" → INACCURATE, anything else
→ SOLVER_FAILURE — each after the retry policy of :mod:`synergrasp.forces.conic` (a non-final status
of the reused solver is retried once by a fresh solver; ``solver_attempt`` says which
answered). Without an optimum the arrays are None and the cost is None: never NaN. Statuses are
:class:`~synergrasp.forces.status.Status` values (``GFOStatus`` is an alias).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import MISSING, fields, replace
from typing import Any, cast

import numpy as np

from ..errors import InputError
from .closure import solve_closure
from .conic import DEFAULT_CACHE, SolverCache
from .force_optimum import ForceOptimum
from .gfo_program import _FINF, Cost, GFOPlan, cost_weight, gfo_plan, weight_of
from .problem import ForceProblem, force_problem, particular_force
from .status import GFOStatus, Status

#: The solution paths of :func:`solve_gfo` (see its docstring).
METHODS = ("clarabel", "fast", "structured")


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
    tau_max=None,
    method: str = "clarabel",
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
        Hand Jacobian; gives ``tau`` and enables tau2/eta2 and ``tau_max``.
    S : array_like, shape (n, s), optional
        Synergy matrix; gives ``eta`` and enables eta2.
    cache : SolverCache, optional
        Reusable solvers (module default if omitted): one per (cost, contact types, e_s,
        f_max bound or not, limited coordinates); ``mu``, ``mu_t``, ``E_s``, ``f0`` and the
        limits are data.
    tau_max : float or array_like, shape (n,), optional
        Torque limit (N·m) of every hand coordinate, ``|(J^T f)_j| <= tau_max_j`` (``inf``: no
        limit); needs ``J``.
    method : str
        ``"clarabel"`` (default), ``"fast"`` or ``"structured"`` (which needs the model: from
        arrays it is the Clarabel path); see :func:`solve_gfo`.

    Returns
    -------
    ForceOptimum
        ``f_palm``, ``m_palm``, ``delta_sigma`` and ``delta_xi_E`` are None at this level.
    """
    cost = Cost.parse(cost)
    problem = ForceProblem.from_arrays(
        E_s, types, mu, mu_t, rank_G, f0, f_min, f_max, J, S, tau_max
    )
    return solve_gfo(problem, cost, cache, method)


def solve_gfo(
    problem: ForceProblem,
    cost: Cost | str = Cost.F2,
    cache: SolverCache | None = None,
    method: str = "clarabel",
) -> ForceOptimum:
    """Grasping force optimisation (34) of a :class:`~synergrasp.forces.problem.ForceProblem`
    with ``cost``; the arrays level of :class:`ForceOptimum` (no palm-frame fields).

    ``method="fast"`` solves on the compiled interior-point method of the batched path
    (:mod:`synergrasp.forces.batch.single`, a batch of one) and accepts its answer only when the
    batch's certificates decide it (feasible to 1e-7, certified gap 1e-7 relative: the optimum
    is Clarabel's to 1e-6, the status OPTIMAL as Clarabel's "Solved"); anything else — not
    certified, infeasible, a numerical failure — goes to the Clarabel path, whose result is
    returned with ``fallback`` saying why. ``method`` says which path answered
    (``"fast"``: ``solver_status`` is the interior-point status, ``solver_attempt`` 0, the duals
    in Clarabel's layout and scale, ``solve_time`` 0). With ``f0 = 0`` and ``f_min > 0`` a GFO
    the certificates do not decide is first given to the closure test of
    :mod:`synergrasp.forces.batch.single_closure` (one margin program): a certified margin
    below -1e-4 proves it infeasible and the grasp not force-closure, NOT_FORCE_CLOSURE as the
    Clarabel path finds, answered by the fast path (no optimum, no duals). A program the
    method proves infeasible (its Farkas ray, infeasibility radius >= 1e8:
    :class:`synergrasp.forces.batch.single.InfeasibleProgram`) skips Clarabel's GFO solve; its
    status (NOT_FORCE_CLOSURE or INFEASIBLE) comes from the closure test, as on the Clarabel
    path.

    ``method="structured"`` solves the ||f||_2 GFO of a problem with its model (built from a
    grasp) on the block-sparse program of :mod:`synergrasp.forces.structured` (Clarabel, cost
    linear in the number of fingers); with ``method="fast"`` that program is what a GFO the
    compiled method does not decide goes to before the dense Clarabel program (at c >= 20
    most such GFOs are infeasibility detections, which it decides several times faster). What
    it does not decide (another cost, ``f_max``, torque limits, AlmostSolved, a force outside
    ``range(E_s)``) goes to the Clarabel path; ``method`` says ``"structured"`` when it
    answered.

    Why Clarabel stays the default **(choice)**: Clarabel's statuses, attempts and solve times
    are what the CLI and the JSON output report, and its infeasibility detection is the
    reference (a program infeasible only by a hair, e.g. a margin of exactly 0, can run to the
    method's iteration limit, :data:`synergrasp.forces.batch.single.MAX_ITER`, before Clarabel
    decides it, so for such grasps the fast path costs more); the fast
    path's gain is the per-call cost of feasible problems, which matters to callers solving
    many of them one at a time (planners, loops), who pass ``method="fast"``. Sweeps use the
    batched path (:mod:`synergrasp.forces.batch`).
    """
    cost = Cost.parse(cost)
    W = weight_of(cost, problem.J, problem.S)
    why = problem.structural_reason()
    if why is not None:
        return ForceOptimum(Status.NOT_FORCE_CLOSURE, cost, why)
    fallback = None
    if method == "fast":
        solve_fast, margin_certificate, infeasible_program, fast_solution = _solve_fast()
        fast, fallback = solve_fast(problem, cost, W)
        if isinstance(fast, fast_solution):  # certified optimal (the common case first)
            info = dict(solver_status=fast.status, iterations=fast.iterations, method="fast")
            return _optimum(problem, cost, fast.plan, _OPTIMAL, fast.x, fast.z, W, info, fast.diag)
        if isinstance(fast, margin_certificate):  # certified infeasible: not force-closure
            info: dict[str, Any] = dict(
                solver_status=fast.status, iterations=fast.iterations, method="fast"
            )
            return ForceOptimum(Status.NOT_FORCE_CLOSURE, cost, fast.reason, **info)
        if isinstance(fast, infeasible_program):  # Farkas ray: the closure test decides
            info = dict(solver_status=fast.status, iterations=fast.iterations, method="fast")
            return _infeasible(problem, cost, cache, info)
    elif method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if problem.model is not None and (method == "structured" or _hand_on(problem, method)):
        from .structured import solve_structured

        res = solve_structured(problem, cost, cache)
        if res is not None:
            return res if fallback is None else replace(res, fallback=fallback)
        fallback = fallback or "the structured program did not decide it"
    elif method == "structured":
        fallback = "a problem from arrays has no model (G, J, K, S) for the structured program"
    res = _solve_clarabel(problem, cost, cache, W)
    return res if fallback is None else replace(res, fallback=fallback)


#: Contacts from which ``method="fast"`` hands what it leaves undecided to the structured
#: program before dense Clarabel **(choice)**: below it dense Clarabel is faster (c = 15:
#: close_sphere 892 against 225 us, mesh_ellipsoid 335 against 188 us); with fewer synergies
#: than joints (``J S``) the structured program's map has no block sparsity (a c = 20 grasp
#: with 4 synergies: 665 against 537 us), so it is not tried there either.
STRUCTURED_FROM = 20


def _hand_on(problem: ForceProblem, method: str) -> bool:
    """Whether ``method="fast"`` tries the structured program (:data:`STRUCTURED_FROM`)."""
    S = problem.model.S if problem.model is not None else None
    square = S is None or S.shape[0] == S.shape[1]
    return method == "fast" and problem.c >= STRUCTURED_FROM and square


@functools.cache
def _solve_fast():
    """:func:`synergrasp.forces.batch.single.solve_fast`, its margin certificate
    (:class:`synergrasp.forces.batch.single_closure.MarginCertificate`), its proof of an
    infeasible program (:class:`synergrasp.forces.batch.single.InfeasibleProgram`) and its
    certified solution (:class:`synergrasp.forces.batch.single.FastSolution`), imported on
    first use (they load the compiled method)."""
    from .batch.single import FastSolution, InfeasibleProgram, solve_fast
    from .batch.single_closure import MarginCertificate

    return solve_fast, MarginCertificate, InfeasibleProgram, FastSolution


def _solve_clarabel(problem: ForceProblem, cost: Cost, cache, W) -> ForceOptimum:
    cache = DEFAULT_CACHE if cache is None else cache
    cones, e, tau_rows = problem.cones, problem.e, problem.tau_rows
    has_f_max = problem.has_f_max
    plan = gfo_plan(cost, cones, e, has_f_max, tau_rows)
    key = ("gfo", cost.value, cones.pattern, e, has_f_max) + ((len(tau_rows),) if tau_rows else ())
    solver = cache.get(key, lambda: plan.pattern)
    # Scale the QP's cost to order one (same minimiser): ||J^T f|| is ~100 times smaller than
    # ||f||, and Clarabel's gap tolerances are absolute for objectives below one.
    W_unit = None if W is None else W / (np.linalg.norm(W) or 1.0)
    P, q, A, b = plan.program(problem, W_unit)
    sol = solver.solve(q, A, b, P)
    info: dict[str, Any] = dict(
        solver_status=sol.status,
        iterations=sol.iterations,
        solve_time=sol.solve_time,
        solver_attempt=sol.attempt,
    )
    if sol.infeasible:
        return _infeasible(problem, cost, cache, info)
    if not sol.solved:
        return ForceOptimum(
            Status.SOLVER_FAILURE, cost, f"Clarabel stopped with status {sol.status}", **info
        )
    status = Status.OPTIMAL if sol.status == "Solved" else Status.INACCURATE
    return _optimum(problem, cost, plan, status, sol.x, sol.z, W, info)


#: The reason of a NOT_FORCE_CLOSURE proved by the GFO itself (``infeasible_means_not_closure``).
NFC_BY_GFO = (
    "no controllable internal force lies strictly inside every friction cone: none meets the "
    "cones with f_n >= f_min, which one would, scaled, in a force-closure grasp (the GFO has "
    "no load, no f_max and no torque limits)"
)


def _infeasible(problem: ForceProblem, cost: Cost, cache, info: dict) -> ForceOptimum:
    """The result of an infeasible GFO program: NOT_FORCE_CLOSURE if the program alone proves
    it (:attr:`~synergrasp.forces.problem.ForceProblem.infeasible_means_not_closure`: no load
    and no upper limits; then no closure test runs, and none whose margin program stops
    AlmostSolved within its band of 0 can leave the status INFEASIBLE), else if the closure
    test (:func:`~synergrasp.forces.closure.solve_closure`) says so, else INFEASIBLE."""
    if problem.infeasible_means_not_closure:
        return ForceOptimum(Status.NOT_FORCE_CLOSURE, cost, NFC_BY_GFO, **info)
    closure = solve_closure(problem, cache)
    if closure.status is Status.NOT_FORCE_CLOSURE:
        return ForceOptimum(Status.NOT_FORCE_CLOSURE, cost, closure.reason, **info)
    return ForceOptimum(Status.INFEASIBLE, cost, _infeasible_reason(problem), **info)


def _infeasible_reason(problem: ForceProblem) -> str:
    return (
        "no internal force meets the cones, f_n >= f_min"
        + (" and ||f_i|| <= f_max" if problem.has_f_max else "")
        + (" and |tau_j| <= tau_max_j" if problem.tau_rows else "")
        + " while balancing w_E"
    )


def _optimum(
    problem: ForceProblem, cost: Cost, plan: GFOPlan, status: Status, x, z, W, info, diag=None
) -> ForceOptimum:
    """The result from a solution ``x``, duals ``z`` in Clarabel's layout; ``info`` the solver's
    fields; ``diag`` =
    ``(f, cone_violation, normal_margin, force_excess, tau, dual_f_max)`` when already computed
    (``dual_f_max`` None: gathered from ``z``)."""
    cones, e = problem.cones, problem.E_s.shape[1]
    y = x[:e]
    c, k = problem.E_s.shape[0], len(cones.types)
    dual_f_max = None
    if diag is None:
        f = problem.f0 + problem.E_s @ y
        viol = float(np.max(cones.cone_residuals(f)))
        margin = float(np.min(f[cones.normal]) - problem.f_min)
        excess = (
            float(np.max(cones.force_norms(f)) - problem.f_max) if problem.has_f_max else -math.inf
        )
        tau = problem.tau(f)
    else:
        f, viol, margin, excess, tau, dual_f_max = diag
    if cost is _FINF:
        value = float(np.max(np.abs(f)))
    else:
        value = math.sqrt(f.dot(f)) if W is None else float(np.linalg.norm(W @ f))  # dot: f @ f
    if dual_f_max is None and problem.f_max != math.inf:  # has_f_max (a float > 0, not NaN)
        take, present = _fmax_gather(plan)
        dual_f_max = z[take] if present is None else np.where(present, z[take], 0.0)
    eta = None if (tau is None or problem.S is None) else problem.S.T @ tau
    torque_excess, dual_tau = None, None
    if problem.tau_max is not None and problem.tau_rows:
        rows = list(problem.tau_rows)
        # torque rows exist only with tau_max, and tau_max only with J (ForceProblem.from_arrays)
        tau, tau_max = cast(np.ndarray, tau), cast(np.ndarray, problem.tau_max)
        torque_excess = float(np.max(np.abs(tau[rows]) - tau_max[rows]))
        dual_tau = plan.tau_duals(z, cast(np.ndarray, problem.J).shape[1])
    # the frozen dataclass's 27 fields written straight into the new object's dictionary (its
    # __init__ makes one object.__setattr__ call per field; keyword updates build a dict more):
    # the same object (tests/test_fast_path.py compares it with the constructor's)
    out = object.__new__(ForceOptimum)
    d = out.__dict__
    d.update(_DEFAULTS)
    d.update(info)
    d["status"] = status
    d["cost"] = cost
    d["reason"] = "optimal" if status is _OPTIMAL else "Clarabel reached only reduced accuracy"
    d["value"] = value
    d["y"] = y
    d["f"] = f
    d["f_contact"] = tuple(map(f.__getitem__, cones.slices))  # cones.split(f): a float array
    d["tau"] = tau
    d["eta"] = eta
    d["cone_violation"] = viol
    d["normal_margin"] = margin
    d["force_excess"] = excess
    d["dual_cone"] = z[:c]
    d["dual_f_min"] = z[c : c + k]
    d["dual_f_max"] = dual_f_max
    d["torque_excess"] = torque_excess
    d["dual_tau_max"] = dual_tau
    return out


@functools.lru_cache(maxsize=512)
def _fmax_gather(plan: GFOPlan) -> tuple[np.ndarray, np.ndarray | None]:
    """Rows of ``z`` (k, 4) and where they exist (None: everywhere), for the ``f_max`` duals of
    ``plan`` (cached per plan: the gather of every solve is fixed by the pattern)."""
    idx = plan.fmax_duals
    present = idx >= 0
    return np.maximum(idx, 0), None if present.all() else present


#: Status.OPTIMAL as a module constant (a member read off its enum class costs about 70 ns in
#: Python 3.11; it is tested on every solve; Cost's are gfo_program's _F2, _FINF).
_OPTIMAL = Status.OPTIMAL

#: Every field of :class:`ForceOptimum` with its default.
_DEFAULTS = {f.name: f.default for f in fields(ForceOptimum) if f.default is not MISSING}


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
    method: str = "clarabel",
) -> ForceOptimum:
    """Grasping force optimisation (34) of ``grasp`` with its ``mu``, ``mu_t``, ``f_min``,
    ``f_max``, ``w_E`` and ``tau_max``, the chosen synergies (``first``, 1-based ``subset`` or
    ``S`` (n, s)) and an optional preload ``z`` (p_s,) on the passive internal forces ``P_s``.

    Fills every field of :class:`ForceOptimum`, including the palm-frame forces and the synergy
    command (23) and object motion (25) of the internal part ``E_s y`` (via
    :func:`~synergrasp.model.subspaces.synergy_response`). ``method``: ``"clarabel"`` or
    ``"fast"``, see :func:`solve_gfo`.
    """
    from ..model.subspaces import InternalForces, synergy_response

    problem = force_problem(grasp, first, subset, S, z)
    res = solve_gfo(problem, cost, cache, method)
    if not res.status.has_solution:
        return res
    model = cast(InternalForces, problem.model)  # force_problem sets it from the grasp
    resp = synergy_response(model, res.y, grasp.C_q_matrix)
    f_P, m_P = palm_forces(grasp.resolved_contacts, res.f)
    return replace(
        res, f_palm=f_P, m_palm=m_P, delta_sigma=resp.delta_sigma, delta_xi_E=resp.delta_xi_E
    )


__all__ = [
    "Cost",
    "ForceOptimum",
    "GFOStatus",
    "Status",
    "cost_weight",
    "gfo_plan",
    "optimize_forces",
    "optimize_forces_arrays",
    "palm_forces",
    "particular_force",
    "solve_gfo",
]
