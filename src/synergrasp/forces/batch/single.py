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
same in numpy, its reference and its fallback without a C compiler). A GFO with ``f0 = 0`` and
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

from ..cones import NONNEG, ContactCones
from ..gfo_program import Cost, gfo_plan
from ..problem import ForceProblem
from .ipm import INFEASIBLE, STATUS_NAMES, infeasibility_radius
from .single_certify import ORTHONORMAL_TOL, accept, certificates
from .single_closure import MarginCertificate, margin_certificate, solve_one
from .single_closure import decides as closure_decides


@dataclass(frozen=True, eq=False)
class SinglePlan:
    """The fixed part of one pattern's program (see the module doc).

    ``M`` (m, c) all rows when none is data (f2 / finf without torque limits), else ``M_orth``
    (l0, c) / ``M_soc`` (m1, c) the fixed rows before / after the torque rows; ``col`` (m,)
    the coefficients of ``t`` (zero for the data rows); ``fmin_rows``,
    ``fmax_rows`` where ``-f_min`` / ``f_max`` enter ``h`` (final row numbers); ``l`` the
    orthant size and ``q`` (int64) the SOC sizes; ``cvec`` (nx,); ``heads``, ``tails``,
    ``tail_owner`` the SOC rows for the dual-cone test; ``ours``, ``theirs`` matching rows of
    this program and of Clarabel's (:func:`~synergrasp.forces.gfo_program.gfo_plan`);
    ``neg_M``, ``neg_col`` ``-M``, ``-col`` (``G``'s fixed part, negated once);
    the cone rows of frictionless contacts are the first orthant rows, ``n_contact_soc`` the
    friction SOCs (the first cones) and ``fmax_socs`` the ``f_max`` SOCs among the cones (the
    certificates read the cone and bound residuals off the slack ``s = h - G x``); ``spec``
    (10,) int64 those rows for the compiled certificates (``_certify.c``: ``l``, the
    frictionless rows, ``k``, the torque rows, the friction and the ``f_max`` SOCs, whether to
    measure ``E_s``'s orthonormality);
    ``M_lim`` (m, c + 2) ``M`` with the ``f_min`` and ``f_max`` columns of ``h`` (with ``M``);
    ``tail`` (e + 1, e + 1) the fixed ``G`` rows ``(rho, E_s^T f0 + y)`` of the reduced f2
    epigraph after ``M``'s rows (:data:`REDUCED_F2`; None otherwise).
    """

    cost: Cost
    e: int
    n_tau: int
    M: np.ndarray | None
    M_orth: np.ndarray
    M_soc: np.ndarray
    col: np.ndarray
    fmin_rows: np.ndarray
    fmax_rows: np.ndarray
    l: int
    q: np.ndarray
    cvec: np.ndarray
    heads: np.ndarray
    tails: np.ndarray
    tail_owner: np.ndarray
    ours: np.ndarray
    theirs: np.ndarray
    m_clarabel: int
    neg_M: np.ndarray | None
    neg_col: np.ndarray
    n_contact_soc: int
    fmax_socs: slice
    spec: np.ndarray
    M_lim: np.ndarray | None
    tail: np.ndarray | None


