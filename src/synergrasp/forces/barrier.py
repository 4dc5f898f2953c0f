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
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..checks import (
    check_array,
    check_nonnegative,
    check_positive,
    check_rank_G,
    check_vector,
    parse_choice,
)
from ..errors import InputError
from ..model.contacts import ContactType
from .closure import structural_reason
from .cones import NONNEG, SOC, ContactCones, contact_cones
from .conic import DEFAULT_CACHE, ConicPattern, SolverCache

#: Default eps (N) of (41); the paper used 1e-3 to 1e-7 N.
EPS_DEFAULT = 1e-6


class BarrierStatus(enum.Enum):
    """Outcome of a barrier minimisation; ``value`` is the name in JSON output."""

    OPTIMAL = "optimal"
    MAX_ITERATIONS = "max_iterations"
    NO_STRICTLY_FEASIBLE_START = "no_strictly_feasible_start"
    NOT_FORCE_CLOSURE = "not_force_closure"
    SOLVER_FAILURE = "solver_failure"


class Method(enum.Enum):
    """Minimiser of V: damped Newton (default) or Nelder-Mead (the paper's fminsearch)."""

    NEWTON = "newton"
    NELDER_MEAD = "nelder-mead"

    @classmethod
    def parse(cls, value) -> Method:
        return parse_choice(cls, value, "method")


def _phi(psi: np.ndarray, eps: float):
    """V_k (41) and its first two derivatives at each ``psi``."""
    inner = psi < -eps
    if inner.all():  # the usual case at and near the optimum
        r = 1.0 / psi
        r2 = r * r
        return 0.5 * r2, -r2 * r, 3.0 * r2 * r2
    p = np.where(inner, psi, -2.0 * eps)  # safe values for the 1/psi branch
    a, b, c = 1.5 / eps**4, 4.0 / eps**3, 3.0 / eps**2
    v = np.where(inner, 0.5 / p**2, (a * psi + b) * psi + c)
    d1 = np.where(inner, -1.0 / p**3, 2.0 * a * psi + b)
    d2 = np.where(inner, 3.0 / p**4, 2.0 * a)
    return v, d1, d2


def _phi_value(psi: np.ndarray, eps: float) -> float:
    """``sum V_k(psi)`` (41)."""
    inner = psi < -eps
    if inner.all():
        return float(0.5 * np.sum(1.0 / (psi * psi)))
    a, b, c = 1.5 / eps**4, 4.0 / eps**3, 3.0 / eps**2
    p = np.where(inner, psi, -2.0 * eps)
    return float(np.sum(np.where(inner, 0.5 / (p * p), (a * psi + b) * psi + c)))


@dataclass(frozen=True, eq=False)
class _NormTerms:
    """Terms ``psi_j = alpha_j ||scale * f[rows_j]|| + gamma f[lin_j] + delta_j``."""

    rows: np.ndarray  # (r,) rows of f, grouped by term
    scale: np.ndarray  # (r,) weight of each row
    owner: np.ndarray  # (r,) term of each row
    starts: np.ndarray  # (n_terms,) first position of each term in rows
    alpha: np.ndarray  # (n_terms,)
    lin: np.ndarray  # (n_terms,) row of f entering linearly (gamma != 0)
    gamma: float
    delta: float


