"""Force closure and force optimisation for a batch of internal-force bases.

:func:`solve_closure_batch` and :func:`solve_gfo_batch` take a sequence of
:class:`~synergrasp.forces.problem.ForceProblem` (one per instance, each with its own cones,
``mu``, ``E_s``, ``f0``, ``rank_G``, limits, ``J`` and ``S``: e.g. one per object offset of a
sweep) or the :class:`~.instances.SharedInstances` that :func:`batched_force_closure` and
:func:`batched_gfo` build from a list of ``E_s`` sharing one grasp (:mod:`.instances`). They
return what :func:`synergrasp.forces.closure.force_closure_arrays` and
:func:`synergrasp.forces.optimize.optimize_forces_arrays` return instance by instance — the same
statuses (their status rules are applied unchanged), margins and optima — but solved with the
compiled interior-point method of :mod:`.ipm`, one batch per program *layout* (contact types,
``e_s``; for the GFO also the cost's rows, the ``f_max`` bound and the number of limited
coordinates), whatever else differs. An instance counts as solved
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
  The GFO is solved first without its ``f_max`` and torque-limit rows and certified against
  them (an exact relaxation, :func:`.gfo_pass.gfo_pass`); the rest is solved again with the rows.
  An instance whose phase-one program (:func:`.certificates.infeasible_gfo`) certifies that no
  force meets the cones and ``f_min`` is infeasible, by the same rule; it is solved before the
  GFO where the closure is NOT_FORCE_CLOSURE (with an external load ``f0 != 0`` most of those
  GFOs are infeasible, which the interior-point method cannot detect) and after it where the
  GFO is not certified.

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

from ...model._threads import blas_single_thread
from ..closure import MARGIN_TOL, solve_closure
from ..conic import SolverCache
from ..gfo_program import Cost
from ..optimize import solve_gfo
from ..problem import ForceProblem
from ..status import Status
from .certificates import (
    A_NORM_MIN,
    BRACKET_TOL,
    DECISION_BAND,
    dual_bound,
    exceeds_f_max,
    in_cone,
    infeasible_gfo,
    margin_of,
)
from .gfo_pass import gfo_pass, rows_of
from .instances import Instances, shared_instances
from .ipm import (
    CONVERGED,
    STATUS_NAMES,
    solve_cone_batch,
)
from .programs import margin_stack

#: Values of ``solver``: decided without a solve, by the batch, by the Clarabel path.
NONE, BATCHED, CLARABEL = "none", "batched", "clarabel"
#: Iterative-refinement steps of the margin programs' Newton solves (``refine`` of
#: :func:`.ipm.solve_cone_batch`). Zero: the margin program is a small well-scaled SOCP whose
#: iterate the certificates (the bracket ``t_up - t_lo <= BRACKET_TOL``) accept or send to the
#: Clarabel path whatever the method did, and without refinement they accept the same instances:
#: on the 32,767 subsets of each example grasp the statuses are identical, the fallbacks the same
#: (power grasp: 1 of 32,767) and the margins within 1e-13, for 10-45% less time in the method
#: (power grasp 1.03 -> 0.94 s of CPU, one thread). The GFO keeps the method's default (one
#: step): without it 120 more of the power grasp's GFOs went to Clarabel.
MARGIN_REFINE = 0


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
    without a solution); ``solver`` (B,) str; ``iterations`` (B,) (of both solves where the
    relaxed program, :func:`.gfo_pass.gfo_pass`, was solved again with its limit rows); ``fallback``
    (B,) why the Clarabel path solved the instance (None where it did not).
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
    return solve_closure_batch(shared_instances(E_list, types, mu, mu_t, rank_G), cache)


def solve_closure_batch(
    problems: Sequence[ForceProblem] | Instances, cache: SolverCache | None = None
) -> BatchClosure:
    """Force closure of every problem (any cones, ``rank_G``; see the module docstring):
    instances whose margin programs share a layout (contact types and ``e_s``) are solved in
    one batch, each with its own ``E_s`` and cone scale (``mu``, ``mu_t``).

    BLAS is held at one thread meanwhile (the stacked products are many small matrices, which
    BLAS threads only contend for; ``blas_single_thread``)."""
    with blas_single_thread():
        return _solve_closure_batch(problems, cache)


def _shared(inst: Instances, idx: np.ndarray, dups: list):
    """The instances of ``idx`` to solve: each is solved once for all that pose its programs
    (:meth:`.instances.Instances.duplicates`); ``dups`` gets ``(members, representatives)``
    (global numbers) whose results are copied at the end."""
    rep = inst.duplicates(idx)
    if rep is None:
        return idx
    own = rep == np.arange(rep.size)
    dups.append((idx[~own], idx[rep[~own]]))
    return idx[own]


def _copy(dups: list, *arrays) -> None:
    """Every member's results from its representative's (after the Clarabel path ran)."""
    for members, reps in dups:
        for a in arrays:
            a[members] = a[reps]


def _solve_closure_batch(problems, cache) -> BatchClosure:
    inst = problems if isinstance(problems, Instances) else Instances(problems)
    B = len(inst)
    status = np.full(B, Status.NOT_FORCE_CLOSURE.value, dtype=object)
    margin = np.full(B, np.nan)
    t_lo = np.full(B, np.nan)
    t_up = np.full(B, np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo, dups = [], []
    for idx in inst.layouts(gfo=False).values():
        idx = _shared(inst, idx, dups)
        cones, scale = inst.cones(idx)
        E = inst.E(idx)
        prog, y_p, N, a_norm = margin_stack(cones, E, scale)
        x, _, z, st, it = solve_cone_batch(
            prog.G, prog.h, prog.c, prog.l, prog.q, refine=MARGIN_REFINE
        )
        iters[idx] = it
        y = y_p + np.einsum("bij,bj->bi", N, x[:, :-1])
        f = np.einsum("bce,be->bc", E, y)
        lo = margin_of(cones, f, scale)
        up = -dual_bound(prog, z, 1.0 + np.linalg.norm(f, axis=1) + np.abs(x[:, -1]))
        ok = (a_norm > A_NORM_MIN) & in_cone(z, prog.l, prog.q) & (up - lo <= BRACKET_TOL)
        fc = ok & (lo > MARGIN_TOL + DECISION_BAND)
        nfc = ok & (up < MARGIN_TOL - DECISION_BAND)
        done = fc | nfc
        d = idx[done]
        status[d] = np.where(fc[done], Status.FORCE_CLOSURE.value, Status.NOT_FORCE_CLOSURE.value)
        margin[d] = t_lo[d] = lo[done]
        t_up[d] = up[done]
        solver[d] = BATCHED
        for j in np.nonzero(~done)[0]:
            todo.append(int(idx[j]))
            fallback[idx[j]] = fallback_reason(st[j])
    for i in todo:
        r = solve_closure(inst.problem(i), cache or SolverCache())
        status[i] = r.status.value
        margin[i] = np.nan if r.margin is None else r.margin
        solver[i] = CLARABEL
        iters[i] = r.iterations
    _copy(dups, status, margin, t_lo, t_up, solver, iters, fallback)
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
    inst = shared_instances(
        E_list, types, mu, mu_t, rank_G, f0, f_min, f_max, J, S_list, tau_max, cost
    )
    return solve_gfo_batch(inst, cost, closure, cache)


#: Solve the GFO first without its ``f_max`` and torque-limit rows (exact; see :func:`.gfo_pass.gfo_pass`).
RELAX_LIMITS = True
#: Certify infeasible GFOs by the phase-one program (:func:`.certificates.infeasible_gfo`): before
#: the solve where the closure is NOT_FORCE_CLOSURE, after it where the solve is not certified.
CERTIFY_INFEASIBLE = True


def solve_gfo_batch(
    problems: Sequence[ForceProblem] | Instances,
    cost: Cost | str = Cost.F2,
    closure: BatchClosure | None = None,
    cache: SolverCache | None = None,
) -> BatchGFO:
    """Grasping force optimisation (34) of every problem; see :func:`batched_gfo` and the
    module docstring. Instances whose programs share a layout (contact types, ``e_s``, the
    cost's rows, ``f_max`` bound or not, number of limited coordinates) are solved in one
    batch, each with its own ``E_s``, ``f0``, cone scale, limits, ``J`` and ``S``; BLAS at one
    thread as in :func:`solve_closure_batch`."""
    with blas_single_thread():
        return _solve_gfo_batch(problems, Cost.parse(cost), closure, cache)


def _solve_gfo_batch(problems, cost: Cost, closure, cache) -> BatchGFO:
    inst = problems if isinstance(problems, Instances) else Instances(problems, cost)
    B, c = len(inst), inst.c
    status = np.full(B, Status.NOT_FORCE_CLOSURE.value, dtype=object)
    value = np.full(B, np.nan)
    fout = np.full((B, c), np.nan)
    solver = np.full(B, NONE, dtype=object)
    iters = np.zeros(B, dtype=np.int32)
    fallback = np.full(B, None, dtype=object)
    todo: list[int] = []
    dups: list = []
    for idx in inst.layouts(gfo=True).values():
        idx = _shared(inst, idx, dups)
        cones, scale = inst.cones(idx)
        f_min, f_max = inst.limits(idx)
        f0 = inst.f0(idx)
        skip = np.zeros(idx.size, dtype=bool)
        if closure is not None:
            zero_f0 = ~np.any(f0 != 0.0, axis=1)
            skip = (f_min > 0.0) & zero_f0 & (closure.t_up[idx] < -DECISION_BAND)
        keep = ~skip
        idx_s = idx[keep]
        solver[idx[skip]] = BATCHED
        if idx_s.size == 0:
            continue
        E = inst.E(idx_s)
        F0 = np.ascontiguousarray(f0[keep])
        sc = None if scale is None else scale[keep]
        lo, hi = f_min[keep], f_max[keep]
        if closure is not None and CERTIFY_INFEASIBLE:
            # not force-closure: most such GFOs are infeasible; a certified phase-one program
            # decides them (NOT_FORCE_CLOSURE, optimize's rule) instead of a solve to the
            # iteration limit and the Clarabel path
            j = np.nonzero(closure.status[idx_s] == Status.NOT_FORCE_CLOSURE.value)[0]
            out = np.zeros(idx_s.size, dtype=bool)
            if j.size:
                out[j] = infeasible_gfo(cones, E[j], F0[j], lo[j], None if sc is None else sc[j])
            if np.any(out):
                solver[idx_s[out]] = BATCHED  # status: NOT_FORCE_CLOSURE already
                inn = ~out
                idx_s, E, F0, lo, hi = idx_s[inn], E[inn], F0[inn], lo[inn], hi[inn]
                sc = None if sc is None else sc[inn]
                if idx_s.size == 0:
                    continue
        # the closure-NFC instances left here were tested above: the test after the solve
        # would give the same answer on the same data
        tested = (
            closure.status[idx_s] == Status.NOT_FORCE_CLOSURE.value
            if closure is not None and CERTIFY_INFEASIBLE
            else np.zeros(idx_s.size, dtype=bool)
        )
        WE, Wf0 = inst.weighted(idx_s, E, F0)
        tau = inst.tau(idx_s, E, F0)
        # optimize's rule, per instance (ForceProblem.infeasible_means_not_closure)
        unloaded = (lo > 0.0) & ~np.any(F0 != 0.0, axis=1) & ~np.isfinite(hi) & (tau is None)
        data = (cones, E, F0, lo, hi, WE, Wf0, tau, sc)
        relax = RELAX_LIMITS and (tau is not None or bool(np.all(np.isfinite(hi))))
        x, st, it, f, ok, infeasible = gfo_pass(cost, data, relax)
        infeasible &= ~ok  # the Farkas ray decides; the programs below only what it left open
        if np.all(np.isfinite(hi)) and closure is not None and np.any(~ok & ~infeasible):
            j = np.nonzero(~ok & ~infeasible)[0]
            infeasible[j] = exceeds_f_max(
                cones, E[j], F0[j], lo[j], hi[j], None if sc is None else sc[j]
            )
        if closure is not None and CERTIFY_INFEASIBLE and np.any(~ok & ~infeasible & ~tested):
            j = np.nonzero(~ok & ~infeasible & ~tested)[0]
            infeasible[j] = infeasible_gfo(cones, E[j], F0[j], lo[j], None if sc is None else sc[j])
        # re-solve with the limit rows where the relaxation failed and f_max is not out of reach
        # (a certified-infeasible instance has no feasible force the full program could return)
        if relax and np.any(~ok & ~infeasible):
            j = np.nonzero(~ok & ~infeasible)[0]
            sub = (cones, *(None if a is None else rows_of(a, j) for a in data[1:]))
            x[j], st[j], it_j, f[j], ok[j], infeasible[j] = gfo_pass(cost, sub, False)
            infeasible[j] &= ~ok[j]
            it[j] += it_j
        iters[idx_s] = it
        for j, i in enumerate(idx_s):
            if infeasible[j] and unloaded[j]:
                status[i] = Status.NOT_FORCE_CLOSURE.value  # optimize's rule: no load, no limits
                solver[i] = BATCHED
                continue
            if infeasible[j] and closure is not None and closure.status[i] in _DECIDED:
                # optimize's rule: an infeasible GFO is NOT_FORCE_CLOSURE if the closure says so
                nfc = closure.status[i] == Status.NOT_FORCE_CLOSURE.value
                status[i] = (Status.NOT_FORCE_CLOSURE if nfc else Status.INFEASIBLE).value
                solver[i] = BATCHED
                continue
            if not ok[j]:
                todo.append(int(i))
                fallback[i] = fallback_reason(st[j])
        good = ok & ~infeasible
        g_idx = idx_s[good]
        status[g_idx] = Status.OPTIMAL.value
        fout[g_idx, : f.shape[1]] = f[good]
        value[g_idx] = inst.values(g_idx, f[good])
        solver[g_idx] = BATCHED
    for i in todo:
        r = solve_gfo(inst.problem(i), cost, cache or SolverCache())
        status[i] = r.status.value
        if r.status.has_solution:
            value[i] = r.value
            fout[i, : r.f.size] = r.f  # pyright: ignore[reportOptionalMemberAccess]  # has_solution: f set
        solver[i] = CLARABEL
        iters[i] = r.iterations
    _copy(dups, status, value, fout, solver, iters, fallback)
    return BatchGFO(status, value, fout, solver, iters, fallback)
