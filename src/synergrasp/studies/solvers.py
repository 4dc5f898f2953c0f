"""The barrier V (35)-(42) as the studies call it (interim, until ``synergrasp.barrier``).

V exactly as MODEL.md states it, minimised by damped Newton from a strictly feasible start found
by a phase-1 cone program (maximise t with every psi <= -t); Clarabel is called directly. The
result is a frozen record with a ``status`` string: ``"optimal"``, ``"infeasible"`` (no strictly
feasible force: V is not defined, as the paper's curves) or ``"solver_failure"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..cones import ContactCones

OPTIMAL = "optimal"
INFEASIBLE = "infeasible"
SOLVER_FAILURE = "solver_failure"


def force_blocks(cones: ContactCones) -> list[list[int]]:
    """Per contact, the indices in f of its force components (soft-finger m_n excluded)."""
    return [list(cones.force_rows[cones.force_owner == i]) for i in range(cones.k)]


def _phase1_cones(cones: ContactCones) -> list:
    import clarabel

    out = []
    for blk in force_blocks(cones):
        m = len(blk)
        out += [
            clarabel.SecondOrderConeT(m + 1),
            clarabel.SecondOrderConeT(m + 1),
            clarabel.NonnegativeConeT(1),
        ]
    return out


def _solve(P, q, A, b, cone_list):
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    n = A.shape[1]
    P = sp.csc_matrix(P if P is not None else (n, n))
    solver = clarabel.DefaultSolver(sp.triu(P).tocsc(), q, sp.csc_matrix(A), b, cone_list, settings)
    sol = solver.solve()
    return str(sol.status), np.array(sol.x), np.array(sol.z)


_SOLVED = {"Solved", "AlmostSolved"}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible"}


@dataclass(frozen=True, eq=False)
class BarrierOut:
    """Minimum of V (42): ``V``, the per-type sums ``V_f, V_m, V_M``, ``psi`` (k, 3) (columns
    friction, min normal, max force; N), ``theta`` (k,) rad, ``Theta`` rad, ``f`` (c,) N."""

    status: str
    V: float | None = None
    V_f: float | None = None
    V_m: float | None = None
    V_M: float | None = None
    psi: np.ndarray | None = None
    theta: np.ndarray | None = None
    Theta: float | None = None
    f: np.ndarray | None = None
    iterations: int = 0
    phase1_margin: float | None = None


def _v_branches(psi: np.ndarray, eps: float):
    """V_ij,k (41) and its first two derivatives in psi, elementwise (d = 2)."""
    a, b, c = 1.5 / eps**4, 4.0 / eps**3, 3.0 / eps**2
    inside = psi < -eps
    ps = np.where(inside, psi, -2 * eps)  # safe value in the unused branch
    V = np.where(inside, 0.5 / ps**2, a * psi**2 + b * psi + c)
    d1 = np.where(inside, -1.0 / ps**3, 2 * a * psi + b)
    d2 = np.where(inside, 3.0 / ps**4, 2 * a)
    return V, d1, d2


def barrier_terms(f: np.ndarray, cones: ContactCones, mu: float, f_min: float, f_max: float):
    """psi (k, 3) and, per contact, the gradients (k, 3, m) and Hessians (k, 3, m, m) of psi in
    the contact's force components (m = 3 for hard / soft fingers, 1 for frictionless)."""
    alpha = 1.0 / math.sqrt(1.0 + mu * mu)
    psi, grads, hess = [], [], []
    for blk, nrm in zip(force_blocks(cones), cones.normal, strict=True):
        fi = f[list(blk)]
        m = fi.size
        j = list(blk).index(int(nrm))
        r = float(np.linalg.norm(fi))
        u = fi / r if r > 0 else np.zeros(m)
        Pu = (np.eye(m) - np.outer(u, u)) / r if r > 0 else np.zeros((m, m))
        en = np.zeros(m)
        en[j] = 1.0
        psi.append([alpha * r - fi[j], f_min - fi[j], r - f_max])
        grads.append([alpha * u - en, -en, u])
        hess.append([alpha * Pu, np.zeros((m, m)), Pu])
    return np.array(psi), grads, hess