@dataclass(frozen=True, eq=False)
class BarrierFunction:
    """``V(y)`` (42) of one grasp, with its gradient and Hessian.

    Build it with :func:`barrier_function`. ``E_s`` (c, e) and ``f0`` (c,) as in
    :mod:`synergrasp.forces.optimize`; ``friction_contacts`` lists the contacts with a friction term.
    """

    cones: ContactCones
    E_s: np.ndarray
    f0: np.ndarray
    f_min: float
    f_max: float
    eps: float
    friction_contacts: tuple
    _fric: _NormTerms = field(repr=False)
    _max: _NormTerms = field(repr=False)

    @property
    def e(self) -> int:
        return self.E_s.shape[1]

    def forces(self, y) -> np.ndarray:
        """``f = f0 + E_s y`` (c,)."""
        return self.f0 + self.E_s @ y

    def _norm_terms(self, T: _NormTerms, f):
        if T.alpha.size == 0:  # e.g. no friction term among frictionless contacts
            return np.zeros(0), np.zeros(0), np.zeros(0)
        v = T.scale * f[T.rows]
        nrm = np.sqrt(np.add.reduceat(v * v, T.starts))
        psi = T.alpha * nrm + T.gamma * f[T.lin] + T.delta
        return v, nrm, psi

    def psi(self, y) -> dict[str, np.ndarray]:
        """``{"f": (k_f,), "m": (k,), "M": (k,)}``: every psi (N), friction terms in the order
        of ``friction_contacts``."""
        f = self.forces(np.asarray(y, dtype=float))
        return {
            "f": self._norm_terms(self._fric, f)[2],
            "m": self.f_min - f[self.cones.normal],
            "M": self._norm_terms(self._max, f)[2],
        }

    def value(self, y) -> float:
        """``V(y)`` (42) (1/N²)."""
        f = self.f0 + self.E_s @ y
        psi = np.concatenate(
            [
                self._norm_terms(self._fric, f)[2],
                self.f_min - f[self.cones.normal],
                self._norm_terms(self._max, f)[2],
            ]
        )
        return _phi_value(psi, self.eps)

    def parts(self, y) -> dict[str, float]:
        """``{"V_f", "V_m", "V_M"}``: V summed per constraint type."""
        p = self.psi(y)
        return {f"V_{k}": _phi_value(v, self.eps) for k, v in p.items()}

    @functools.cached_property
    def _rows(self):
        """Rows of E_s each term uses, gathered once: (E_n, [(B, E_lin) per norm group])."""
        E = self.E_s
        groups = [(T.scale[:, None] * E[T.rows], E[T.lin]) for T in (self._fric, self._max)]
        return E[self.cones.normal], groups

    def value_grad_hess(self, y):
        """``(V, dV/dy (e,), d²V/dy² (e, e))`` at ``y`` (e,), analytically."""
        y = np.asarray(y, dtype=float)
        f = self.f0 + self.E_s @ y
        e = self.E_s.shape[1]
        En, groups = self._rows
        V = 0.0
        g = np.zeros(e)
        H = np.zeros((e, e))
        # min normal force: psi = f_min - f_n, linear
        v, d1, d2 = _phi(self.f_min - f[self.cones.normal], self.eps)
        V += v.sum()
        g -= En.T @ d1
        H += (En.T * d2) @ En
        for T, (B, E_lin) in zip((self._fric, self._max), groups, strict=True):
            if T.rows.size == 0:
                continue
            vv, nrm, psi = self._norm_terms(T, f)
            v, d1, d2 = _phi(psi, self.eps)
            V += v.sum()
            inv = 1.0 / np.maximum(nrm, 1e-300)
            a = np.add.reduceat((vv * inv[T.owner])[:, None] * B, T.starts, axis=0)  # (n, e)
            Gpsi = T.alpha[:, None] * a
            if T.gamma != 0.0:
                Gpsi = Gpsi + T.gamma * E_lin
            g += Gpsi.T @ d1
            H += (Gpsi.T * d2) @ Gpsi
            cw = d1 * T.alpha * inv  # weight of each term's norm Hessian
            H += (B.T * cw[T.owner]) @ B - (a.T * cw) @ a
        return float(V), g, H


def _norm_group(groups, gamma, delta, lin) -> _NormTerms:
    rows, scale, owner, starts, alpha = [], [], [], [], []
    for j, (r, s, al) in enumerate(groups):
        starts.append(len(rows))
        rows += list(r)
        scale += list(s)
        owner += [j] * len(r)
        alpha.append(al)
    return _NormTerms(
        np.array(rows, dtype=int), np.array(scale, dtype=float), np.array(owner, dtype=int),
        np.array(starts, dtype=int), np.array(alpha, dtype=float), np.array(lin, dtype=int),
        float(gamma), float(delta),
    )  # fmt: skip


