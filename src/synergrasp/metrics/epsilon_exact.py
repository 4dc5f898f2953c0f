"""The Ferrari-Canny epsilon over the exact friction cones (see :mod:`.epsilon`).

``epsilon = min_{||u|| = 1} h_W(u)`` with the closed-form support of each contact,
``h_i(u) = a_n + ||Lambda a_t||``, ``a = (D G_i)^T u``; ``h_1 = max_i h_i`` and
``h_inf = sum_i max(0, h_i)``. The sphere minimisation is local (SLSQP on the epigraph, started
from the nearest facet normals of the linearised L1 hull and the signed axes); the value
reported is the support at the minimiser computed by a cone program (Clarabel).
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import check_array, check_positive
from ..errors import InputError
from ..forces.cones import clarabel_cones, contact_cones
from ..model.contacts import ContactType
from .epsilon import (
    Epsilon,
    WrenchNorm,
    _blocks,
    _hull,
    _not_full,
    _result,
    _scaled_rows,
    primitive_wrenches,
)


def _contact_terms(G_L, types, mu, mu_t):
    """Per contact: (B_i (d, c_i), normal index, tangential indices, weights Lambda)."""
    out = []
    for t, B in _blocks(G_L, types):
        if t is ContactType.FRICTIONLESS:
            out.append((B, 0, np.zeros(0, int), np.zeros(0)))
        elif t is ContactType.HARD_FINGER:
            out.append((B, 2, np.array([0, 1]), np.array([mu, mu])))
        else:
            out.append((B, 2, np.array([0, 1, 3]), np.array([mu, mu, mu_t])))
    return out


def _h_and_grad(terms, u):
    """Each contact's exact support ``h_i(u)`` (k,) and its gradient (k, d)."""
    h, g = np.zeros(len(terms)), np.zeros((len(terms), u.size))
    for i, (B, ni, ti, lam) in enumerate(terms):
        a = B.T @ u
        h[i] = a[ni]
        gi = B[:, ni].copy()
        if ti.size:
            v = lam * a[ti]
            nv = float(np.linalg.norm(v))
            h[i] += nv
            if nv > 0:
                gi += B[:, ti] @ (lam * v / nv)
        g[i] = gi
    return h, g


def support_exact(G, types, mu, mu_t, L, u, norm="l1", rows=None) -> float:
    """Closed-form support ``h_W(u)`` of the exact-cone wrench space (module doc) at ``u`` (d,)."""
    norm = WrenchNorm.parse(norm)
    G_L = _scaled_rows(G, L, rows)
    terms = _contact_terms(G_L, types, float(mu), float(mu_t))
    h, _ = _h_and_grad(terms, check_array(u, "u", (G_L.shape[0],)))
    return float(np.max(h)) if norm is WrenchNorm.L1 else float(np.sum(np.maximum(h, 0.0)))


def support_cone_program(
    G, types, mu, mu_t, L, u, norm: str | WrenchNorm = "l1", rows=None
) -> float:
    """``h_W(u) = max u^T (D G f)`` over the exact cones (32)-(33), by Clarabel.

    ``L1``: ``sum_i f_n,i = 1`` (a zero-cone row); ``L-infinity``: ``f_n,i <= 1`` (nonnegative
    rows). Cones as :mod:`synergrasp.forces.cones` writes them (``T f`` in Lorentz cones).
    Settings: presolve on, gap tolerances 1e-10 (the default 1e-8 leaves ~1e-6 relative error on
    values of order 0.1, too loose to compare with the closed form), quiet.
    """
    import clarabel
    import scipy.sparse as sp

    norm = WrenchNorm.parse(norm)
    G_L = _scaled_rows(G, L, rows)
    cones = contact_cones(types, mu, mu_t)
    u = check_array(u, "u", (G_L.shape[0],))
    c, k = cones.c, cones.k
    q = -(G_L.T @ u)
    T = cones.cone_matrix()
    Nn = np.zeros((k, c))
    Nn[np.arange(k), cones.normal] = 1.0
    if norm is WrenchNorm.L1:
        A = np.vstack([Nn.sum(axis=0, keepdims=True), -T])
        b = np.concatenate([[1.0], np.zeros(c)])
        blocks = [("zero", 1), *cones.cone_blocks()]
    else:
        A = np.vstack([Nn, -T])
        b = np.concatenate([np.ones(k), np.zeros(c)])
        blocks = [("nonneg", k), *cones.cone_blocks()]
    s = clarabel.DefaultSettings()  # pyright: ignore[reportAttributeAccessIssue]  # no stubs
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = 1e-10
    solver = clarabel.DefaultSolver(  # pyright: ignore[reportAttributeAccessIssue]  # no stubs
        sp.csc_matrix((c, c)), q, sp.csc_matrix(A), b, clarabel_cones(blocks), s
    )
    sol = solver.solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        raise InputError(f"support cone program: Clarabel returned {sol.status}")
    return float(-sol.obj_val)