@functools.lru_cache(maxsize=512)
def single_plan(
    cost: Cost,
    cones: ContactCones,
    e: int,
    has_f_max: bool,
    tau_rows: tuple = (),
    reduce: bool = True,
) -> SinglePlan:
    """The :class:`SinglePlan` of a pattern (cached; ``tau_rows`` the limited coordinates;
    ``reduce`` False: the full f2 epigraph even where :data:`REDUCED_F2` applies)."""
    c, k = cones.c, cones.k
    ref = gfo_plan(cost, cones, e, has_f_max, tau_rows)  # Clarabel's rows, for the duals
    orth: list[tuple] = []  # (M row (c,), const, col, clarabel row)
    soc: list[tuple] = []
    q: list[int] = []
    eye = np.eye(c)
    zero = np.zeros(c)
    for (kind, size), o in zip(cones.cone_blocks(), cones.offsets[:-1], strict=True):
        rows = [(cones.scale[u] * eye[cones.perm[u]], 0.0, 0.0, u) for u in range(o, o + size)]
        if kind == NONNEG:
            orth += rows
        else:
            soc += rows
            q.append(size)
    n_fmin = len(orth)
    orth += [(eye[cones.normal[i]], 0.0, 0.0, c + i) for i in range(k)]
    if cost is Cost.FINF:
        orth += [(-eye[j], 0.0, 1.0, c + k + j) for j in range(c)]
        orth += [(eye[j], 0.0, 1.0, c + k + c + j) for j in range(c)]
    n_tau = len(tau_rows)
    l = len(orth) + 2 * n_tau
    fmax_rows = []
    if has_f_max:
        r_clar = int(ref.fmax_rows[0]) if ref.fmax_rows.size else 0
        for i in range(k):
            rows = cones.force_rows[cones.force_owner == i]
            fmax_rows.append(l + len(soc))
            soc.append((zero, 0.0, 0.0, r_clar))
            soc += [(eye[r], 0.0, 0.0, r_clar + 1 + j) for j, r in enumerate(rows)]
            q.append(1 + rows.size)
            r_clar += 1 + rows.size
    # f2 without torque rows: the epigraph SOC reduced to (t, rho, E_s^T f0 + y) (REDUCED_F2)
    reduced = reduce and REDUCED_F2 and cost is Cost.F2 and n_tau == 0
    if cost is not Cost.FINF:  # the epigraph SOC (t, W_u f); W_u's rows are data (f2: I)
        soc.append((zero, 0.0, 1.0, -1))
        r = c if cost is Cost.F2 else None
        q.append(e + 2 if reduced else 1 + (r or 0))  # tau2 / eta2: completed per problem
        if cost is Cost.F2 and not reduced:
            soc += [(eye[j], 0.0, 0.0, -1) for j in range(c)]
    rows = orth + [None] * (2 * n_tau) + soc
    theirs = np.array([-1 if row is None else row[3] for row in rows], dtype=int)
    theirs[len(orth) : l] = ref.tau_start + np.arange(2 * n_tau)  # upper then lower, as ours
    M_orth = np.array([row[0] for row in orth]).reshape(len(orth), c)
    M_soc = np.array([row[0] for row in soc]).reshape(len(soc), c)
    col = np.array([0.0 if row is None else row[2] for row in rows])
    ours = np.nonzero(theirs >= 0)[0]
    tail = None
    if reduced:  # rows (rho, E_s^T f0 + y) after the t row: G = [0; -I] with a zero t column
        tail = np.zeros((e + 1, e + 1))
        tail[1:, :e] = -np.eye(e)
    q_a = np.array(q, dtype=np.int64)
    heads, tails, owner = _soc_rows(l, q_a)
    cvec = np.zeros(e + 1)
    cvec[e] = 1.0
    M = np.concatenate([M_orth, M_soc]) if n_tau == 0 and cost in (Cost.F2, Cost.FINF) else None
    n_csoc = sum(kind != NONNEG for kind, _ in cones.cone_blocks())
    return SinglePlan(
        cost=cost,
        e=e,
        n_tau=n_tau,
        M=M,
        M_orth=M_orth,
        M_soc=M_soc,
        col=col,
        fmin_rows=np.arange(n_fmin, n_fmin + k),
        fmax_rows=np.array(fmax_rows, dtype=int),
        l=l,
        q=q_a,
        cvec=cvec,
        heads=heads,
        tails=tails,
        tail_owner=owner,
        ours=ours,
        theirs=theirs[ours],
        m_clarabel=int(ref.L.shape[0]),
        neg_M=None if M is None else -M,
        neg_col=-col,
        n_contact_soc=n_csoc,
        fmax_socs=slice(n_csoc, n_csoc + (k if has_f_max else 0)),
        M_lim=None if M is None else _with_limits(M, n_fmin, k, fmax_rows),
        tail=tail,
        spec=np.array(
            [l, n_fmin, k, l - 2 * n_tau, l, 0, n_csoc, n_csoc, n_csoc + (k if has_f_max else 0)]
            + [int(reduced)],
            dtype=np.int64,
        ),
    )


def _with_limits(M: np.ndarray, n_fmin: int, k: int, fmax_rows: list) -> np.ndarray:
    """``[M, -1 on the f_min rows, 1 on the f_max heads]`` (m, c + 2): ``h`` as one product with
    ``(f0, f_min, f_max)`` — every row has at most two nonzero terms, so it is the sum
    ``_assemble`` computes otherwise, bit for bit."""
    out = np.zeros((M.shape[0], M.shape[1] + 2))
    out[:, :-2] = M
    out[n_fmin + np.arange(k), -2] = -1.0
    out[np.asarray(fmax_rows, dtype=int), -1] = 1.0
    return out