def barrier_function(
    E_s,
    types: Sequence,
    mu: float,
    mu_t: float,
    f_min: float,
    f_max: float,
    eps: float = EPS_DEFAULT,
    f0=None,
) -> BarrierFunction:
    """``V`` (42) for the forces ``f0 + E_s y`` of contacts ``types``.

    Parameters
    ----------
    E_s : array_like, shape (c, e_s)
    types : sequence of ContactType or str, length k
    mu, mu_t : float
        Friction (dimensionless) and torsional friction (m) coefficients.
    f_min : float
        Least normal force (N), >= 0.
    f_max : float
        Largest contact force (N): finite and > f_min.
    eps : float
        Switch point (N) of (41), > 0.
    f0 : array_like, shape (c,), optional
        Particular force (N), zero if omitted.
    """
    cones = contact_cones(types, mu, mu_t)
    E_s = check_array(E_s, "E_s", (cones.c, None))
    f0 = np.zeros(cones.c) if f0 is None else check_vector(f0, "f0", cones.c)
    eps = check_positive(eps, "eps")
    f_min = check_nonnegative(f_min, "f_min")
    f_max = float(f_max)
    if not math.isfinite(f_max):
        raise InputError(
            f"f_max: expected a finite largest contact force (N) for the barrier V, got {f_max}; "
            "without (38) V has no minimum: set forces.f_max in the grasp file or pass --f-max "
            "(the paper uses 30 N)"
        )
    if f_max <= f_min:
        raise InputError(f"f_min, f_max: expected f_min < f_max, got {f_min} >= {f_max}")
    fric, fric_lin, fric_idx = [], [], []
    for i, (o, t) in enumerate(zip(cones.offsets, cones.types, strict=False)):
        if t is ContactType.HARD_FINGER:
            fric.append(([o, o + 1, o + 2], [1.0, 1.0, 1.0], 1.0 / math.sqrt(1.0 + cones.mu**2)))
        elif t is ContactType.SOFT_FINGER:
            s = [1.0 / cones.mu, 1.0 / cones.mu, 1.0, 1.0 / cones.mu_t]
            fric.append(([o, o + 1, o + 2, o + 3], s, 1.0 / math.sqrt(2.0)))
        else:
            continue
        fric_lin.append(cones.normal[i])
        fric_idx.append(i)
    mx = []
    for i in range(cones.k):
        rows = cones.force_rows[cones.force_owner == i]
        mx.append((rows, np.ones(rows.size), 1.0))
    return BarrierFunction(
        cones=cones, E_s=E_s, f0=f0, f_min=f_min, f_max=f_max, eps=eps,
        friction_contacts=tuple(fric_idx),
        _fric=_norm_group(fric, -1.0, 0.0, fric_lin),
        _max=_norm_group(mx, 0.0, -f_max, cones.normal),
    )  # fmt: skip


# ---- phase 1: a strictly feasible start --------------------------------------------------


def _phase1_blocks(B: BarrierFunction):
    blocks = [(SOC, 1 + B._fric.rows[B._fric.owner == j].size) for j in range(len(B._fric.alpha))]
    blocks.append((NONNEG, B.cones.k))
    blocks += [(SOC, 1 + B._max.rows[B._max.owner == j].size) for j in range(B.cones.k)]
    return blocks


def phase1_program(B: BarrierFunction):
    """``(q, A, b, blocks)`` of: maximise ``s`` over ``(y, s)`` with every psi <= -s.

    Rows: per friction contact the SOC ``((f_n - s)/alpha, scale * f_i)``; ``f_n - f_min - s >= 0``
    (k rows); per contact the SOC ``(f_max - s, f_i)``.
    """
    E, f0, e = B.E_s, B.f0, B.e
    blocks = _phase1_blocks(B)
    m = sum(size for _, size in blocks)
    A = np.zeros((m, e + 1))
    b = np.zeros(m)
    r = 0
    T = B._fric
    for j, al in enumerate(T.alpha):
        rows = T.rows[T.owner == j]
        scale = T.scale[T.owner == j]
        n = T.lin[j]
        A[r, :e] = -E[n] / al
        A[r, e] = 1.0 / al
        b[r] = f0[n] / al
        A[r + 1 : r + 1 + rows.size, :e] = -(scale[:, None] * E[rows])
        b[r + 1 : r + 1 + rows.size] = scale * f0[rows]
        r += 1 + rows.size
    nrm = B.cones.normal
    A[r : r + nrm.size, :e] = -E[nrm]
    A[r : r + nrm.size, e] = 1.0
    b[r : r + nrm.size] = f0[nrm] - B.f_min
    r += nrm.size
    T = B._max
    for j in range(B.cones.k):
        rows = T.rows[T.owner == j]
        A[r, e] = 1.0
        b[r] = B.f_max
        A[r + 1 : r + 1 + rows.size, :e] = -E[rows]
        b[r + 1 : r + 1 + rows.size] = f0[rows]
        r += 1 + rows.size
    q = np.zeros(e + 1)
    q[e] = -1.0
    return q, A, b, blocks


