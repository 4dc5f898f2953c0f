"""The barrier force-closure quality index (paper (35)-(42)).

For the contact forces ``f = f0 + E_s y`` (c,) and each contact ``i`` and constraint type ``k``
(Table 2)::

    psi_i,k(y) = alpha_k ||f_i|| + gamma_k f_n,i + delta_k   (< 0 where the constraint holds)
    friction    (k = f):  alpha = (1 + mu²)^-1/2, gamma = -1, delta = 0        (36)
    min normal  (k = m):  alpha = 0,              gamma = -1, delta = f_min    (37)
    max force   (k = M):  alpha = 1,              gamma = 0,  delta = -f_max   (38)

    V_i,k = 1 / (2 psi²)                 if psi < -eps                       (41)
          = a psi² + b psi + c           otherwise,  a = 3/(2 eps⁴), b = 4/eps³, c = 3/eps²
    V(y)  = sum over contacts and k of V_i,k                                  (42)

The coefficients make ``V`` twice continuously differentiable at ``psi = -eps`` (value
``1/(2 eps²)``, slope ``1/eps³``, curvature ``3/eps⁴``). ``y* = argmin V`` (35); ``1/V(y*)`` is
the quality index (N²).

Choices made here **(choice)**, where the paper (hard fingers only) says nothing:

- ``||f_i||`` is the norm of the contact's force ``(f_t1, f_t2, f_n)`` (N) in both (36) and
  (38); for a hard finger (36) is then exactly ``||f_t|| <= mu f_n``;
- a soft finger's friction term uses the elliptic cone (33) as a Lorentz cone of the scaled
  vector ``v = (f_t1/mu, f_t2/mu, f_n, m_n/mu_t)``: ``psi_f = ||v||/sqrt(2) - f_n`` (the hard
  finger's form with ``mu = 1`` in scaled coordinates); its ``m_n`` is not in (38);
- a frictionless contact has no friction term (only (37) and (38), with ``||f_i|| = |f_n|``).

``V`` needs a finite ``f_max``: without (38) a force-closure grasp makes ``V -> 0`` as the
squeeze grows, so there is no minimiser.

Minimisers: a damped Newton method with a backtracking (Armijo) line search on the analytic
gradient and Hessian, started from a strictly feasible ``y`` found by a phase-1 cone program
(maximise ``s`` with every ``psi <= -s``; Clarabel); or, for comparison only, Nelder–Mead
with MATLAB ``fminsearch``'s defaults (``maxiter = maxfev = 200 len(y)``, ``xatol = fatol =
1e-4``), which the paper used. With that budget Nelder–Mead is not a reliable minimiser in 12
dimensions: on the six-contact power grasp, started half-way between the phase-1 point and the
||f||_2 optimum, it spends all 2400 evaluations and stops about 5 % above min V (Newton: 7-8
iterations, ~1 ms); only from the phase-1 point itself, which is already close to ``y*``, does it
usually meet its tolerances (see ``tests/test_barrier.py`` and ``benchmarks/bench_solvers.py``).

Modules: V with its gradient and Hessian (:mod:`.barrier_function`), the phase-1 program
(:mod:`.barrier_phase1`), the minimisers (:mod:`.barrier_minimize`); here the result and the
entry points: :func:`solve_barrier` takes a :class:`~synergrasp.forces.problem.ForceProblem`
(built and validated once; its torque limits have no term in V), :func:`barrier_quality` a
grasp and :func:`barrier_quality_arrays` arrays. Statuses are
:class:`~synergrasp.forces.status.Status` values (``BarrierStatus`` is an alias).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_vector
from .barrier_function import EPS_DEFAULT, BarrierFunction, barrier_function, barrier_of
from .barrier_function import _phi as _phi  # re-exported for the tests of (41)
from .barrier_minimize import Method, MinimizeReport, nelder_mead_minimize, newton_minimize
from .barrier_phase1 import phase1_program, strictly_feasible_start
from .cones import ContactCones
from .conic import SolverCache
from .problem import ForceProblem, force_problem
from .status import BarrierStatus, Status


@dataclass(frozen=True, eq=False)
class BarrierResult:
    """Minimum of the barrier V (35) and the paper's diagnostics.

    Attributes
    ----------
    status : Status
        OPTIMAL, MAX_ITERATIONS, NO_STRICTLY_FEASIBLE_START, NOT_FORCE_CLOSURE or
        SOLVER_FAILURE.
    reason : str
    method : str
        ``"newton"`` or ``"nelder-mead"``.
    y : ndarray (e_s,) or None
        ``y*``.
    f : ndarray (c,) or None
        ``f0 + E_s y*`` (N), contact frames.
    V : float or None
        ``V(y*)`` (1/N²).
    quality : float or None
        ``1/V(y*)`` (N²), the force-closure quality index.
    V_f, V_m, V_M : float or None
        V summed over the friction, min-normal and max-force terms.
    psi_f : ndarray (k_f,) or None
        Friction psi of the contacts in ``friction_contacts`` (N).
    psi_m, psi_M : ndarray (k,) or None
        Min-normal and max-force psi of every contact (N).
    friction_contacts : tuple of int
    theta : ndarray (k,) or None
        Angle (rad) between each contact force and its normal, ``arccos(f_n / ||f_i||)``
        (``||f_i||`` the force part; 0 for frictionless contacts).
    Theta : float or None
        ``sum(theta)`` (rad).
    grad_norm : float or None
        ``||dV/dy||`` at ``y*``.
    start_margin : float or None
        Phase-1 ``s*``: every psi <= -s* at the start (N).
    y0 : ndarray or None
        The start.
    iterations, evaluations : int
    eps : float
    """

    status: Status
    reason: str
    method: str
    eps: float
    friction_contacts: tuple = ()
    y: np.ndarray | None = None
    f: np.ndarray | None = None
    V: float | None = None
    quality: float | None = None
    V_f: float | None = None
    V_m: float | None = None
    V_M: float | None = None
    psi_f: np.ndarray | None = None
    psi_m: np.ndarray | None = None
    psi_M: np.ndarray | None = None
    theta: np.ndarray | None = None
    Theta: float | None = None
    grad_norm: float | None = None
    start_margin: float | None = None
    y0: np.ndarray | None = None
    iterations: int = 0
    evaluations: int = 0


def contact_angles(cones: ContactCones, f) -> np.ndarray:
    """``theta_i = arccos(f_n / ||(f_t1, f_t2, f_n)||)`` (k,) rad; 0 where the force is 0."""
    nrm = cones.force_norms(f)
    fn = cones.normal_forces(f)
    safe = np.where(nrm > 0.0, nrm, 1.0)
    return np.where(nrm > 0.0, np.arccos(np.clip(fn / safe, -1.0, 1.0)), 0.0)


def barrier_quality_arrays(
    E_s,
    types: Sequence,
    mu: float,
    mu_t: float,
    rank_G: int,
    f_min: float,
    f_max: float,
    eps: float = EPS_DEFAULT,
    f0=None,
    method: Method | str = Method.NEWTON,
    y0=None,
    cache: SolverCache | None = None,
) -> BarrierResult:
    """Minimise V (35) from arrays; parameters as :func:`barrier_function`, plus

    rank_G : int
        Rank of G (< 6, or e_s = 0: NOT_FORCE_CLOSURE without a solve).
    method : "newton" or "nelder-mead"
    y0 : array_like, shape (e_s,), optional
        Start; by default the phase-1 optimum. A given start must be strictly feasible
        (every psi < 0), else the status is NO_STRICTLY_FEASIBLE_START.
    """
    problem = ForceProblem.from_arrays(E_s, types, mu, mu_t, rank_G, f0, f_min, f_max)
    return solve_barrier(problem, eps, method, y0, cache)


def solve_barrier(
    problem: ForceProblem,
    eps: float = EPS_DEFAULT,
    method: Method | str = Method.NEWTON,
    y0=None,
    cache: SolverCache | None = None,
) -> BarrierResult:
    """Minimise V (35) of a :class:`~synergrasp.forces.problem.ForceProblem`; ``eps``,
    ``method`` and ``y0`` as :func:`barrier_quality_arrays`."""
    B = barrier_of(problem, eps)
    method = Method.parse(method)
    base: dict[str, Any] = dict(
        method=method.value, eps=B.eps, friction_contacts=B.friction_contacts
    )
    why = problem.structural_reason()
    if why is not None:
        return BarrierResult(Status.NOT_FORCE_CLOSURE, why, **base)
    if y0 is None:
        y0, s, solver_status = strictly_feasible_start(B, cache)
        if y0 is None or s is None:  # both None when the solve failed
            return BarrierResult(
                Status.SOLVER_FAILURE,
                f"the phase-1 program did not solve: Clarabel status {solver_status}",
                **base,
            )
    else:
        y0 = check_vector(y0, "y0", B.e)
        s = -max(float(np.max(v)) if v.size else -math.inf for v in B.psi(y0).values())
    if s <= 0.0:
        return BarrierResult(
            Status.NO_STRICTLY_FEASIBLE_START,
            f"no y makes every psi < 0 (best margin {s:.3g} N): no force within the cones, "
            "f_min and f_max",
            start_margin=s,
            y0=y0,
            **base,
        )
    rep = newton_minimize(B, y0) if method is Method.NEWTON else nelder_mead_minimize(B, y0)
    psi = B.psi(rep.y)
    parts = B.parts(rep.y)
    f = B.forces(rep.y)
    theta = contact_angles(B.cones, f)
    status = Status.OPTIMAL if rep.converged else Status.MAX_ITERATIONS
    reason = (
        "converged"
        if rep.converged
        else "the iteration/evaluation budget ran out before the tolerances were met"
    )
    return BarrierResult(
        status,
        reason,
        y=rep.y,
        f=f,
        V=rep.value,
        quality=1.0 / rep.value,
        V_f=parts["V_f"],
        V_m=parts["V_m"],
        V_M=parts["V_M"],
        psi_f=psi["f"],
        psi_m=psi["m"],
        psi_M=psi["M"],
        theta=theta,
        Theta=float(theta.sum()),
        grad_norm=rep.grad_norm,
        start_margin=s,
        y0=y0,
        iterations=rep.iterations,
        evaluations=rep.evaluations,
        **base,
    )


def barrier_quality(
    grasp,
    first: int | None = None,
    subset: Sequence[int] | None = None,
    S=None,
    eps: float = EPS_DEFAULT,
    method: Method | str = Method.NEWTON,
    z=None,
    y0=None,
    cache: SolverCache | None = None,
) -> BarrierResult:
    """Minimise V (35) for ``grasp`` (its ``mu``, ``mu_t``, ``f_min``, ``f_max``, ``w_E``) with
    the chosen synergies and an optional preload ``z`` on ``P_s``."""
    return solve_barrier(force_problem(grasp, first, subset, S, z), eps, method, y0, cache)


__all__ = [
    "EPS_DEFAULT",
    "BarrierFunction",
    "BarrierResult",
    "BarrierStatus",
    "Method",
    "MinimizeReport",
    "Status",
    "barrier_function",
    "barrier_of",
    "barrier_quality",
    "barrier_quality_arrays",
    "contact_angles",
    "nelder_mead_minimize",
    "newton_minimize",
    "phase1_program",
    "solve_barrier",
    "strictly_feasible_start",
]