def _soc_rows(l: int, q: np.ndarray):
    """Head rows (nq,), tail rows and the cone each tail row belongs to, of SOCs ``q`` after an
    orthant of ``l`` rows."""
    starts = l + np.concatenate([[0], np.cumsum(q)[:-1]]).astype(int)[: q.size]
    tails = np.concatenate([[]] + [np.arange(s + 1, s + n) for s, n in zip(starts, q, strict=True)])
    owner = np.repeat(np.arange(q.size), q - 1)
    return starts, tails.astype(int), owner


def _assemble(plan: SinglePlan, problem: ForceProblem, W_u):
    """``(G (m, nx), h (m,), q, heads, tails, owner)`` of ``problem``."""
    if plan.M is not None:
        M, neg_M, q = plan.M, cast(np.ndarray, plan.neg_M), plan.q  # set with M
        heads, tails, owner = plan.heads, plan.tails, plan.tail_owner
    else:
        parts = [plan.M_orth]
        if plan.n_tau:
            Jt = problem.J[:, list(problem.tau_rows)].T  # pyright: ignore[reportOptionalSubscript]  # tau rows need J
            parts += [-Jt, Jt]
        parts.append(plan.M_soc)
        q = plan.q
        if W_u is not None:
            parts.append(W_u)
            q = plan.q.copy()
            q[-1] = 1 + W_u.shape[0]
        M = np.concatenate(parts)
        neg_M = -M
        heads, tails, owner = _soc_rows(plan.l, q)
    m0 = M.shape[0]  # M's rows; the reduced f2 epigraph's (rho, E_s^T f0 + y) follow
    e = plan.e
    m = m0 if plan.tail is None else m0 + e + 1
    G = np.empty((m, e + 1))
    np.matmul(neg_M, problem.E_s, out=G[:m0, :e])  # -(M E_s): negation is exact
    G[: plan.neg_col.size, e] = plan.neg_col
    if plan.M_lim is not None:  # h = M f0 - f_min (f_min rows) + f_max (f_max heads), one call
        f0 = problem.f0
        c = f0.size
        v = np.empty(c + 2)
        v[:c] = f0
        v[c] = problem.f_min
        v[c + 1] = problem.f_max if plan.fmax_rows.size else 0.0
        if plan.tail is None:
            return G, plan.M_lim @ v, q, heads, tails, owner
        G[m0:] = plan.tail
        h = np.zeros(m)
        np.matmul(plan.M_lim, v, out=h[:m0])
        if f0.any():  # ||f0 + E_s y||² = rho² + ||E_s^T f0 + y||², E_s orthonormal
            p = problem.E_s.T @ f0
            h[m0 + 1 :] = p
            d = f0 - problem.E_s @ p
            h[m0] = math.sqrt(float(d @ d))
        return G, h, q, heads, tails, owner
    G[plan.neg_col.size :, e] = 0.0  # the W_u rows of tau2 / eta2
    h = M @ problem.f0
    if plan.n_tau:
        lim = problem.tau_max[list(problem.tau_rows)]  # pyright: ignore[reportOptionalSubscript]  # tau rows need limits
        r = plan.l - 2 * plan.n_tau
        h[r : plan.l] += np.concatenate([lim, lim])
    h[plan.fmin_rows] -= problem.f_min
    if plan.fmax_rows.size:
        h[plan.fmax_rows] += problem.f_max
    return G, h, q, heads, tails, owner


#: Solve f2 without torque rows with the epigraph SOC ``(t, rho, E_s^T f0 + y)`` (e_s + 2 rows,
#: ``rho = ||f0 - E_s E_s^T f0||``) instead of ``(t, f)`` (c + 1 rows) **(choice)**: the same
#: program when ``E_s`` has orthonormal columns (``||f0 + E_s y||² = rho² + ||E_s^T f0 + y||²``;
#: the models' ``E_s`` are orthonormal to 1e-15), as the batch reduces it by a QR of ``W E_s``.
#: The certificates check it (``max|E_s^T E_s - I| <= ORTHONORMAL_TOL``, computed in the same
#: compiled call; otherwise the program with the full epigraph is solved instead): the cost is ``||f||`` of the returned force, the bound the dual bound of the
#: program solved, which bounds the GFO's optimum when the two programs are the same. Fewer
#: rows: 62 instead of 67 on the power grasp with f_max, 108 instead of 141 on a random grasp
#: with 20 contacts (e_s = 26).
REDUCED_F2 = True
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