def barrier(
    E_s: np.ndarray, cones: ContactCones, f0: np.ndarray, f_min: float, f_max: float, eps: float
) -> BarrierOut:
    """Minimise V(y) (35), f = f0 + E_s y, by damped Newton from a strictly feasible start."""

    e = E_s.shape[1]
    mu = cones.mu
    if e == 0 or not math.isfinite(f_max):
        return BarrierOut(INFEASIBLE)
    alpha = 1.0 / math.sqrt(1.0 + mu * mu)
    # phase 1: max t s.t. psi_k(y) <= -t for every contact and type
    rows_A, rows_b = [], []
    for blk, nrm in zip(force_blocks(cones), cones.normal, strict=True):
        idx = list(blk)
        m = len(idx)
        # friction: ||f_i|| <= (f_n - t)/alpha
        A = np.zeros((m + 1, e + 1))
        A[0, :e] = -E_s[nrm] / alpha
        A[0, e] = 1.0 / alpha
        A[1:, :e] = -E_s[idx]
        rows_A.append(A)
        rows_b.append(np.concatenate([[f0[nrm] / alpha], f0[idx]]))
        # max force: ||f_i|| <= f_max - t
        A = np.zeros((m + 1, e + 1))
        A[0, e] = 1.0
        A[1:, :e] = -E_s[idx]
        rows_A.append(A)
        rows_b.append(np.concatenate([[f_max], f0[idx]]))
        # min normal: f_n - f_min - t >= 0
        A = np.zeros((1, e + 1))
        A[0, :e] = -E_s[nrm]
        A[0, e] = 1.0
        rows_A.append(A)
        rows_b.append(np.array([f0[nrm] - f_min]))
    q = np.zeros(e + 1)
    q[e] = -1.0
    status, x, _ = _solve(None, q, np.vstack(rows_A), np.concatenate(rows_b), _phase1_cones(cones))
    if status in _INFEASIBLE:
        return BarrierOut(INFEASIBLE)
    if status not in _SOLVED:
        return BarrierOut(SOLVER_FAILURE)
    t1 = float(x[e])
    if t1 <= 0.0:
        return BarrierOut(INFEASIBLE, phase1_margin=t1)
    y = x[:e].copy()

    def value_grad_hess(y, need=True):
        f = f0 + E_s @ y
        psi, gr, he = barrier_terms(f, cones, mu, f_min, f_max)
        V, d1, d2 = _v_branches(psi, eps)
        if not need:
            return float(V.sum()), None, None
        g = np.zeros(e)
        H = np.zeros((e, e))
        for i, blk in enumerate(force_blocks(cones)):
            Ei = E_s[list(blk)]
            for kk in range(3):
                gi = Ei.T @ gr[i][kk]
                g += d1[i, kk] * gi
                H += d2[i, kk] * np.outer(gi, gi) + d1[i, kk] * (Ei.T @ he[i][kk] @ Ei)
        return float(V.sum()), g, H

    it = 0
    for it in range(1, 201):  # noqa: B007
        V, g, H = value_grad_hess(y)
        try:
            d = -np.linalg.solve(H + 1e-14 * np.trace(H) / e * np.eye(e), g)
        except np.linalg.LinAlgError:
            d = -g
        dec = float(-g @ d)
        if dec <= 1e-14 * max(1.0, V):
            break
        step = 1.0
        while step > 1e-12:
            V_new, _, _ = value_grad_hess(y + step * d, need=False)
            if V_new <= V - 0.25 * step * dec:
                break
            step *= 0.5
        else:
            break
        y = y + step * d
    f = f0 + E_s @ y
    psi, _, _ = barrier_terms(f, cones, mu, f_min, f_max)
    Vk, _, _ = _v_branches(psi, eps)
    theta = []
    for blk, nrm in zip(force_blocks(cones), cones.normal, strict=True):
        fi = f[list(blk)]
        theta.append(math.acos(max(-1.0, min(1.0, f[nrm] / np.linalg.norm(fi)))))
    theta = np.array(theta)
    return BarrierOut(
        OPTIMAL, float(Vk.sum()), float(Vk[:, 0].sum()), float(Vk[:, 1].sum()),
        float(Vk[:, 2].sum()), psi, theta, float(theta.sum()), f, it, t1,
    )  # fmt: skip
