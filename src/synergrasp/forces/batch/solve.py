"""Force closure and force optimisation for a batch of internal-force bases.

:func:`solve_closure_batch` and :func:`solve_gfo_batch` take a sequence of
:class:`~synergrasp.forces.problem.ForceProblem` (one per instance, all with the same cones,
``rank_G``, limits and ``J``; their own ``E_s``, ``f0`` and ``S``); :func:`batched_force_closure`
and :func:`batched_gfo` build those problems from a list of ``E_s`` (one per instance). They return what :func:`synergrasp.forces.closure.force_closure_arrays`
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
- GFO: the returned force meets every cone, ``f_n >= f_min``, ``f_max`` and the torque limits
  ``|J^T f| <= tau_max`` to ``FEAS_TOL``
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
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from ...checks import check_array
from ...errors import InputError
from ..closure import MARGIN_TOL, solve_closure
from ..cones import contact_cones
from ..conic import SolverCache
from ..gfo_program import Cost, weight_of
from ..optimize import solve_gfo
from ..problem import ForceProblem
from ..status import Status
from .certificates import (
    BRACKET_TOL,
    DECISION_BAND,
    FEAS_TOL,
    GAP_TOL,
    dual_bound,
    exceeds_f_max,
    in_cone,
    margin_of,
)
from .ipm import CONVERGED, STATUS_NAMES, solve_cone_batch
from .programs import gfo_stack, margin_stack

#: Values of ``solver``: decided without a solve, by the batch, by the Clarabel path.
NONE, BATCHED, CLARABEL = "none", "batched", "clarabel"


@dataclass(frozen=True, eq=False)
class BatchClosure:
    """Force closure of ``B`` instances.

    ``status`` (B,) of :class:`~synergrasp.forces.status.Status` values (str); ``margin`` (B,) ``t*`` (fraction of the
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

    ``status`` (B,) of :class:`~synergrasp.forces.status.Status` values (str); ``value`` (B,) ``Psi`` at the optimum (N or N·m;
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


def _problems(
    E_list,
    types,
    mu,
    mu_t,
    rank_G,
    f0=None,
    f_min=0.1,
    f_max=math.inf,
    J=None,
    S_list=None,
    tau_max=None,
) -> list[ForceProblem]:
    """One validated template problem, then one problem per ``E_s`` (shapes checked) sharing
    its cones, ``rank_G``, limits and ``J``; ``f0`` (c,) or (B, c), ``S_list`` one (n, s) each."""
    c = contact_cones(types, mu, mu_t).c
    B = len(E_list)
    F0 = None if f0 is None else check_array(np.broadcast_to(np.asarray(f0, float), (B, c)), "f0")
    t = ForceProblem.from_arrays(
        np.zeros((c, 0)),
        types,
        mu,
        mu_t,
        rank_G,
        None if F0 is None or B == 0 else F0[0],
        f_min,
        f_max,
        J,
        None,
        tau_max,
    )
    n = None if t.J is None else t.J.shape[1]
    out = []
    for i, E in enumerate(E_list):
        E = np.asarray(E, dtype=float)
        if E.ndim != 2 or E.shape[0] != c:
            raise InputError(f"E_list[{i}]: expected shape ({c}, any), got {E.shape}")
        S = None
        if S_list is not None:
            S = np.asarray(S_list[i], dtype=float)
            if S.ndim != 2 or (n is not None and S.shape[0] != n):
                raise InputError(f"S_list[{i}]: expected shape ({n}, any), got {S.shape}")
        out.append(replace(t, E_s=E, S=S, f0=t.f0 if F0 is None else F0[i]))
    return out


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
    return solve_closure_batch(_problems(E_list, types, mu, mu_t, rank_G), cache)


def solve_closure_batch(
    problems: Sequence[ForceProblem], cache: SolverCache | None = None
) -> BatchClosure:
    """Force closure of every problem (same cones and ``rank_G``; see the module docstring)."""
    B = len(problems)
    status = np.full(B, Status.NOT_FORCE_CLOSURE.value, dtype=object)
    margin = np.full(B, np.nan)
    t_lo = np.full(B, np.nan)
    t_up = np.full(B, np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo = []
    e_s = np.array([p.e for p in problems], dtype=int)
    for _, idx in _groups(e_s):
        if problems[int(idx[0])].structural_reason() is not None:
            continue
        cones = problems[int(idx[0])].cones
        E = np.stack([problems[int(i)].E_s for i in idx])
        prog, y_p, N, a_norm = margin_stack(cones, E)
        x, _, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
        iters[idx] = it
        y = y_p + np.einsum("bij,bj->bi", N, x[:, :-1])
        f = np.einsum("bce,be->bc", E, y)
        lo = margin_of(cones, f)
        up = -dual_bound(prog, z, 1.0 + np.linalg.norm(f, axis=1) + np.abs(x[:, -1]))
        ok = (a_norm > 1e-6) & in_cone(z, prog.l, prog.q) & (up - lo <= BRACKET_TOL)
        fc = ok & (lo > MARGIN_TOL + DECISION_BAND)
        nfc = ok & (up < MARGIN_TOL - DECISION_BAND)
        for j, i in enumerate(idx):
            if fc[j] or nfc[j]:
                status[i] = (Status.FORCE_CLOSURE if fc[j] else Status.NOT_FORCE_CLOSURE).value
                margin[i] = lo[j]
                t_lo[i], t_up[i] = lo[j], up[j]
                solver[i] = BATCHED
            else:
                todo.append(i)
                fallback[i] = fallback_reason(st[j])
    for i in todo:
        r = solve_closure(problems[i], cache or SolverCache())
        status[i] = r.status.value
        margin[i] = np.nan if r.margin is None else r.margin
        solver[i] = CLARABEL
        iters[i] = r.iterations
    return BatchClosure(status, margin, t_lo, t_up, solver, iters, fallback)


_DECIDED = (Status.FORCE_CLOSURE.value, Status.NOT_FORCE_CLOSURE.value)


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
    tau_max=None,
) -> BatchGFO:
    """Grasping force optimisation (34) of every ``E_s`` in ``E_list``.

    Parameters as :func:`synergrasp.forces.optimize.optimize_forces_arrays`, with ``f0`` (c,) or
    (B, c) N (zero if omitted), ``S_list`` one synergy matrix (n, s) per instance (for eta2)
    and ``closure`` the :class:`BatchClosure` of the same instances (its certificates let
    infeasible instances skip the solve when ``f0 = 0`` and ``f_min > 0``).
    """
    cost = Cost.parse(cost)
    problems = _problems(E_list, types, mu, mu_t, rank_G, f0, f_min, f_max, J, S_list, tau_max)
    return solve_gfo_batch(problems, cost, closure, cache)


def _weights(problems, cost: Cost):
    """``W`` and ``W / ||W||_2`` per problem (computed once when all share ``S``)."""
    B = len(problems)
    W: list = [None] * B
    W_unit: list = [None] * B
    if cost is Cost.FINF or not B:
        return W, W_unit
    shared = cost is not Cost.ETA2 or all(p.S is problems[0].S for p in problems)
    for i, p in enumerate(problems):
        if i == 0 or not shared:
            Wi = weight_of(cost, p.J, p.S)
            Wi = np.eye(p.c) if Wi is None else Wi  # f2: W = I
            Wu = Wi / (np.linalg.norm(Wi, 2) or 1.0)
        W[i], W_unit[i] = Wi, Wu
    return W, W_unit


def _violation(p: ForceProblem, f: np.ndarray, JtE_f: np.ndarray | None) -> np.ndarray:
    """Largest violation (B,) N (or N·m) of the cones, f_min, f_max and torque limits."""
    cones = p.cones
    viol = np.maximum(
        np.max(cones.cone_residuals(f), axis=1), p.f_min - np.min(f[:, cones.normal], axis=1)
    )
    if p.has_f_max:
        viol = np.maximum(viol, np.max(cones.force_norms(f), axis=1) - p.f_max)
    if JtE_f is not None:
        lim = cast(np.ndarray, p.tau_max)[list(p.tau_rows)]  # JtE_f only with tau_max
        viol = np.maximum(viol, np.max(np.abs(JtE_f) - lim, axis=1))
    return viol


def solve_gfo_batch(
    problems: Sequence[ForceProblem],
    cost: Cost | str = Cost.F2,
    closure: BatchClosure | None = None,
    cache: SolverCache | None = None,
) -> BatchGFO:
    """Grasping force optimisation (34) of every problem (same cones, ``rank_G``, limits and
    ``J``; own ``E_s``, ``f0``, ``S``); see :func:`batched_gfo` and the module docstring."""
    cost = Cost.parse(cost)
    B = len(problems)
    c = problems[0].c if B else 0
    status = np.full(B, Status.NOT_FORCE_CLOSURE.value, dtype=object)
    value = np.full(B, np.nan)
    fout = np.full((B, c), np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo: list[int] = []
    W, W_unit = _weights(problems, cost)
    e_s = np.array([p.e for p in problems], dtype=int)
    r_rows = np.array([0 if W[i] is None else W[i].shape[0] for i in range(B)])
    f0 = np.array([p.f0 for p in problems]).reshape(B, c)
    for (e, _), idx in _groups(e_s, np.stack([e_s, r_rows], axis=1)):
        p = problems[idx[0]]
        if p.structural_reason() is not None:
            continue
        skip = np.zeros(idx.size, dtype=bool)
        if closure is not None and p.f_min > 0.0:
            zero_f0 = ~np.any(f0[idx] != 0.0, axis=1)
            skip = zero_f0 & (closure.t_up[idx] < -DECISION_BAND)
        idx_s = idx[~skip]
        if idx_s.size == 0:
            continue
        E = np.stack([problems[i].E_s for i in idx_s])
        F0 = np.ascontiguousarray(f0[idx_s])
        if cost is Cost.FINF:
            WE = Wf0 = None
        else:
            WE = np.stack([W_unit[i] @ Eb for i, Eb in zip(idx_s, E, strict=True)])
            Wf0 = np.stack([W_unit[i] @ fb for i, fb in zip(idx_s, F0, strict=True)])
        tau = None
        if p.tau_rows:
            Jt = p.J[:, list(p.tau_rows)].T
            tau = (np.einsum("tc,bce->bte", Jt, E), F0 @ Jt.T, p.tau_max[list(p.tau_rows)])
        prog = gfo_stack(p.cones, E, F0, p.f_min, p.f_max, WE, Wf0, tau=tau)
        x, _, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
        iters[idx_s] = it
        f = F0 + np.einsum("bce,be->bc", E, x[:, :e])
        scale = np.maximum(1.0, np.max(np.abs(f), axis=1))
        tau_f = None if tau is None else tau[1] + np.einsum("bte,be->bt", tau[0], x[:, :e])
        viol = _violation(p, f, tau_f)
        if cost is Cost.FINF:
            upper = np.max(np.abs(f), axis=1)
        else:
            Wf = Wf0 + np.einsum("bre,be->br", cast(np.ndarray, WE), x[:, :e])  # not finf
            upper = np.linalg.norm(Wf, axis=1)
        lower = dual_bound(prog, z, 1.0 + np.linalg.norm(x, axis=1))
        ok = (viol <= FEAS_TOL * scale) & in_cone(z, prog.l, prog.q)
        ok &= upper - lower <= GAP_TOL * np.maximum(1.0, upper)
        infeasible = np.zeros(idx_s.size, dtype=bool)
        if p.has_f_max and closure is not None and not np.all(ok):
            j_try = np.nonzero(~ok)[0]
            infeasible[j_try] = exceeds_f_max(p.cones, E[j_try], F0[j_try], p.f_min, p.f_max)
        for j, i in enumerate(idx_s):
            if infeasible[j] and closure is not None and closure.status[i] in _DECIDED:
                # optimize's rule: an infeasible GFO is NOT_FORCE_CLOSURE if the closure says so
                nfc = closure.status[i] == Status.NOT_FORCE_CLOSURE.value
                status[i] = (Status.NOT_FORCE_CLOSURE if nfc else Status.INFEASIBLE).value
                solver[i] = BATCHED
                continue
            if not ok[j]:
                todo.append(int(i))
                fallback[i] = fallback_reason(st[j])
                continue
            fb = f[j]
            status[i] = Status.OPTIMAL.value
            value[i] = np.max(np.abs(fb)) if cost is Cost.FINF else np.linalg.norm(W[i] @ fb)
            fout[i] = fb
            solver[i] = BATCHED
        solver[idx[skip]] = BATCHED
    for i in todo:
        r = solve_gfo(problems[i], cost, cache or SolverCache())
        status[i] = r.status.value
        if r.status.has_solution:
            value[i] = r.value
            fout[i] = r.f
        solver[i] = CLARABEL
        iters[i] = r.iterations
    return BatchGFO(status, value, fout, solver, iters, fallback)