@dataclass(frozen=True, eq=False)
class FastSolution:
    """A certified interior-point solution in the terms of the Clarabel path: ``x`` (y, or
    (y, r) for finf), ``z`` in Clarabel's row layout and scale, ``iterations``, ``status`` and
    ``diag`` = ``(f, cone_violation, normal_margin, force_excess, tau)`` of the result."""

    x: np.ndarray
    z: np.ndarray
    iterations: int
    status: str
    diag: tuple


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
    """``(x, z, status, iterations, f, out, upper, radius)``: ``problem``'s program of ``plan``
    solved and its certificate quantities (:func:`.single_certify.certificates`); ``upper`` the
    cost of the returned force; ``radius`` the infeasibility radius its dual iterate proves
    (:func:`.ipm.infeasibility_radius`) where the method stopped INFEASIBLE, else 0."""
    G, h, q, heads, tails, owner = _assemble(plan, problem, W_u)
    x, z, st, it = _solve_alone(G, h, plan.cvec, plan.l, q)
    radius = 0.0
    if int(st[0]) == INFEASIBLE:
        radius = float(infeasibility_radius(G[None], h[None], z[None], plan.l, q)[0])
    f, out = certificates(plan, G, h, x, z, problem.E_s, problem.f0, q, heads, tails, owner)
    if cost is Cost.FINF:
        upper = float(out[8])
    elif W_u is None:
        upper = float(out[9])
    else:
        Wf = W_u @ f
        upper = math.sqrt(float(Wf @ Wf))
    return x, z, st, it, f, out, upper, radius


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
    if CLOSURE_FIRST and closure_decides(problem):
        closure = margin_certificate(problem)
        if closure is not None and closure.infeasible_gfo:
            return closure, ""
    key = (cost, problem.cones, problem.e, problem.has_f_max, problem.tau_rows)
    plan = single_plan(*key)
    W_u = None if W is None else W / (np.linalg.norm(W) or 1.0)
    x, z, st, it, f, out, upper, radius = _attempt(plan, problem, cost, W_u)
    if plan.tail is not None and not out[10] <= ORTHONORMAL_TOL:
        plan = single_plan(*key, reduce=False)  # the reduced f2 needs an orthonormal E_s
        x, z, st, it, f, out, upper, radius = _attempt(plan, problem, cost, W_u)
    if not accept(plan, cost, out, upper):
        if not CLOSURE_FIRST and closure_decides(problem):
            closure = margin_certificate(problem)
            if closure is not None and closure.infeasible_gfo:
                return replace(closure, iterations=closure.iterations + int(it[0])), ""
        if radius >= INFEASIBLE_RADIUS:
            return InfeasibleProgram(int(it[0]), radius), ""
        from .solve import fallback_reason

        return None, fallback_reason(int(st[0]))
    z_out = np.zeros(plan.m_clarabel)
    z_out[plan.theirs] = z[plan.ours] * (1.0 if cost is Cost.FINF else upper)
    x_out = x if cost is Cost.FINF else x[: plan.e]
    status = _STATUS_TEXT.get(int(st[0])) or f"ipm status {int(st[0])}, certified"
    tau = None if problem.J is None else problem.J.T @ f
    diag = (f, float(out[0]), float(out[1]), float(out[2]), tau)
    return FastSolution(x_out, z_out, int(it[0]), status, diag), ""


#: Least infeasibility radius (:func:`.ipm.infeasibility_radius`, in the units of ``x = (y, t)``)
#: accepted as a proof that the GFO is infeasible **(choice: 1 / TOL = 1e8)**: a feasible
#: force would have to exceed 1e8 N, which is how Clarabel itself decides primal infeasibility
#: (its ``eps_primal_inf`` 1e-8: ``||A^T z|| <= 1e-8 (-b^T z)``).
INFEASIBLE_RADIUS = 1.0 / TOL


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

__all__ = ["FastSolution", "InfeasibleProgram", "SinglePlan", "single_plan", "solve_fast"]
