"""One force optimisation (34) on the compiled interior-point method, certified, Clarabel behind.

The fast path of :func:`synergrasp.forces.optimize.solve_gfo` (``method="fast"``): the GFO of one
:class:`~synergrasp.forces.problem.ForceProblem` is written as the cone program of
:mod:`.programs` (``min t`` over ``x = (y, t)``, ``G x + s = h``, orthant rows first, then the
second-order cones) and solved by :func:`~synergrasp.forces.batch.ipm.solve_cone_batch` on a
batch of one. It is accepted only when the batch's certificates (:mod:`.certificates`) decide it:
the returned force meets every cone, ``f_n >= f_min``, ``f_max`` and the torque limits to
``FEAS_TOL`` (relative to ``max(1, max|f|)``), the dual iterate lies in the dual cone, and the
cost exceeds the dual bound by at most ``GAP_TOL * max(1, cost)``. A program the method stops
as INFEASIBLE is accepted as infeasible only when its Farkas ray proves an infeasibility radius
of at least :data:`INFEASIBLE_RADIUS` (:class:`InfeasibleProgram`; the status then comes from
the closure test, as on the Clarabel path). Everything else (not certified, an interior-point
failure) is solved by the Clarabel path itself, :func:`~synergrasp.forces.optimize.solve_gfo`,
whose result is returned with ``fallback`` saying why.

The compiled routine is called directly (:func:`_solve_alone`), stopped at :data:`TOL` without
iterative refinement (:data:`REFINE`), and the residuals of the certificates are read off the
slack ``s = h - G x`` of the program, whose rows are those residuals (see below), by one call of
the compiled ``_certify.gfo_certificates`` (:func:`.single_certify.certificates`; its
same in numpy, its reference and its fallback without a C compiler). A program whose rows are
all fixed by the pattern (f2 and finf without torque limits) is assembled, solved and certified
in one compiled call instead (:data:`FUSED`, ``_ipm.solve_single``: the same numbers, but for
an early Farkas ray that stops an infeasible program sooner), and the
reduced f2 program with ``f_max`` cones is solved on its distinct rows (:data:`STRUCTURED_ROWS`). A GFO with ``f0 = 0`` and
``f_min > 0`` that the certificates do not decide goes to the closure test of
:mod:`.single_closure` before Clarabel (:data:`CLOSURE_FIRST`).

Row layout. Every row of the program is affine in ``f = f0 + E_s y`` and ``t``::

    s = M f + s_const + col t,   i.e.   G = -[M E_s, col],   h = M f0 + s_const

with ``M`` (m, c) and ``col`` (m,) fixed per pattern (cost, contact types, ``mu``, ``mu_t``,
``e_s``, ``f_max`` bound or not, limited coordinates; :func:`single_plan`, cached), the torque
rows ``∓J^T`` and the cost rows ``W`` the data of each problem. Rows: the frictionless cone
vectors, ``f_n - f_min`` (k), for finf ``t ∓ f_j`` (2c), the torque rows ``tau_max ∓ J^T f``
(2t) — the orthant — then the friction SOCs ``u_i = T_i f``, the ``f_max`` SOCs
``(f_max, f_t1, f_t2, f_n)`` and, for the 2-norm costs, the epigraph SOC ``(t, W_u f)`` (not
reduced by a QR of ``W E_s`` as the batch does: one product builds the whole program, and the
program is the same). ``W_u = W / ||W||_F`` (``I`` for f2): the scaling of Clarabel's QP, so
that Clarabel's duals are ``||W_u f*||`` times these (the epigraph's gradient is
``W_u^T W_u f / ||W_u f||``, the QP's ``W_u^T W_u f``; 1 for finf) and are reported in
Clarabel's layout and scale (:class:`~synergrasp.forces.optimize.ForceOptimum`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from ..cones import ContactCones
from ..gfo_program import _F2, _FINF, Cost, GFOPlan  # Cost.F2, Cost.FINF as constants
from ..problem import ForceProblem
from .certificates import FEAS_TOL
from .ipm import INFEASIBLE, STATUS_NAMES, _ipm, infeasibility_radius
from .ipm import INFEASIBLE_RADIUS as IPM_INFEASIBLE_RADIUS
from .single_certify import ORTHONORMAL_TOL, accept, certificates
from .single_closure import MarginCertificate, margin_certificate, solve_one
from .single_closure import decides as closure_decides
from .single_program import SinglePlan, _assemble, single_plan

#: Iteration limit of a single solve. The certified optima of all 32,767 synergy subsets of the
#: power grasp took at most 23 iterations; an infeasible program, which the method cannot
#: detect, stops here and goes to Clarabel after half the batch's 60 iterations.
MAX_ITER = 30
#: Stopping tolerance (relative residuals and gap) of a single solve **(choice)**: ten times the
#: batch's 1e-9, without iterative refinement (:data:`REFINE`). Acceptance is decided by the
#: certificates (:data:`~.certificates.FEAS_TOL`, :data:`~.certificates.GAP_TOL`, 1e-7), not
#: by the stopping rule, so this only trades iterations against answers handed to Clarabel.
#: Measured on the power grasp (10 object positions): about one iteration fewer and the Newton
#: solves ~30% cheaper (f_max = 30 N: 147 -> 93 us per solve; none lost to the fallback); on
#: every 16th of its 32,767 synergy subsets 453 of 2,048 decided by the fast path (454 at
#: 1e-9 with refinement, 425 at 1e-9 without), optima 3.5e-9 from Clarabel's; on the seeded
#: random grasps of tests/test_fast_path.py the same 168 of 240 decided, statuses Clarabel's.
TOL = 1e-8
#: Iterative-refinement steps per Newton solve of a single solve (the batch uses 1).
REFINE = 0


def _solve_alone(G, h, cvec, l, q):
    """:func:`.single_closure.solve_one` with the single solve's settings (:data:`TOL`,
    :data:`MAX_ITER`, :data:`REFINE`): ``(x, z, status (1,), iterations (1,))``."""
    return solve_one(G, h, cvec, l, q, TOL, MAX_ITER, REFINE)


def _attempt_apart(plan: SinglePlan, problem: ForceProblem, W_u):
    """``(x, z, status, iterations, f, out, radius)`` of :func:`_attempt` by three calls:
    the program assembled in numpy, solved (:func:`_solve_alone` or :func:`_solve_rows`) and
    certified (:func:`.single_certify.certificates`)."""
    G, h, q, heads, tails, owner = _assemble(plan, problem, W_u)
    if STRUCTURED_ROWS and plan.rows is not None and _SOLVE_ROWS:
        E = problem.E_s
        x, z, st, it = _solve_rows(
            plan, E if E.flags.c_contiguous else np.ascontiguousarray(E), h, q
        )
    else:
        x, z, st, it = _solve_alone(G, h, plan.cvec, plan.l, q)
    radius = 0.0
    if int(st[0]) == INFEASIBLE:
        radius = float(infeasibility_radius(G[None], h[None], z[None], plan.l, q)[0])
    f, out = certificates(plan, G, h, x, z, problem.E_s, problem.f0, q, heads, tails, owner)
    return x, z, st, it, f, out, radius


#: Assemble, solve and certify a fixed-row program (f2 and finf without torque limits, the
#: f_max relaxation's among them) in one compiled call, ``_ipm.solve_single`` **(choice:
#: True)**: the same program, method and certificates as :func:`_attempt_apart`'s three calls
#: (tests/test_ipm_rows.py, with the early ray test off), without ``G`` and ``h`` in numpy and
#: two calls' argument parsing and output arrays; its early Farkas ray test (``_farkas_ray.h``)
#: stops infeasible programs sooner, feasible ones bit for bit the same
#: (tests/test_farkas_ray.py). Measured on the power grasp: see docs/performance.md.
FUSED = True
#: Whether the compiled ``solve_single`` is there (see :data:`_SOLVE_ROWS`) and takes the
#: structured rows, returns the infeasibility radius and takes ``M_lim`` by its nonzeros
#: (``SOLVE_SINGLE_VERSION`` 4: a build older than that is not called; its programs are solved
#: by :func:`_attempt_apart`).
_SOLVE_SINGLE = (
    getattr(_ipm, "solve_single", None) is not None
    and getattr(_ipm, "SOLVE_SINGLE_VERSION", 1) >= 4
)
#: Solve the reduced f2 program without ``f_max`` cones on its structured rows in the fused
#: call where the plan has them (:data:`.single_program.FUSED_ROWS_FROM` contacts and more)
#: **(choice: True)**: the same method, the normal matrix per contact; its iterates agree with
#: the dense form's to rounding (tests/test_fused_rows.py); 1.32x per iteration at c = 20
#: (``benchmarks/solve_profile.py``, docs/performance.md).
FUSED_ROWS = True


def _solve_single(plan: SinglePlan, problem: ForceProblem):
    """``(x, z, f, out, (status,), (iterations,), largest ||f_i||, radius)`` of ``plan``'s
    program (``G_fixed`` set) for ``problem`` by the compiled ``solve_single`` (on
    ``plan.fused_rows`` where set and :data:`FUSED_ROWS`); ``radius`` the infeasibility radius
    the dual iterate proves (:func:`.ipm.infeasibility_radius`, computed in the same call)
    where the status is INFEASIBLE, else 0."""
    E = problem.E_s
    if not E.flags.c_contiguous:
        E = np.ascontiguousarray(E)
    (m, nx, m0), c = plan.dims, E.shape[0]
    ptr, idx, val = plan.lim_csr  # pyright: ignore[reportGeneralTypeIssues]  # set with M
    x, z, f, out = np.zeros(nx), np.zeros(m), np.empty(c), np.empty(11)
    f_max = problem.f_max if plan.fmax_rows.size else 0.0
    f0, tail = problem.f0, plan.zero_tail
    if m > m0 and np.count_nonzero(f0):  # the reduced epigraph's (rho, E^T f0), as _assemble
        tail = np.zeros(m - m0)
        p = E.T @ f0
        tail[1:] = p
        d = f0 - E @ p
        tail[0] = math.sqrt(float(d @ d))
    st, it, fnorm, radius = _ipm.solve_single(  # pyright: ignore[reportOptionalMemberAccess]
        E, f0,
        ptr, idx, val, plan.G_fixed,  # pyright: ignore[reportArgumentType]  # with M
        plan.cvec, plan.q, plan.spec, x, z, f, out,
        tail,  # pyright: ignore[reportArgumentType]  # with M
        m, nx, plan.l, m0, c, problem.f_min, f_max, TOL, MAX_ITER, REFINE,
        plan.f_owner,  # pyright: ignore[reportArgumentType]  # set by single_plan
        *(plan.fused_rows if FUSED_ROWS and plan.fused_rows is not None else ()),
    )  # fmt: skip
    return x, z, f, out, (st,), (it,), fnorm, radius


#: Solve a program whose rows are multiples of rows of ``E_s`` or unit vectors
#: (:attr:`.single_program.SinglePlan.rows`: the reduced f2 programs) by the compiled
#: ``solve_rows``, which forms the normal matrix per contact from ``E_s``'s rows instead of over
#: all rows **(choice: True)**. The same method; its iterates agree with the dense
#: ``solve_batch``'s to rounding (tests/test_ipm_rows.py). Measured on the power grasp (f_max
#: relaxed, 38 rows, 18 distinct): see docs/performance.md.
STRUCTURED_ROWS = True


#: Whether the compiled ``solve_rows`` is there (not without a C compiler, nor in a build
#: older than it: those solve every program by the dense method or its fallback).
_SOLVE_ROWS = getattr(_ipm, "solve_rows", None) is not None


def _solve_rows(plan: SinglePlan, E, h, q):
    """``_solve_alone`` of the program of ``plan`` (``plan.rows`` set) with ``B = E`` (c, e),
    by the compiled ``solve_rows``."""
    ref, alpha, gstart = cast(tuple, plan.rows)  # set: the caller tested it
    m, nx = ref.size, plan.e + 1
    x, s, z = np.zeros(nx), np.zeros(m), np.zeros(m)
    st, it = np.zeros(1, dtype=np.int8), np.zeros(1, dtype=np.int32)
    _ipm.solve_rows(  # pyright: ignore[reportOptionalMemberAccess]  # checked by the caller
        E, ref, alpha, gstart, h, plan.cvec, q, x, s, z, st, it, m, nx, plan.l, plan.e,
        TOL, TOL, MAX_ITER, REFINE,
    )  # fmt: skip
    return x, z, st, it


@dataclass(frozen=True, eq=False)
class FastSolution:
    """A certified interior-point solution in the terms of the Clarabel path: ``x`` (y, or
    (y, r) for finf), ``z`` in Clarabel's row layout and scale, ``iterations``, ``status``,
    ``diag`` = ``(f, cone_violation, normal_margin, force_excess, tau, dual_f_max)`` of the
    result (``dual_f_max`` None: in ``z``; a relaxed solution's ``z`` has only the rows before
    Clarabel's ``f_max`` rows, its ``f_max`` duals zeros in ``diag``) and
    ``plan`` the pattern's Clarabel plan (:func:`~synergrasp.forces.gfo_program.gfo_plan`: the
    layout of ``z``)."""

    x: np.ndarray
    z: np.ndarray
    iterations: int
    status: str
    diag: tuple
    plan: GFOPlan


def _fast_solution(x, z, iterations: int, status: str, diag: tuple, plan) -> FastSolution:
    """``FastSolution(...)`` with its fields written into the object's dictionary instead of
    six frozen ``object.__setattr__`` calls (the same object; no ``__post_init__``)."""
    out = object.__new__(FastSolution)
    d = out.__dict__
    d["x"], d["z"], d["iterations"], d["status"], d["diag"], d["plan"] = (
        x, z, iterations, status, diag, plan
    )  # fmt: skip
    return out


def _clarabel_duals(plan: SinglePlan, z: np.ndarray, scale: float, m: int) -> np.ndarray:
    """``z`` of ``plan``'s program in Clarabel's layout (``m`` rows; rows Clarabel has and this
    program has not, 0), times ``scale`` (finite, >= 0: the zeros stay +0): copied by slices
    where the rows are a few runs, then scaled in place."""
    out = np.zeros(m)
    if plan.gather is not None:
        for ours, theirs in plan.gather:
            out[theirs] = z[ours]
    else:
        out[plan.theirs] = z[plan.ours]
    if scale != 1.0:
        out *= scale
    return out


#: Run the closure test (:mod:`.single_closure`) before the GFO where it can decide it
#: (``f0 = 0``, ``f_min > 0``) **(choice: False)**; False runs it only after the GFO was not
#: certified, before the Clarabel fallback. Both orders give the same statuses (the test only
#: proves what the Clarabel path would find); the order trades the margin program's cost on
#: every force-closure grasp against a failed GFO run on every grasp that is not. Measured by
#: ``benchmarks/bench_solve_growth.py --closure-orders`` (8 grasps per c, median us, load 7.5;
#: off / after / first): c = 6: 109 / 94 / 170; c = 10: 198 / 198 / 318; c = 15: 390 / 342 /
#: 573; c = 20: 3007 / 1238 / 1051; c = 25: 7124 / 5405 / 4979. First pays the margin program on
#: every force-closure grasp and gains only at c = 20, because most grasps that are not
#: force-closure at c >= 20 have a margin of 0 (to 1e-11: some contact's force can only touch
#: its cone's boundary), which no margin certificate can separate from MARGIN_TOL.
CLOSURE_FIRST = False


def _attempt(plan: SinglePlan, problem: ForceProblem, cost: Cost, W_u):
    """``(x, z, status, iterations, f, out, upper, radius, fnorm)``: ``problem``'s program of
    ``plan`` solved and its certificate quantities (:func:`.single_certify.certificates`);
    ``upper`` the cost of the returned force; ``radius`` the infeasibility radius its dual
    iterate proves (:func:`.ipm.infeasibility_radius`) where the method stopped INFEASIBLE,
    else 0; ``fnorm`` the largest ``||f_i||`` where the compiled call gave it, else None."""
    fnorm = None
    if FUSED and plan.G_fixed is not None and plan.rows is None and _SOLVE_SINGLE:
        x, z, f, out, st, it, fnorm, radius = _solve_single(plan, problem)
    else:
        x, z, st, it, f, out, radius = _attempt_apart(plan, problem, W_u)
    if cost is _FINF:
        upper = float(out[8])
    elif W_u is None:
        upper = float(out[9])
    else:
        Wf = W_u @ f
        upper = math.sqrt(float(Wf @ Wf))
    return x, z, st, it, f, out, upper, radius, fnorm


#: Solve an f2 GFO with ``f_max`` (and no torque limits) first without its ``f_max`` cones, as
#: the batch does (:data:`.solve.RELAX_LIMITS`) **(choice: True)**: exact, since a certified
#: optimum of the relaxation whose forces meet ``f_max`` (to ``FEAS_TOL``) is feasible for the
#: GFO and no worse than its optimum, so it is the GFO's (unique: the cost is strictly convex in
#: ``f``), its ``f_max`` duals 0. Where the relaxed optimum exceeds ``f_max`` or is not
#: certified, the full program is solved. Measured on the power grasp with 30 N (no contact
#: near it): the program has 43 rows instead of 62, the compiled call ~48 instead of ~65 us.
RELAX_F_MAX = True


@functools.lru_cache(maxsize=512)
def _relaxation(cones: ContactCones, e: int):
    """``(plan, full, agg, take)`` of the f2 relaxation of a pattern (cached; keyed without the
    cost, whose enum hashes in Python): the plan of its program
    without the ``f_max`` cones, the plan with them (whose Clarabel layout the duals take),
    ``agg`` (k, c), 1 where a component of ``f`` is a force of contact ``i``
    (``||f_i||² = (agg @ (f * f))_i``, :meth:`~synergrasp.forces.cones.ContactCones.force_norms`
    in one product: 1.3 instead of 4.2 us with the largest), and ``take`` (n,) int64 the row of
    the relaxation's ``z`` of each of Clarabel's first ``n`` rows, where those are exactly the
    rows the relaxation has (its cone and ``f_min`` rows: then its duals in Clarabel's layout
    are ``z[take]``, the ``f_max`` duals zero), else None."""
    plan = single_plan(_F2, cones, e, False, ())
    agg = np.zeros((cones.k, cones.c))
    agg[cones.force_owner, cones.force_rows] = 1.0
    n = plan.theirs.size
    take = None
    if np.array_equal(np.sort(plan.theirs), np.arange(n)):
        take = np.empty(n, dtype=np.int64)
        take[plan.theirs] = plan.ours
    return plan, single_plan(_F2, cones, e, True, ()), agg, take


def _solve_relaxed(problem: ForceProblem, cost: Cost, W_u):
    """The GFO of ``problem`` solved without its ``f_max`` cones (:data:`RELAX_F_MAX`), when
    the certificates accept that optimum and its forces meet ``f_max``; what decides it when
    the method proves the relaxation infeasible (then so is the GFO: :func:`_undecided`); else
    None."""
    plan, full, agg, take = _relaxation(problem.cones, problem.E_s.shape[1])
    if FUSED and _SOLVE_SINGLE and plan.rows is None:  # _attempt's fused branch (fixed rows)
        x, z, f, out, st, it, fnorm, radius = _solve_single(plan, problem)
        upper = float(out[9])  # ||f||: f2
    else:
        x, z, st, it, f, out, upper, radius, fnorm = _attempt(plan, problem, cost, W_u)
    if not accept(plan, cost, out, upper):
        return _undecided(problem, int(it[0]), radius) if radius >= INFEASIBLE_RADIUS else None
    if fnorm is None:
        fnorm = math.sqrt(max((agg @ (f * f)).tolist()))
    excess = fnorm - problem.f_max
    if not excess <= FEAS_TOL * max(1.0, float(out[8])):
        return None
    # the relaxation's rows (cones, f_min) are the first rows of the GFO's Clarabel layout;
    # its f_max rows get 0: z[take] scaled (the same numbers as _clarabel_duals' first rows),
    # the f_max duals zeros
    if take is not None:
        z_out = z[take]
        if upper != 1.0:
            z_out *= upper
        dual_f_max = np.zeros((problem.cones.k, 4))  # GFOPlan.fmax_duals: (k, 4)
    else:
        z_out, dual_f_max = _clarabel_duals(plan, z, upper, full.m_clarabel), None
    st0 = int(st[0])
    status = _RELAXED_TEXT.get(st0) or f"ipm status {st0}, certified, f_max relaxed"
    tau = None if problem.J is None else problem.J.T @ f
    diag = (f, float(out[0]), float(out[1]), excess, tau, dual_f_max)
    return _fast_solution(x[: plan.e], z_out, int(it[0]), status, diag, full.ref)


def solve_fast(
    problem: ForceProblem, cost: Cost, W
) -> tuple[FastSolution | MarginCertificate | InfeasibleProgram | None, str]:
    """Solve the GFO of ``problem`` (structurally possible) on the compiled path.

    ``W`` (r, c) the cost weight (None for f2 / finf). Returns ``(solution, "")`` when the
    certificates decide it (a :class:`~.single_closure.MarginCertificate` when the closure test
    proves the GFO infeasible and the grasp not force-closure, :mod:`.single_closure`; an
    :class:`InfeasibleProgram` when the method's Farkas ray proves the program infeasible),
    else ``(None, why)``.
    """
    if CLOSURE_FIRST and (closure := _closure(problem)) is not None:
        return closure, ""
    # a problem without its model (from arrays) is never the structured method's: tested
    # before the call, whose import statement alone costs about a microsecond
    if (
        STRUCTURED_IPM
        and problem.model is not None
        and (done := _structured_ipm(problem, cost)) is not None
    ):
        return done, ""
    tau_rows = problem.tau_rows
    has_f_max = problem.has_f_max
    if RELAX_F_MAX and cost is _F2 and has_f_max and not tau_rows:
        relaxed = _solve_relaxed(problem, cost, None)  # f2: W is None
        if relaxed is not None:
            return relaxed, ""
    W_u = None if W is None else W / (np.linalg.norm(W) or 1.0)
    key = (cost, problem.cones, problem.e, has_f_max, tau_rows)
    plan = single_plan(*key)
    x, z, st, it, f, out, upper, radius, _ = _attempt(plan, problem, cost, W_u)
    if plan.tail is not None and not out[10] <= ORTHONORMAL_TOL:
        plan = single_plan(*key, reduce=False)  # the reduced f2 needs an orthonormal E_s
        x, z, st, it, f, out, upper, radius, _ = _attempt(plan, problem, cost, W_u)
    if not accept(plan, cost, out, upper):
        if (decided := _undecided(problem, int(it[0]), radius)) is not None:
            return decided, ""
        from .solve import fallback_reason

        return None, fallback_reason(int(st[0]))
    finf = cost is _FINF
    z_out = _clarabel_duals(plan, z, 1.0 if finf else upper, plan.m_clarabel)
    x_out = x if finf else x[: plan.e]
    status = _STATUS_TEXT.get(int(st[0])) or f"ipm status {int(st[0])}, certified"
    tau = None if problem.J is None else problem.J.T @ f
    diag = (f, float(out[0]), float(out[1]), float(out[2]), tau, None)
    return _fast_solution(x_out, z_out, int(it[0]), status, diag, plan.ref), ""


#: Solve the f2 GFO of a problem with its model in the model's block-sparse coordinates first
#: (:mod:`.structured_ipm`: the same method, O(c) per iteration) **(choice: True)**; what it
#: does not decide goes on to the dense program below.
STRUCTURED_IPM = True


def _structured_ipm(problem: ForceProblem, cost: Cost):
    """:func:`.structured_ipm.solve` where it applies, else None."""
    from . import structured_ipm

    if not structured_ipm.applies(problem, cost):
        return None
    return structured_ipm.solve(problem)


def _closure(problem: ForceProblem) -> MarginCertificate | None:
    """The closure test's proof that the GFO is infeasible and the grasp not force-closure
    (:mod:`.single_closure`), where it applies (``f0 = 0``, ``f_min > 0``); else None."""
    if not closure_decides(problem):
        return None
    closure = margin_certificate(problem)
    return closure if closure is not None and closure.infeasible_gfo else None


def _undecided(problem: ForceProblem, it: int, radius: float):
    """What decides a GFO whose program the certificates did not accept after ``it``
    iterations: the method's Farkas ray (``radius``) where the problem's infeasibility alone
    means not force-closure (no load, no upper limits: no closure test needed), else the
    closure test's certificate (:func:`_closure`, unless it ran first), else the Farkas ray
    (the status then from the Clarabel path's closure test); None if nothing does."""
    proved = radius >= INFEASIBLE_RADIUS
    if proved and problem.infeasible_means_not_closure:
        return InfeasibleProgram(it, radius)
    if not CLOSURE_FIRST and (closure := _closure(problem)) is not None:
        return replace(closure, iterations=closure.iterations + it)
    return InfeasibleProgram(it, radius) if proved else None


#: Least infeasibility radius accepted as a proof of an infeasible GFO: :data:`.ipm.INFEASIBLE_RADIUS`
#: (1e8; ``1 / TOL``).
INFEASIBLE_RADIUS = IPM_INFEASIBLE_RADIUS


@dataclass(frozen=True, eq=False)
class InfeasibleProgram:
    """The GFO's program proved infeasible by the method's Farkas ray (status INFEASIBLE,
    ``radius >= INFEASIBLE_RADIUS``): the Clarabel path's GFO would be infeasible, and its
    status (NOT_FORCE_CLOSURE or INFEASIBLE) is decided by its closure test
    (:func:`synergrasp.forces.optimize.solve_gfo`), without Clarabel's GFO solve."""

    iterations: int
    radius: float

    @property
    def status(self) -> str:
        return f"ipm {STATUS_NAMES[INFEASIBLE]}, radius {self.radius:.3g}"


#: ``solver_status`` of a certified fast solve, by interior-point status.
_STATUS_TEXT = {code: f"ipm {name}, certified" for code, name in STATUS_NAMES.items()}
_RELAXED_TEXT = {code: f"{text}, f_max relaxed" for code, text in _STATUS_TEXT.items()}

__all__ = ["FastSolution", "InfeasibleProgram", "SinglePlan", "single_plan", "solve_fast"]
