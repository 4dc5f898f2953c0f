"""Force closure, GFO (34) and the barrier V (35)-(42) as the studies call them.

Interim implementation for the studies, written to the project's shared cone-program
formulation (force closure: margin program with sum f_n = 1; GFO: the four costs with f_n >=
f_min and optional ||f_i|| <= f_max; barrier: V exactly as MODEL.md with Newton's method from a
strictly feasible start). Clarabel is called directly.

Every function returns a small frozen record with a ``status`` string: ``"optimal"``,
``"force_closure"``, ``"not_force_closure"``, ``"infeasible"``, ``"solver_failure"``; a grasp
that is not force-closure or is infeasible is a status, never an exception.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..contacts import ContactType

#: Least closure margin (fraction of the total normal force) that counts as strictly inside.
MARGIN_TOL = 1e-7

FORCE_CLOSURE = "force_closure"
NOT_FORCE_CLOSURE = "not_force_closure"
OPTIMAL = "optimal"
INFEASIBLE = "infeasible"
SOLVER_FAILURE = "solver_failure"


@dataclass(frozen=True, eq=False)
class Cones:
    """Contact cones of one grasp: cone vector ``u = scale * f[perm]`` per contact.

    Hard finger: ``(f_n, f_t1/mu, f_t2/mu)``; soft finger: ``(f_n, f_t1/mu, f_t2/mu,
    m_n/mu_t)``; frictionless: ``(f_n,)`` in the nonnegative cone.
    """

    types: tuple
    mu: float
    mu_t: float
    offsets: np.ndarray  # (k + 1,)
    normal: np.ndarray  # (k,) index of f_n in f
    perm: np.ndarray  # (c,)
    scale: np.ndarray  # (c,)
    force_blocks: tuple  # per contact: indices of its force components (no m_n)

    @property
    def k(self) -> int:
        return len(self.types)

    @property
    def c(self) -> int:
        return int(self.offsets[-1])


def make_cones(types: Sequence, mu: float, mu_t: float = 1.0) -> Cones:
    types = tuple(ContactType.parse(t) for t in types)
    offsets = np.concatenate([[0], np.cumsum([t.size for t in types])]).astype(int)
    perm, scale, normal, blocks = [], [], [], []
    for t, o in zip(types, offsets[:-1], strict=True):
        if t is ContactType.FRICTIONLESS:
            perm += [o]
            scale += [1.0]
            normal.append(o)
            blocks.append((o,))
            continue
        perm += [o + 2, o, o + 1]
        scale += [1.0, 1.0 / mu, 1.0 / mu]
        if t is ContactType.SOFT_FINGER:
            perm.append(o + 3)
            scale.append(1.0 / mu_t)
        normal.append(o + 2)
        blocks.append((o, o + 1, o + 2))
    return Cones(
        types, float(mu), float(mu_t), offsets, np.array(normal), np.array(perm),
        np.array(scale), tuple(blocks),
    )  # fmt: skip


def _clarabel_cones(cones: Cones) -> list:
    import clarabel

    out = []
    for t in cones.types:
        if t is ContactType.FRICTIONLESS:
            out.append(clarabel.NonnegativeConeT(1))
        else:
            out.append(clarabel.SecondOrderConeT(t.size))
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


@dataclass(frozen=True)
class ClosureOut:
    status: str
    margin: float | None
    reason: str


def force_closure(E_s: np.ndarray, cones: Cones, rank_G: int) -> ClosureOut:
    """Definition 1 by the margin program: max t s.t. cones with f_n - t, f = E_s y, sum f_n = 1."""
    import clarabel

    if rank_G < 6:
        return ClosureOut(NOT_FORCE_CLOSURE, None, f"rank G = {rank_G} < 6")
    c, e = E_s.shape
    if e == 0:
        return ClosureOut(NOT_FORCE_CLOSURE, None, "e_s = 0")
    A = np.zeros((1 + c, e + 1))
    A[0, :e] = E_s[cones.normal].sum(axis=0)
    A[1:, :e] = -(cones.scale[:, None] * E_s[cones.perm])
    A[1 + cones.offsets[:-1], e] = 1.0
    b = np.zeros(1 + c)
    b[0] = 1.0
    q = np.zeros(e + 1)
    q[e] = -1.0
    status, x, _ = _solve(None, q, A, b, [clarabel.ZeroConeT(1), *_clarabel_cones(cones)])
    if status in _INFEASIBLE:
        return ClosureOut(NOT_FORCE_CLOSURE, None, "normalisation infeasible")
    if status not in _SOLVED:
        return ClosureOut(SOLVER_FAILURE, None, status)
    t = float(x[e])
    if t > MARGIN_TOL:
        return ClosureOut(FORCE_CLOSURE, t, "inside every cone")
    return ClosureOut(NOT_FORCE_CLOSURE, t, f"margin {t:.3g} <= {MARGIN_TOL:g}")


@dataclass(frozen=True, eq=False)
class GFOOut:
    status: str
    cost: float | None
    f: np.ndarray | None


def gfo(
    cost: str,
    E_s: np.ndarray,
    cones: Cones,
    f0: np.ndarray,
    f_min: float,
    f_max: float = math.inf,
    M: np.ndarray | None = None,
) -> GFOOut:
    """Minimise Psi over y (34): ``f = f0 + E_s y`` in the cones, ``f_n >= f_min``, optional
    ``||f_i|| <= f_max``. ``cost``: "f2" ``||f||``, "finf" ``max |f_j|``, or "tau2"/"eta2"
    ``||M f||`` with ``M = J^T`` or ``S^T J^T`` given."""
    import clarabel

    c, e = E_s.shape
    k = cones.k
    lin = cost == "finf"
    nv = e + 1  # y and an epigraph variable t
    rows_A, rows_b, cl = [], [], []

    def add(Ay, Ay_t, bb, cone):
        rows_A.append(np.hstack([Ay, Ay_t[:, None]]))
        rows_b.append(bb)
        cl.append(cone)

    zeros_c = np.zeros(c)
    # cones: u = scale * f[perm] in K  ->  -scale*E y + s = scale*f0
    U = cones.scale[:, None] * E_s[cones.perm]
    u0 = cones.scale * f0[cones.perm]
    add(-U, zeros_c, u0, None)
    cl.pop()
    cl.extend(_clarabel_cones(cones))
    # f_n >= f_min
    add(-E_s[cones.normal], np.zeros(k), f0[cones.normal] - f_min, clarabel.NonnegativeConeT(k))
    if math.isfinite(f_max):
        for blk in cones.force_blocks:
            idx = list(blk)
            Ay = np.vstack([np.zeros((1, e)), -E_s[idx]])
            add(Ay, np.zeros(len(idx) + 1), np.concatenate([[f_max], f0[idx]]),
                clarabel.SecondOrderConeT(len(idx) + 1))  # fmt: skip
    if lin:
        # -t <= f_j <= t:  t - f_j >= 0, t + f_j >= 0
        add(E_s, -np.ones(c), -f0, clarabel.NonnegativeConeT(c))
        add(-E_s, -np.ones(c), f0, clarabel.NonnegativeConeT(c))
        q = np.zeros(nv)
        q[e] = 1.0
        P = None
    else:
        Mf = np.eye(c) if cost == "f2" else np.asarray(M, dtype=float)
        ME = Mf @ E_s
        # scale the objective to order one: the argmin is unchanged, the solver's
        # (absolute) gap tolerance then means a relative accuracy of the optimum
        w = 1.0 / max(float(np.linalg.norm(ME, 2)) ** 2, 1e-300)
        P = np.zeros((nv, nv))
        P[:e, :e] = w * (ME.T @ ME)
        q = np.zeros(nv)
        q[:e] = w * (ME.T @ (Mf @ f0))
        # keep t bounded: t = 0 fixed
        add(np.zeros((1, e)), np.ones(1), np.zeros(1), clarabel.ZeroConeT(1))
    A = np.vstack(rows_A)
    b = np.concatenate(rows_b)
    status, x, _ = _solve(P, q, A, b, cl)
    if status in _INFEASIBLE:
        return GFOOut(INFEASIBLE, None, None)
    if status not in _SOLVED:
        return GFOOut(SOLVER_FAILURE, None, None)
    f = f0 + E_s @ x[:e]
    if cost == "f2":
        val = float(np.linalg.norm(f))
    elif cost == "finf":
        val = float(np.max(np.abs(f)))
    else:
        val = float(np.linalg.norm(np.asarray(M) @ f))
    return GFOOut(OPTIMAL, val, f)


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


def barrier_terms(f: np.ndarray, cones: Cones, mu: float, f_min: float, f_max: float):
    """psi (k, 3) and, per contact, the gradients (k, 3, m) and Hessians (k, 3, m, m) of psi in
    the contact's force components (m = 3 for hard / soft fingers, 1 for frictionless)."""
    alpha = 1.0 / math.sqrt(1.0 + mu * mu)
    psi, grads, hess = [], [], []
    for blk, nrm in zip(cones.force_blocks, cones.normal, strict=True):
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
    E_s: np.ndarray, cones: Cones, f0: np.ndarray, f_min: float, f_max: float, eps: float
) -> BarrierOut:
    """Minimise V(y) (35), f = f0 + E_s y, by damped Newton from a strictly feasible start."""
    import clarabel

    e = E_s.shape[1]
    mu = cones.mu
    if e == 0 or not math.isfinite(f_max):
        return BarrierOut(INFEASIBLE)
    alpha = 1.0 / math.sqrt(1.0 + mu * mu)
    # phase 1: max t s.t. psi_k(y) <= -t for every contact and type
    rows_A, rows_b, cl = [], [], []
    for blk, nrm in zip(cones.force_blocks, cones.normal, strict=True):
        idx = list(blk)
        m = len(idx)
        # friction: ||f_i|| <= (f_n - t)/alpha
        A = np.zeros((m + 1, e + 1))
        A[0, :e] = -E_s[nrm] / alpha
        A[0, e] = 1.0 / alpha
        A[1:, :e] = -E_s[idx]
        rows_A.append(A)
        rows_b.append(np.concatenate([[f0[nrm] / alpha], f0[idx]]))
        cl.append(clarabel.SecondOrderConeT(m + 1))
        # max force: ||f_i|| <= f_max - t
        A = np.zeros((m + 1, e + 1))
        A[0, e] = 1.0
        A[1:, :e] = -E_s[idx]
        rows_A.append(A)
        rows_b.append(np.concatenate([[f_max], f0[idx]]))
        cl.append(clarabel.SecondOrderConeT(m + 1))
        # min normal: f_n - f_min - t >= 0
        A = np.zeros((1, e + 1))
        A[0, :e] = -E_s[nrm]
        A[0, e] = 1.0
        rows_A.append(A)
        rows_b.append(np.array([f0[nrm] - f_min]))
        cl.append(clarabel.NonnegativeConeT(1))
    q = np.zeros(e + 1)
    q[e] = -1.0
    status, x, _ = _solve(None, q, np.vstack(rows_A), np.concatenate(rows_b), cl)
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
        for i, blk in enumerate(cones.force_blocks):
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
    for blk, nrm in zip(cones.force_blocks, cones.normal, strict=True):
        fi = f[list(blk)]
        theta.append(math.acos(max(-1.0, min(1.0, f[nrm] / np.linalg.norm(fi)))))
    theta = np.array(theta)
    return BarrierOut(
        OPTIMAL, float(Vk.sum()), float(Vk[:, 0].sum()), float(Vk[:, 1].sum()),
        float(Vk[:, 2].sum()), psi, theta, float(theta.sum()), f, it, t1,
    )  # fmt: skip
