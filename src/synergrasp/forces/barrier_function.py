"""The barrier function V (paper (35)-(42)) with its analytic gradient and Hessian.

See :mod:`synergrasp.forces.barrier` for the definitions, the choices made for soft fingers and
frictionless contacts and why ``f_max`` must be finite. :func:`barrier_of` builds ``V`` from a
:class:`~synergrasp.forces.problem.ForceProblem`; :func:`barrier_function` from arrays.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_positive
from ..errors import InputError
from ..model.contacts import ContactType
from .cones import ContactCones
from .problem import ForceProblem

#: Default eps (N) of (41); the paper used 1e-3 to 1e-7 N.
EPS_DEFAULT = 1e-6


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

    Build it with :func:`barrier_of` (from a :class:`~synergrasp.forces.problem.ForceProblem`)
    or :func:`barrier_function` (from arrays). ``cones``, ``E_s`` (c, e), ``f0`` (c,) N,
    ``f_min`` and ``f_max`` (N) are the problem's; ``eps`` (N) the switch point of (41);
    ``friction_contacts`` lists the contacts with a friction term.
    """

    problem: ForceProblem
    eps: float
    friction_contacts: tuple
    _fric: _NormTerms = field(repr=False)
    _max: _NormTerms = field(repr=False)

    @property
    def cones(self) -> ContactCones:
        return self.problem.cones

    @property
    def E_s(self) -> np.ndarray:
        return self.problem.E_s

    @property
    def f0(self) -> np.ndarray:
        return self.problem.f0

    @property
    def f_min(self) -> float:
        return self.problem.f_min

    @property
    def f_max(self) -> float:
        return self.problem.f_max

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
        np.array(rows, dtype=int),
        np.array(scale, dtype=float),
        np.array(owner, dtype=int),
        np.array(starts, dtype=int),
        np.array(alpha, dtype=float),
        np.array(lin, dtype=int),
        float(gamma),
        float(delta),
    )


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
    # V does not depend on rank G (only the minimisation's structural check does)
    problem = ForceProblem.from_arrays(E_s, types, mu, mu_t, 6, f0, f_min, f_max)
    return barrier_of(problem, eps)


def barrier_of(problem: ForceProblem, eps: float = EPS_DEFAULT) -> BarrierFunction:
    """``V`` (42) of a :class:`~synergrasp.forces.problem.ForceProblem` (its cones, ``E_s``,
    ``f0``, ``f_min`` and ``f_max``; torque limits have no term in V). Checks what V needs
    beyond the problem: ``eps > 0`` and a finite ``f_max > f_min``."""
    eps = check_positive(eps, "eps")
    f_min, f_max = problem.f_min, problem.f_max
    if not math.isfinite(f_max):
        raise InputError(
            f"f_max: expected a finite largest contact force (N) for the barrier V, got {f_max}; "
            "without (38) V has no minimum: set forces.f_max in the grasp file or pass --f-max "
            "(the paper uses 30 N)"
        )
    if f_max <= f_min:
        raise InputError(f"f_min, f_max: expected f_min < f_max, got {f_min} >= {f_max}")
    fric_idx, fric, mx = _terms(problem.cones, float(f_max))
    return BarrierFunction(
        problem=problem, eps=eps, friction_contacts=fric_idx, _fric=fric, _max=mx
    )


def _terms(cones: ContactCones, f_max: float) -> tuple[tuple, _NormTerms, _NormTerms]:
    """The friction contacts and the terms (37), (38) of ``V`` for ``cones`` and ``f_max``
    (N): they depend on nothing else, so they are built once per cones object and ``f_max``
    (a planner's stack of problems shares one cones object) and shared (never modified)."""
    cache = cones.__dict__.setdefault("_barrier_terms", {})  # a frozen dataclass's own dict
    if f_max in cache:
        return cache[f_max]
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
    terms = (
        tuple(fric_idx),
        _norm_group(fric, -1.0, 0.0, fric_lin),
        _norm_group(mx, 0.0, -f_max, cones.normal),
    )
    cache[f_max] = terms
    return terms
