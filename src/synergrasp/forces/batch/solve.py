"""Force closure and force optimisation for a batch of internal-force bases.

:func:`batched_force_closure` and :func:`batched_gfo` take a list of ``E_s`` (one per instance,
all with the same contacts and cones) and return what :func:`synergrasp.forces.closure.force_closure_arrays`
and :func:`synergrasp.forces.optimize.optimize_forces_arrays` return instance by instance — the same
statuses (their status rules are applied unchanged), margins and optima — but solved with the
compiled interior-point method of :mod:`.ipm`, grouped by ``e_s``. An instance counts as solved
by the batch only when certificates computed from its iterate decide it:

- margin program: ``t_lo``, the margin of the returned force itself (min over contacts of the
  distance inside its cone, divided by ``sum f_n``; a feasible point, so a lower bound on
  ``t*``), and ``t_up``, the dual objective plus the dual residual times a bound on ``||x||``
  (an upper bound), with the dual iterate in the dual cone. The margin is certified to
  ``t_up - t_lo <= BRACKET_TOL`` (and reported as ``t_lo``); force-closure is certified when
  ``t_lo > MARGIN_TOL + DECISION_BAND``, not force-closure when
  ``t_up < MARGIN_TOL - DECISION_BAND``;
- GFO: the returned force meets every cone, ``f_n >= f_min`` and ``f_max`` to ``FEAS_TOL``
  (N, relative to ``max(1, max|f|)``), and its cost exceeds the dual bound (dual objective less
  dual residual times a bound on ``||x||``, dual iterate in the dual cone) by at most
  ``GAP_TOL * max(1, cost)`` in the program's units (2-norm costs use ``W / ||W||_2``).
  With a finite ``f_max``, an instance whose least achievable largest contact force (another
  batched cone program) has a certified lower bound above ``f_max`` is infeasible: INFEASIBLE,
  or NOT_FORCE_CLOSURE when the closure says so (the rule of :mod:`synergrasp.forces.optimize`).

The interior-point status itself decides nothing: an iterate that stopped on round-off but
carries these certificates is accepted, one that converged but does not is not.
  With ``w_E = 0`` and ``f_min > 0`` a certified ``t_up < -DECISION_BAND`` proves the GFO
  infeasible (a feasible force would have margin >= 0), so those instances are not solved.

Every other instance (undecided by its certificates) is solved by the Clarabel path, the
``*_arrays`` functions themselves; ``solver`` says which path decided each instance and
``fallback`` why the Clarabel path was needed (:func:`fallback_reason`: the interior-point
status — iteration limit, zero pivot, not interior, non-finite step, inaccurate — or
"uncertified" when it converged but its certificates decide nothing). The compiled method never
raises on a numerical failure (:mod:`.ipm`), so a batch always completes. Without a
``cache`` argument each such instance gets a fresh Clarabel solver (a reused one gives the same
answer since :mod:`synergrasp.forces.conic` turned equilibration off; the fresh solver keeps a batch's
result independent of any cache's history by construction). A Clarabel-path closure can be
``inaccurate`` (:mod:`synergrasp.forces.closure`); like a solver failure it is neither of the decided
closure statuses the GFO's infeasibility rule uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...checks import check_rank_G
from ..closure import MARGIN_TOL, ClosureStatus, force_closure_arrays, structural_reason
from ..cones import ContactCones, contact_cones
from ..conic import SolverCache
from ..optimize import Cost, GFOStatus, cost_weight, optimize_forces_arrays
from .ipm import CONVERGED, STATUS_NAMES, solve_cone_batch
from .programs import gfo_stack, margin_stack

#: Margins within this distance of MARGIN_TOL are left to the Clarabel path.
DECISION_BAND = 1e-9
#: Largest cone / bound violation (N, relative to max(1, max|f|)) of a certified GFO force.
FEAS_TOL = 1e-7
#: Largest certified suboptimality of a GFO optimum, relative to max(1, cost).
GAP_TOL = 1e-7
#: Widest certified bracket [t_lo, t_up] of a margin (fraction of sum f_n).
BRACKET_TOL = 1e-8

#: Values of ``solver``: decided without a solve, by the batch, by the Clarabel path.
NONE, BATCHED, CLARABEL = "none", "batched", "clarabel"


@dataclass(frozen=True, eq=False)
class BatchClosure:
    """Force closure of ``B`` instances.

    ``status`` (B,) of ClosureStatus values (str); ``margin`` (B,) ``t*`` (fraction of the
    total normal force; NaN where no program was solved); ``t_lo``, ``t_up`` (B,) the batch
    certificates (NaN where not from the batch); ``solver`` (B,) str; ``iterations`` (B,);
    ``fallback`` (B,) why the Clarabel path solved the instance (None where it did not).
    """

    status: np.ndarray
    margin: np.ndarray
    t_lo: np.ndarray
    t_up: np.ndarray
    solver: np.ndarray
    iterations: np.ndarray
    fallback: np.ndarray


@dataclass(frozen=True, eq=False)
class BatchGFO:
    """Force optimisation of ``B`` instances.

    ``status`` (B,) of GFOStatus values (str); ``value`` (B,) ``Psi`` at the optimum (N or N·m;
    NaN without a solution); ``f`` (B, c) optimal contact forces (N, contact frames; NaN rows
    without a solution); ``solver`` (B,) str; ``iterations`` (B,); ``fallback`` (B,) why the
    Clarabel path solved the instance (None where it did not).
    """

    status: np.ndarray
    value: np.ndarray
    f: np.ndarray
    solver: np.ndarray
    iterations: np.ndarray
    fallback: np.ndarray


def fallback_reason(ipm_status: int) -> str:
    """Why an instance the batch did not decide goes to the Clarabel path."""
    if ipm_status == CONVERGED:
        return (
            "uncertified: the interior-point method converged but its certificates decide nothing"
        )
    return f"interior-point method: {STATUS_NAMES.get(int(ipm_status), f'status {ipm_status}')}"


def _groups(e_s: np.ndarray, keys=None):
    keys = e_s if keys is None else keys
    for key in np.unique(keys, axis=0) if keys.ndim > 1 else np.unique(keys):
        idx = np.nonzero(np.all(keys == key, axis=-1) if keys.ndim > 1 else keys == key)[0]
        yield key, idx


def batched_force_closure(
    E_list: Sequence[np.ndarray],
    types: Sequence,
    mu: float,
    mu_t: float,
    rank_G: int,
    cache: SolverCache | None = None,
) -> BatchClosure:
    """Force closure (Definition 1) of every ``E_s`` in ``E_list`` (each (c, e_s)).

    Same contact ``types``, ``mu``, ``mu_t`` and ``rank_G`` for all; see the module docstring.
    """
    cones = contact_cones(types, mu, mu_t)
    rank_G = check_rank_G(rank_G)
    B = len(E_list)
    e_s = np.array([E.shape[1] for E in E_list], dtype=int)
    status = np.full(B, ClosureStatus.NOT_FORCE_CLOSURE.value, dtype=object)
    margin = np.full(B, np.nan)
    t_lo = np.full(B, np.nan)
    t_up = np.full(B, np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo = []
    for e, idx in _groups(e_s):
        if structural_reason(rank_G, int(e)) is not None:
            continue
        E = np.stack([E_list[i] for i in idx])
        prog, y_p, N, a_norm = margin_stack(cones, E)
        x, _, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
        iters[idx] = it
        y = y_p + np.einsum("bij,bj->bi", N, x[:, :-1])
        f = np.einsum("bce,be->bc", E, y)
        lo = _margin_of(cones, f)
        up = -_dual_bound(prog, z, 1.0 + np.linalg.norm(f, axis=1) + np.abs(x[:, -1]))
        ok = (a_norm > 1e-6) & _in_cone(z, prog.l, prog.q) & (up - lo <= BRACKET_TOL)
        fc = ok & (lo > MARGIN_TOL + DECISION_BAND)
        nfc = ok & (up < MARGIN_TOL - DECISION_BAND)
        for j, i in enumerate(idx):
            if fc[j] or nfc[j]:
                status[i] = (ClosureStatus.FORCE_CLOSURE if fc[j] else
                             ClosureStatus.NOT_FORCE_CLOSURE).value  # fmt: skip
                margin[i] = lo[j]
                t_lo[i], t_up[i] = lo[j], up[j]
                solver[i] = BATCHED
            else:
                todo.append(i)
                fallback[i] = fallback_reason(st[j])
    for i in todo:
        r = force_closure_arrays(E_list[i], types, mu, mu_t, rank_G, cache or SolverCache())
        status[i] = r.status.value
        margin[i] = np.nan if r.margin is None else r.margin
        solver[i] = CLARABEL
        iters[i] = r.iterations
    return BatchClosure(status, margin, t_lo, t_up, solver, iters, fallback)


_DECIDED = (ClosureStatus.FORCE_CLOSURE.value, ClosureStatus.NOT_FORCE_CLOSURE.value)


def _exceeds_f_max(cones, E, F0, f_min, f_max) -> np.ndarray:
    """True (B,) where the least achievable largest contact force is certified above ``f_max``.

    Solves ``min tau`` s.t. cones, ``f_n >= f_min``, ``||f_i|| <= tau`` and takes its dual bound
    (dual objective less dual residual times a bound on ``||x||``, dual iterate in the cone).
    """
    prog = gfo_stack(cones, E, F0, f_min, math.inf, None, None, max_force=True)
    x, _, z, _, _ = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    lower = _dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
    return _in_cone(z, prog.l, prog.q) & (lower > f_max * (1.0 + FEAS_TOL) + FEAS_TOL)


def _dual_bound(prog, z: np.ndarray, x_bound: np.ndarray) -> np.ndarray:
    """Lower bound (B,) on each program's optimum from its dual iterate ``z`` (B, m).

    For any feasible ``x``: ``c^T x = -h^T z + r^T x + s^T z >= -h^T z - ||r|| ||x||`` with the
    dual residual ``r = G^T z + c`` (``z`` in the dual cone); ``||x||`` is bounded by twice
    ``x_bound`` (B,), a bound near the optimum.
    """
    rx = np.einsum("bmn,bm->bn", prog.G, z) + prog.c
    return -np.einsum("bm,bm->b", prog.h, z) - np.linalg.norm(rx, axis=1) * 2.0 * x_bound


def _in_cone(z: np.ndarray, l: int, q) -> np.ndarray:
    """True (B,) where every block of ``z`` (B, m) is in its (self-dual) cone."""
    ok = np.all(z[:, :l] >= 0.0, axis=1)
    a = l
    for k in q:
        ok &= z[:, a] >= np.linalg.norm(z[:, a + 1 : a + k], axis=1)
        a += k
    return ok


def _margin_of(cones: ContactCones, f: np.ndarray) -> np.ndarray:
    """``min_i (-cone residual_i) / sum f_n`` (B,) of forces ``f`` (B, c)."""
    total = f[:, cones.normal].sum(axis=1)
    return np.min(-cones.cone_residuals(f), axis=1) / np.where(total > 0.0, total, np.nan)


def batched_gfo(
    E_list: Sequence[np.ndarray],
    types: Sequence,
    mu: float,
    mu_t: float,
    rank_G: int,
    cost: Cost | str = Cost.F2,
    f0=None,
    f_min: float = 0.1,
    f_max: float = math.inf,
    J=None,
    S_list: Sequence[np.ndarray] | None = None,
    closure: BatchClosure | None = None,
    cache: SolverCache | None = None,
) -> BatchGFO:
    """Grasping force optimisation (34) of every ``E_s`` in ``E_list``.

    Parameters as :func:`synergrasp.forces.optimize.optimize_forces_arrays`, with ``f0`` (c,) or
    (B, c) N (zero if omitted), ``S_list`` one synergy matrix (n, s) per instance (for eta2)
    and ``closure`` the :class:`BatchClosure` of the same instances (its certificates let
    infeasible instances skip the solve when ``f0 = 0`` and ``f_min > 0``).
    """
    cost = Cost.parse(cost)
    cones = contact_cones(types, mu, mu_t)
    rank_G = check_rank_G(rank_G)
    B, c = len(E_list), cones.c
    f0 = np.zeros((B, c)) if f0 is None else np.broadcast_to(np.asarray(f0, float), (B, c))
    e_s = np.array([E.shape[1] for E in E_list], dtype=int)
    status = np.full(B, GFOStatus.NOT_FORCE_CLOSURE.value, dtype=object)
    value = np.full(B, np.nan)
    fout = np.full((B, c), np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo: list[int] = []
    W: list = [None] * B
    W_unit: list = [None] * B
    if cost is not Cost.FINF:
        shared = cost is not Cost.ETA2 or S_list is None
        for i in range(B):
            if i == 0 or not shared:
                Wi = cost_weight(cost, c, J, None if S_list is None else S_list[i])
                Wi = np.eye(c) if Wi is None else Wi  # f2: W = I
                Wu = Wi / (np.linalg.norm(Wi, 2) or 1.0)
            W[i], W_unit[i] = Wi, Wu
    r_rows = np.array([0 if W[i] is None else W[i].shape[0] for i in range(B)])
    keys = np.stack([e_s, r_rows], axis=1)
    for (e, _), idx in _groups(e_s, keys):
        if structural_reason(rank_G, int(e)) is not None:
            continue
        skip = np.zeros(idx.size, dtype=bool)
        if closure is not None and f_min > 0.0:
            zero_f0 = ~np.any(f0[idx] != 0.0, axis=1)
            skip = zero_f0 & (closure.t_up[idx] < -DECISION_BAND)
        idx_s = idx[~skip]
        if idx_s.size == 0:
            continue
        E = np.stack([E_list[i] for i in idx_s])
        F0 = np.ascontiguousarray(f0[idx_s])
        if cost is Cost.FINF:
            WE = Wf0 = None
        else:
            WE = np.stack([W_unit[i] @ Eb for i, Eb in zip(idx_s, E, strict=True)])
            Wf0 = np.stack([W_unit[i] @ fb for i, fb in zip(idx_s, F0, strict=True)])
        prog = gfo_stack(cones, E, F0, f_min, f_max, WE, Wf0)
        x, _, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
        iters[idx_s] = it
        f = F0 + np.einsum("bce,be->bc", E, x[:, :e])
        scale = np.maximum(1.0, np.max(np.abs(f), axis=1))
        viol = np.maximum(
            np.max(cones.cone_residuals(f), axis=1), f_min - np.min(f[:, cones.normal], axis=1)
        )
        if math.isfinite(f_max):
            viol = np.maximum(viol, np.max(cones.force_norms(f), axis=1) - f_max)
        if cost is Cost.FINF:
            upper = np.max(np.abs(f), axis=1)
        else:
            Wf = Wf0 + np.einsum("bre,be->br", WE, x[:, :e])
            upper = np.linalg.norm(Wf, axis=1)
        lower = _dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
        ok = (viol <= FEAS_TOL * scale) & _in_cone(z, prog.l, prog.q)
        ok &= upper - lower <= GAP_TOL * np.maximum(1.0, upper)
        infeasible = np.zeros(idx_s.size, dtype=bool)
        if math.isfinite(f_max) and closure is not None and not np.all(ok):
            j_try = np.nonzero(~ok)[0]
            infeasible[j_try] = _exceeds_f_max(cones, E[j_try], F0[j_try], f_min, f_max)
        for j, i in enumerate(idx_s):
            if infeasible[j] and closure.status[i] in _DECIDED:
                # optimize's rule: an infeasible GFO is NOT_FORCE_CLOSURE if the closure says so
                nfc = closure.status[i] == ClosureStatus.NOT_FORCE_CLOSURE.value
                status[i] = (GFOStatus.NOT_FORCE_CLOSURE if nfc else GFOStatus.INFEASIBLE).value
                solver[i] = BATCHED
                continue
            if not ok[j]:
                todo.append(int(i))
                fallback[i] = fallback_reason(st[j])
                continue
            fb = f[j]
            status[i] = GFOStatus.OPTIMAL.value
            value[i] = np.max(np.abs(fb)) if cost is Cost.FINF else np.linalg.norm(W[i] @ fb)
            fout[i] = fb
            solver[i] = BATCHED
        solver[idx[skip]] = BATCHED
    for i in todo:
        S = None if S_list is None else S_list[i]
        r = optimize_forces_arrays(E_list[i], types, mu, mu_t, rank_G, cost, f0[i], f_min,
                                   f_max, J, S, cache or SolverCache())  # fmt: skip
        status[i] = r.status.value
        if r.status.has_solution:
            value[i] = r.value
            fout[i] = r.f
        solver[i] = CLARABEL
        iters[i] = r.iterations
    return BatchGFO(status, value, fout, solver, iters, fallback)
