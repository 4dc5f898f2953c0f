"""Certificates that decide a batched instance from its interior-point iterate.

A feasible point bounds an optimum from one side, the dual iterate (when in the dual cone) from
the other (:func:`dual_bound`); :mod:`.solve` accepts an instance only when the two meet (see
its module doc for the rules and :data:`BRACKET_TOL`, :data:`FEAS_TOL`, :data:`GAP_TOL`).
"""

from __future__ import annotations

import math

import numpy as np

from ..cones import ContactCones
from .ipm import solve_cone_batch
from .programs import StackedProgram, _friction_rows, _scaled, gfo_stack

#: Margins within this distance of MARGIN_TOL are left to the Clarabel path.
DECISION_BAND = 1e-9
#: Largest cone / bound violation (N, relative to max(1, max|f|)) of a certified GFO force.
FEAS_TOL = 1e-7
#: Largest certified suboptimality of a GFO optimum, relative to max(1, cost).
GAP_TOL = 1e-7
#: Widest certified bracket [t_lo, t_up] of a margin (fraction of sum f_n).
BRACKET_TOL = 1e-8
#: Least ``||sum_i E_s[normal_i]||`` for which a margin program trusts the eliminated
#: normalisation (the batch's and the single closure test's).
A_NORM_MIN = 1e-6


def exceeds_f_max(cones, E, F0, f_min, f_max, scale=None) -> np.ndarray:
    """True (B,) where the least achievable largest contact force is certified above ``f_max``.

    Solves ``min tau`` s.t. cones, ``f_n >= f_min``, ``||f_i|| <= tau`` and takes its dual bound
    (dual objective less dual residual times a bound on ``||x||``, dual iterate in the cone).
    ``f_min``, ``f_max`` a number or (B,); ``scale`` (B, c) per-instance cone scales.
    """
    prog = gfo_stack(cones, E, F0, f_min, math.inf, None, None, max_force=True, scale=scale)
    x, _, z, _, _ = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    lower = dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
    f_max = np.asarray(f_max, dtype=float)
    return in_cone(z, prog.l, prog.q) & (lower > f_max * (1.0 + FEAS_TOL) + FEAS_TOL)


def infeasible_gfo(cones: ContactCones, E, F0, f_min, scale=None) -> np.ndarray:
    """True (B,) where no ``f = f0 + E_s y`` meets the friction cones and ``f_n >= f_min``,
    certified: then every GFO of these instances (any cost, ``f_max``, torque limits) is
    infeasible.

    The phase-one program ``max t`` over ``(y, t)`` s.t. every contact's cone vector of ``f``
    with ``t`` taken off its first entry (the normal force, scaled) in its cone, ``f_n - f_min
    >= t`` and ``t <= t_cap = 1 + max|f0|`` (N; keeps it bounded) is strictly feasible for any
    ``y`` and small ``t``, so the method needs no infeasible start. The GFO is feasible iff its
    optimum ``t* >= 0``; the dual bound (dual iterate in the dual cone, less the dual residual
    times a bound on ``||x||``; :func:`dual_bound`) is an upper bound on ``t*``, and an instance
    is certified infeasible when that bound is below ``-FEAS_TOL * max(1, max|f0|)``: every
    force violates a cone or ``f_min`` by more than the certified GFOs are allowed to
    (:data:`FEAS_TOL`), so the Clarabel path's feasibility tolerance (1e-8) cannot find one
    either. ``E`` (B, c, e), ``F0`` (B, c) N, ``f_min`` a number or (B,) N, ``scale`` (B, c).
    """
    B, c, e = E.shape
    lin, soc, q = _friction_rows(cones)
    TE, Tf0 = _scaled(cones, scale, E), _scaled(cones, scale, F0)
    first = np.zeros(c)
    first[cones.offsets[:-1]] = 1.0  # t comes off each block's first entry
    lo = np.broadcast_to(np.asarray(f_min, dtype=float).reshape(-1, 1), (B, 1))
    f_scale = np.maximum(1.0, np.max(np.abs(F0), axis=1))  # (B,)
    k = cones.k
    G = np.zeros((B, lin.size + k + 1 + soc.size, e + 1))
    h = np.empty((B, G.shape[1]))
    G[:, : lin.size, :e] = -TE[:, lin]
    G[:, : lin.size, e] = first[lin]
    h[:, : lin.size] = Tf0[:, lin]
    r = lin.size
    G[:, r : r + k, :e] = -E[:, cones.normal]
    G[:, r : r + k, e] = 1.0  # f_n - f_min - t >= 0
    h[:, r : r + k] = F0[:, cones.normal] - lo
    G[:, r + k, e] = 1.0  # t <= t_cap
    h[:, r + k] = f_scale
    r += k + 1
    G[:, r:, :e] = -TE[:, soc]
    G[:, r:, e] = first[soc]
    h[:, r:] = Tf0[:, soc]
    cvec = np.zeros(e + 1)
    cvec[e] = -1.0
    prog = StackedProgram(G, h, cvec, r, np.array(q, dtype=int))
    x, _, z, _, _ = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    t_up = -dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
    return in_cone(z, prog.l, prog.q) & (t_up < -FEAS_TOL * f_scale)


def dual_bound(prog, z: np.ndarray, x_bound: np.ndarray) -> np.ndarray:
    """Lower bound (B,) on each program's optimum from its dual iterate ``z`` (B, m).

    For any feasible ``x``: ``c^T x = -h^T z + r^T x + s^T z >= -h^T z - ||r|| ||x||`` with the
    dual residual ``r = G^T z + c`` (``z`` in the dual cone); ``||x||`` is bounded by twice
    ``x_bound`` (B,), a bound near the optimum.
    """
    rx = np.einsum("bmn,bm->bn", prog.G, z) + prog.c
    return -np.einsum("bm,bm->b", prog.h, z) - np.linalg.norm(rx, axis=1) * 2.0 * x_bound


def in_cone(z: np.ndarray, l: int, q) -> np.ndarray:
    """True (B,) where every block of ``z`` (B, m) is in its (self-dual) cone."""
    ok = np.all(z[:, :l] >= 0.0, axis=1)
    q = np.asarray(q, dtype=int)
    if q.size == 0:
        return ok
    starts = l + np.concatenate([[0], np.cumsum(q)[:-1]])
    sq = z[:, l:] ** 2
    sq[:, starts - l] = 0.0
    tails = np.sqrt(np.add.reduceat(sq, starts - l, axis=1))  # (B, n_soc)
    return ok & np.all(z[:, starts] >= tails, axis=1)


def cone_residuals(cones: ContactCones, f: np.ndarray, scale=None) -> np.ndarray:
    """:meth:`ContactCones.cone_residuals` (B, k) of forces ``f`` (B, c), with per-instance
    cone scales ``scale`` (B, c) (contacts of the same types, own ``mu``, ``mu_t``) if given."""
    if scale is None:
        return cones.cone_residuals(f)
    first = cones.offsets[:-1]
    u = scale * f[:, cones.perm]
    sq = u * u
    sq[:, first] = 0.0
    return np.sqrt(np.add.reduceat(sq, first, axis=1)) - u[:, first]


def margin_of(cones: ContactCones, f: np.ndarray, scale=None) -> np.ndarray:
    """``min_i (-cone residual_i) / sum f_n`` (B,) of forces ``f`` (B, c)."""
    total = f[:, cones.normal].sum(axis=1)
    res = cone_residuals(cones, f, scale)
    return np.min(-res, axis=1) / np.where(total > 0.0, total, np.nan)