def strictly_feasible_start(B: BarrierFunction, cache: SolverCache | None = None):
    """``(y0, s*, solver_status)``: the phase-1 optimum, every psi <= -s* at ``y0``.

    ``s* > 0`` means ``y0`` is strictly feasible; ``s* <= 0`` that no strictly feasible ``y``
    exists. ``y0`` is None if the solve failed.
    """
    cache = DEFAULT_CACHE if cache is None else cache
    q, A, b, blocks = phase1_program(B)
    key = ("phase1", B.cones.pattern, B.e)
    # the pattern from unit data: every entry that can be nonzero is (E_s may hold exact zeros)
    solver = cache.get(
        key, lambda: ConicPattern(phase1_program(replace(B, E_s=np.ones_like(B.E_s)))[1] != 0.0,
                                  blocks)
    )  # fmt: skip
    sol = solver.solve(q, A, b)
    if not sol.solved:
        return None, None, sol.status
    return sol.x[: B.e].copy(), float(sol.x[B.e]), sol.status


# ---- minimisers ----------------------------------------------------------------------------


@dataclass(frozen=True)
class MinimizeReport:
    """What a minimiser of V returned: ``y`` (e,), ``V(y)``, ``||dV/dy||``, iterations,
    evaluations of V (with or without derivatives), and whether its tolerances were met."""

    y: np.ndarray
    value: float
    grad_norm: float
    iterations: int
    evaluations: int
    converged: bool


def newton_minimize(
    B: BarrierFunction, y0, max_iter: int = 200, tol: float = 1e-15
) -> MinimizeReport:
    """Damped Newton on ``V`` from ``y0`` (e,), with an Armijo backtracking line search.

    Stops when half the squared Newton decrement ``g^T H^-1 g / 2`` falls below ``tol * V``
    (V's relative accuracy; quadratic convergence makes a tight ``tol`` cost one iteration), or
    when a full backtracking finds no decrease and the decrement is already below
    ``1e-10 V`` (rounding level), or after ``max_iter`` iterations (not converged).
    """
    y = np.array(y0, dtype=float)
    V, g, H = B.value_grad_hess(y)
    evals = 1
    eye = np.eye(y.size)
    for it in range(max_iter):
        if not np.any(g):
            return MinimizeReport(y, V, 0.0, it, evals, True)
        try:
            d = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            d = g  # not a descent direction: falls through to the shifted solve
        reg, scale = 0.0, abs(np.trace(H)) / y.size or 1.0
        while not float(g @ d) < 0.0:  # H not positive definite here: shift its spectrum
            reg = max(1e-12 * scale, 10.0 * reg)
            if reg > 1e12 * scale:
                d = -g  # steepest descent as the last resort
                break
            try:
                d = -np.linalg.solve(H + reg * eye, g)
            except np.linalg.LinAlgError:
                d = g
        dec = -float(g @ d) / 2.0
        if dec <= tol * abs(V):
            return MinimizeReport(y, V, float(np.linalg.norm(g)), it, evals, True)
        t = 1.0
        while True:
            y_new = y + t * d
            V_new = B.value(y_new)
            evals += 1
            if V_new <= V - 2e-4 * t * dec:
                break
            t *= 0.5
            if t < 1e-10:
                return MinimizeReport(
                    y, V, float(np.linalg.norm(g)), it, evals, dec <= 1e-10 * abs(V)
                )
        y = y_new
        V, g, H = B.value_grad_hess(y)
        evals += 1
    return MinimizeReport(y, V, float(np.linalg.norm(g)), max_iter, evals, False)


