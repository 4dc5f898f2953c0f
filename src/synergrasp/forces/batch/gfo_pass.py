"""One batched pass of GFO programs and its certificates (:func:`gfo_pass`), used by
:func:`.solve.solve_gfo_batch`; split from :mod:`.solve` to keep each module small."""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from ..gfo_program import Cost
from .certificates import FEAS_TOL, GAP_TOL, cone_residuals, dual_bound, in_cone
from .ipm import INFEASIBLE, INFEASIBLE_RADIUS, infeasibility_radius, solve_cone_batch
from .programs import gfo_stack


def _violation(cones, scale, f, f_min, f_max, tau_f, lim) -> np.ndarray:
    """Largest violation (B,) N (or N·m) of the cones, f_min, f_max (B,) and torque limits."""
    viol = np.maximum(
        np.max(cone_residuals(cones, f, scale), axis=1), f_min - np.min(f[:, cones.normal], axis=1)
    )
    if np.all(np.isfinite(f_max)):
        viol = np.maximum(viol, np.max(cones.force_norms(f), axis=1) - f_max)
    if tau_f is not None:
        viol = np.maximum(viol, np.max(np.abs(tau_f) - lim, axis=1))
    return viol


def rows_of(a, j):
    """Rows ``j`` of a stacked array, or of each array of a tuple (the torque rows)."""
    return tuple(rows_of(b, j) for b in a) if isinstance(a, tuple) else a[j]


def gfo_pass(cost: Cost, data: tuple, relax: bool):
    """One batched solve of GFO programs; ``(x, ipm status, iterations, f (B, c), ok,
    proved)``, ``proved`` the programs the method stopped INFEASIBLE with a Farkas ray of
    infeasibility radius >= :data:`.ipm.INFEASIBLE_RADIUS` (recomputed from G, h, z: a
    relaxation proved infeasible proves the GFO infeasible).

    ``data = (cones, E, F0, f_min, f_max, WE, Wf0, tau, scale)`` as :func:`.programs.gfo_stack`
    takes them. ``ok`` marks the certified optima (module doc): a force meeting the cones,
    ``f_min``, ``f_max`` and ``|J^T f| <= tau_max`` to ``FEAS_TOL`` whose cost exceeds the dual
    bound by at most ``GAP_TOL``.

    With ``relax`` the program is solved without the ``f_max`` SOC rows and the torque-limit
    rows — a relaxation of the GFO — while ``ok`` still checks those limits on the returned
    force. This is exact: the relaxation's dual bound is a lower bound of its optimum, hence of
    the constrained optimum (the relaxation's feasible set contains the GFO's), and a force that
    meets every constraint of the GFO is feasible for it, its cost an upper bound; the same gap
    certifies it as the GFO's optimum (a relaxation's optimum feasible for the original is
    optimal for it). The instances it does not certify (a limit active at the optimum, or the
    relaxed iterate undecided) are solved again with the rows. On the power grasp (f_max = 30 N,
    ``||f|| ~ 3 N``) the rows are 24 of 62 and inactive on every subset.
    """
    cones, E, F0, lo, hi, WE, Wf0, tau, sc = data
    e = E.shape[2]
    hi_prog = np.full_like(hi, math.inf) if relax else hi
    prog = gfo_stack(cones, E, F0, lo, hi_prog, WE, Wf0, tau=None if relax else tau, scale=sc)
    x, _, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    f = F0 + np.einsum("bce,be->bc", E, x[:, :e])
    fscale = np.maximum(1.0, np.max(np.abs(f), axis=1))
    tau_f = None if tau is None else tau[1] + np.einsum("bte,be->bt", tau[0], x[:, :e])
    viol = _violation(cones, sc, f, lo, hi, tau_f, None if tau is None else tau[2])
    if cost is Cost.FINF:
        upper = np.max(np.abs(f), axis=1)
    else:
        Wf = Wf0 + np.einsum("bre,be->br", cast(np.ndarray, WE), x[:, :e])  # not finf
        upper = np.linalg.norm(Wf, axis=1)
    lower = dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
    ok = (viol <= FEAS_TOL * fscale) & in_cone(z, prog.l, prog.q)
    ok &= upper - lower <= GAP_TOL * np.maximum(1.0, upper)
    proved = st == INFEASIBLE
    if np.any(proved):
        j = np.nonzero(proved)[0]
        radius = infeasibility_radius(prog.G[j], prog.h[j], z[j], prog.l, prog.q)
        proved[j] = radius >= INFEASIBLE_RADIUS
    return x, st, it, f, ok, proved
