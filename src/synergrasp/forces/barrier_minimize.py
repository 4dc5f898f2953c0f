"""Minimisers of the barrier V: damped Newton (default) and Nelder-Mead (the paper's).

See :mod:`synergrasp.forces.barrier` for how they compare on the six-contact power grasp.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..checks import parse_choice
from .barrier_function import BarrierFunction


class Method(enum.Enum):
    """Minimiser of V: damped Newton (default) or Nelder-Mead (the paper's fminsearch)."""

    NEWTON = "newton"
    NELDER_MEAD = "nelder-mead"

    @classmethod
    def parse(cls, value) -> Method:
        return parse_choice(cls, value, "method")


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
        B.value,
        np.array(y0, dtype=float),
        method="Nelder-Mead",
        options=dict(maxiter=200 * n, maxfev=200 * n, xatol=1e-4, fatol=1e-4),
    )
    V, g, _ = B.value_grad_hess(res.x)
    return MinimizeReport(
        res.x, V, float(np.linalg.norm(g)), int(res.nit), int(res.nfev), bool(res.success)
    )
