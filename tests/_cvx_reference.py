"""Independent reference solves of the cone programs through CVXPY with ECOS.

Written straight from the paper's cone equations (32)-(33) in each contact's components, not
from :mod:`synergrasp.forces.cones`, so that a mistake in the shared cone map would show up.
"""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np

from synergrasp.model.contacts import ContactType

ECOS_OPTS = dict(solver=cp.ECOS, abstol=1e-10, reltol=1e-10, feastol=1e-10, max_iters=500)


def _solve(prob):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        prob.solve(**ECOS_OPTS)


def _contact_constraints(f, types, mu, mu_t, shift=None, f_min=None, f_max=math.inf):
    cons, o = [], 0
    for t in types:
        t = ContactType.parse(t)
        if t is ContactType.FRICTIONLESS:
            fn = f[o]
            cons.append(fn - (0 if shift is None else shift) >= 0)
            forces = [f[o]]
            o += 1
        else:
            ft1, ft2, fn = f[o], f[o + 1], f[o + 2]
            lim = fn - (0 if shift is None else shift)
            if t is ContactType.HARD_FINGER:
                cons.append(cp.norm(cp.hstack([ft1, ft2])) <= mu * lim)
            else:
                cons.append(cp.norm(cp.hstack([ft1 / mu, ft2 / mu, f[o + 3] / mu_t])) <= lim)
            forces = [ft1, ft2, fn]
            o += t.size
        if f_min is not None:
            cons.append(fn >= f_min)
        if math.isfinite(f_max):
            cons.append(cp.norm(cp.hstack(forces)) <= f_max)
    return cons


def normal_rows(types):
    out, o = [], 0
    for t in types:
        t = ContactType.parse(t)
        out.append(o + t.normal_index)
        o += t.size
    return out


def cvx_margin(E_s, types, mu, mu_t):
    """(status, t*) of the margin program of COMMON's formulation, solved with ECOS."""
    y = cp.Variable(E_s.shape[1])
    t = cp.Variable()
    f = E_s @ y
    cons = _contact_constraints(f, types, mu, mu_t, shift=t)
    cons.append(cp.sum(f[normal_rows(types)]) == 1)
    prob = cp.Problem(cp.Maximize(t), cons)
    _solve(prob)
    return prob.status, (None if t.value is None else float(t.value))


def cvx_gfo(E_s, f0, types, mu, mu_t, f_min, f_max, cost, J=None, S=None):
    """(status, Psi*, y*) of (34) with ``Psi`` as a norm (SOC/LP form), solved with ECOS."""
    y = cp.Variable(E_s.shape[1])
    f = f0 + E_s @ y
    cons = _contact_constraints(f, types, mu, mu_t, f_min=f_min, f_max=f_max)
    psi = {
        "f2": lambda: cp.norm(f, 2),
        "finf": lambda: cp.norm(f, "inf"),
        "tau2": lambda: cp.norm(J.T @ f, 2),
        "eta2": lambda: cp.norm(S.T @ (J.T @ f), 2),
    }[cost]()
    prob = cp.Problem(cp.Minimize(psi), cons)
    _solve(prob)
    return prob.status, prob.value, (None if y.value is None else np.asarray(y.value))