def nelder_mead_minimize(B: BarrierFunction, y0) -> MinimizeReport:
    """Nelder–Mead with MATLAB ``fminsearch``'s default budget and tolerances (comparison
    only): ``maxiter = maxfev = 200 len(y)``, ``xatol = fatol = 1e-4``."""
    from scipy.optimize import minimize

    n = len(y0)
    res = minimize(
        B.value, np.array(y0, dtype=float), method="Nelder-Mead",
        options=dict(maxiter=200 * n, maxfev=200 * n, xatol=1e-4, fatol=1e-4),
    )  # fmt: skip
    V, g, _ = B.value_grad_hess(res.x)
    return MinimizeReport(res.x, V, float(np.linalg.norm(g)), int(res.nit), int(res.nfev),
                        bool(res.success))  # fmt: skip


# ---- result --------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BarrierResult:
    """Minimum of the barrier V (35) and the paper's diagnostics.

    Attributes
    ----------
    status : BarrierStatus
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

    status: BarrierStatus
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
    B = barrier_function(E_s, types, mu, mu_t, f_min, f_max, eps, f0)
    return _minimize(B, check_rank_G(rank_G), Method.parse(method), y0, cache)


def _minimize(B: BarrierFunction, rank_G, method: Method, y0, cache) -> BarrierResult:
    base: dict[str, Any] = dict(
        method=method.value, eps=B.eps, friction_contacts=B.friction_contacts
    )
    why = structural_reason(rank_G, B.e)
    if why is not None:
        return BarrierResult(BarrierStatus.NOT_FORCE_CLOSURE, why, **base)
    if y0 is None:
        y0, s, solver_status = strictly_feasible_start(B, cache)
        if y0 is None or s is None:  # both None when the solve failed
            return BarrierResult(
                BarrierStatus.SOLVER_FAILURE,
                f"the phase-1 program did not solve: Clarabel status {solver_status}", **base,
            )  # fmt: skip
    else:
        y0 = check_vector(y0, "y0", B.e)
        s = -max(float(np.max(v)) if v.size else -math.inf for v in B.psi(y0).values())
    if s <= 0.0:
        return BarrierResult(
            BarrierStatus.NO_STRICTLY_FEASIBLE_START,
            f"no y makes every psi < 0 (best margin {s:.3g} N): no force within the cones, "
            "f_min and f_max",
            start_margin=s, y0=y0, **base,
        )  # fmt: skip
    rep = newton_minimize(B, y0) if method is Method.NEWTON else nelder_mead_minimize(B, y0)
    psi = B.psi(rep.y)
    parts = B.parts(rep.y)
    f = B.forces(rep.y)
    theta = contact_angles(B.cones, f)
    status = BarrierStatus.OPTIMAL if rep.converged else BarrierStatus.MAX_ITERATIONS
    reason = (
        "converged" if rep.converged else
        "the iteration/evaluation budget ran out before the tolerances were met"
    )  # fmt: skip
    return BarrierResult(
        status, reason, y=rep.y, f=f, V=rep.value, quality=1.0 / rep.value,
        V_f=parts["V_f"], V_m=parts["V_m"], V_M=parts["V_M"],
        psi_f=psi["f"], psi_m=psi["m"], psi_M=psi["M"], theta=theta, Theta=float(theta.sum()),
        grad_norm=rep.grad_norm, start_margin=s, y0=y0, iterations=rep.iterations,
        evaluations=rep.evaluations, **base,
    )  # fmt: skip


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
    from .optimize import particular_force

    model = grasp.internal_forces(first=first, subset=subset, S=S)
    f0 = particular_force(model, grasp.w_E, z)
    return barrier_quality_arrays(
        model.E_s, grasp.contact_types, grasp.mu, grasp.mu_t, model.rank_G, grasp.f_min,
        grasp.f_max, eps, f0, method, y0, cache,
    )  # fmt: skip