def _minimise_on_sphere(terms, u0, norm):
    from scipy.optimize import minimize

    k = len(terms)
    d = u0.size
    if norm is WrenchNorm.L1:
        x0 = np.concatenate([u0, [np.max(_h_and_grad(terms, u0)[0])]])

        def cons(x):
            return x[d] - _h_and_grad(terms, x[:d])[0]

        def cons_jac(x):
            _, g = _h_and_grad(terms, x[:d])
            return np.hstack([-g, np.ones((k, 1))])

        def obj(x: np.ndarray) -> float:
            return float(x[d])

        def obj_jac(x: np.ndarray) -> np.ndarray:
            return np.concatenate([np.zeros(d), [1.0]])

        extra = []
    else:
        h0 = _h_and_grad(terms, u0)[0]
        x0 = np.concatenate([u0, np.maximum(h0, 0.0)])

        def cons(x):
            return x[d:] - _h_and_grad(terms, x[:d])[0]

        def cons_jac(x):
            _, g = _h_and_grad(terms, x[:d])
            return np.hstack([-g, np.eye(k)])

        def obj(x: np.ndarray) -> float:
            return float(np.sum(x[d:]))

        def obj_jac(x: np.ndarray) -> np.ndarray:
            return np.concatenate([np.zeros(d), np.ones(k)])

        extra = [
            {
                "type": "ineq",
                "fun": lambda x: x[d:],
                "jac": lambda x: np.hstack([np.zeros((k, d)), np.eye(k)]),
            }
        ]
    res = minimize(
        obj,
        x0,
        jac=obj_jac,
        method="SLSQP",
        constraints=[
            {"type": "ineq", "fun": cons, "jac": cons_jac},
            {
                "type": "eq",
                "fun": lambda x: x[:d] @ x[:d] - 1.0,
                "jac": lambda x: np.concatenate([2 * x[:d], np.zeros(x.size - d)]),
            },
            *extra,
        ],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    u = res.x[:d] / np.linalg.norm(res.x[:d])
    h, _ = _h_and_grad(terms, u)
    val = float(np.max(h)) if norm is WrenchNorm.L1 else float(np.sum(np.maximum(h, 0.0)))
    return val, u


def ferrari_canny_exact(
    G,
    types,
    mu: float,
    mu_t: float,
    L: float,
    norm="l1",
    m_start: int = 16,
    starts: int = 8,
    rows=None,
) -> Epsilon:
    """Ferrari-Canny epsilon over the exact friction cones (module doc).

    ``m_start`` edges give the linearised hull whose ``starts`` nearest facet normals start the
    local minimisations of ``h_W`` on the unit sphere; the best minimiser's support is then
    evaluated by :func:`support_cone_program`. Parameters as :func:`ferrari_canny_linearised`.
    """
    norm = WrenchNorm.parse(norm)
    G = check_array(G, "G", (6, None))
    mu, mu_t = check_positive(mu, "mu"), check_positive(mu_t, "mu_t")
    G_L = _scaled_rows(G, L, rows)
    d = G_L.shape[0]
    W = primitive_wrenches(G, types, mu, mu_t, L, m_start, rows)
    pts = np.hstack(W).T  # the L1 hull's facet normals start both norms' searches
    hull = _hull(pts)
    if hull is None:
        return _not_full(norm, None, L, "socp", f"the wrench space is not {d}-dimensional")
    terms = _contact_terms(G_L, types, mu, mu_t)
    order = np.argsort(-hull.equations[:, -1])[: max(1, int(starts))]
    inits = [hull.equations[j, :d] for j in order] + list(np.vstack([np.eye(d), -np.eye(d)]))
    best, u_best = math.inf, None
    for u0 in inits:
        val, u = _minimise_on_sphere(terms, u0, norm)
        if val < best:
            best, u_best = val, u
    signed = support_cone_program(G, types, mu, mu_t, L, u_best, norm, rows)
    scale = float(np.max(np.linalg.norm(pts, axis=1)))
    return _result(signed, scale, u_best, norm, None, L, "socp")
