"""The fast path's ||f||_2 solve in the stiffness model's coordinates: cost linear in the grasp.

The dense fast path (:mod:`.single`) solves the GFO (34) in the internal-force coordinates ``y``
of ``f = f0 + E_s y``; every cone row is dense in ``y``, so an iteration costs ``~ c e_s²`` and
``e_s`` grows with ``c``. :mod:`synergrasp.forces.structured` writes the same force set in
coordinates local to a finger (``f = f0 + K (J z + G^T w)``, ``G K (J z + G^T w) = 0``, by
(12)-(13)); this module solves the program in those coordinates by the compiled
interior-point method of :mod:`.ipm` itself (``_structured_ipm.c`` includes ``_ipm.c`` and
runs its ``solve_one`` step for step), replacing only the linear algebra:

- the variables are ``x = (z, t)``: ``z`` the joint coordinates of the force map (columns of
  ``K J`` scaled to unit norm, :func:`~synergrasp.forces.structured.force_map`), ``t`` the
  epigraph variable; ``w = Nw z`` with ``Nw = -(G K G^T)^-1 G K J`` (6, n') balances the
  force (``G (f - f0) = 0``), so the program has no equality rows and the method is unchanged;
- the rows are those of the dense path's f2 program with the full epigraph
  (:func:`~.single_program.single_plan` with ``reduce=False``: the contact cones, ``f_n -
  f_min`` and ``(t, f)``), ``G = -[M F, col]`` with ``F = [K J + K G^T Nw]`` instead of
  ``E_s``. Where ``F`` has ``e_s`` columns (full column rank: ``range F = range E_s``) this is
  an invertible change of the variables ``y = E_s^T F z``, under which the method's iterates
  ``s``, ``z`` (the duals) are the dense program's in exact arithmetic;
- the Newton systems ``G^T W^-2 G dx = r`` are solved as the KKT system in ``(z, w, t)`` with
  the 6 equalities ``G f = 0`` and the epigraph cone's rank-2 term as two bordering unknowns:
  one Cholesky per finger block (``K`` and ``J`` are block-diagonal by finger) and a 15 x 15
  tip (``_structured_ipm.c``). O(c) per iteration.

The answer is certified in the dense program's terms, independently of these coordinates:
``y = E_s^T (f - f0)`` (orthonormal ``E_s``) and ``t``, the dual iterate as it is (the rows are
the same), the dense ``G`` (``-(M E_s)``: one gathered row of ``E_s`` per row, O(m e_s)) and
:func:`.single_certify.certificates` / :func:`.single_certify.accept`, as on the dense fast
path; an INFEASIBLE stop is accepted when its Farkas ray proves the dense program's
infeasibility radius (:func:`.ipm.infeasibility_radius`'s quantity, from ``E_s`` without the
dense ``G``: :func:`_radius`). The set-up (the force map, the finger blocks in the layout's
order) and ``F z`` of the last iterate are compiled too (``_structured_ipm.force_map``,
``.gather``). Anything else (not certified, a zero
pivot where ``F`` is rank-deficient, a problem without its model, ``f_max``, torque limits,
fewer synergies than joints, below :data:`FROM` contacts) returns None: the dense fast path
solves it as before.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..gfo_program import Cost
from ..problem import ForceProblem
from .certificates import in_cone
from .ipm import INFEASIBLE, INFEASIBLE_RADIUS, ZERO_PIVOT
from .single import _STATUS_TEXT, InfeasibleProgram, _clarabel_duals, _fast_solution
from .single_certify import accept, certificates
from .single_program import SinglePlan, single_plan

try:
    from . import _structured_ipm  # built by setup.py beside _ipm
except ImportError:  # an install without a C compiler: the dense fast path
    _structured_ipm = None

#: Fewest contacts for which the fast path solves the f2 GFO in these coordinates first
#: **(choice: 50)**: the measured crossover against the dense compiled method, which has got
#: faster than it was when 30 was chosen (the structured rows of the fused call, the early
#: Farkas ray). ``python benchmarks/bench_solve_growth.py --crossover --contacts
#: 6,20,25,30,35,40,45,50,60 --grasps 16 --repeat 10 --rounds 4`` (``--mu 3`` for the same
#: grasps with optima beyond 30 contacts, whose mu = 1 grasps are almost all not
#: force-closure), 2026-12-17 00:26-00:41 UTC, shared machine (load 2-5): dense / model-coordinate
#: time, the median over 4-5 alternated rounds, 16 grasps per c; three runs with mu = 1 (all
#: grasps), two with mu = 3 (all grasps / optima only):
#:
#: ==== ============== ======================== ========================
#:  c    mu = 1, all    mu = 3, all              mu = 3, optima
#: ==== ============== ======================== ========================
#:  30   0.62-0.63      0.82-0.85                0.82-0.83
#:  35   0.60-0.62      0.91-0.93                0.98-1.00
#:  40   0.70-0.75      0.44-0.93                1.00-1.05
#:  45   0.90-0.93      1.21-1.34                1.22-1.23
#:  50   1.12-1.15      1.22-1.32                1.34-1.35
#:  60   1.45-1.49      1.61-1.84                1.70-3.00
#: ==== ============== ======================== ========================
#:
#: (at c = 30 the dense path 496-527 µs against 584-844 µs; a confirming run, 00:59-01:02 UTC,
#: at c = 45, 50, 55, 60: mu = 1 all 0.90, 1.13, 1.37, 1.57; mu = 3 optima 1.37, 1.39, 1.56,
#: 3.72). From 50 contacts it wins in every
#: run and either family; at 45 it wins on the grasps with optima but loses on infeasibility
#: detection. Statuses were the Clarabel path's on every grasp with either path. Its cost per
#: iteration grows linearly (the dense one as c e_s²), but its constant (3x the dense method's
#: per-row work) decides below that (docs/performance.md).
FROM = 50
#: Stopping tolerance, iteration limit: the dense single solve's (:data:`.single.TOL`,
#: :data:`.single.MAX_ITER`); iterative refinement 1 (the dense single solve uses 0): with the
#: eliminated KKT solve the dual residual stalls above the tolerance in the last iterations
#: without it (on the c = 12 benchmark grasp 0: NOT_INTERIOR after 20 iterations instead of
#: converged after 13, the dense method's count with or without refinement).
TOL = 1e-8
MAX_ITER = 30
REFINE = 1


@functools.lru_cache(maxsize=512)
def _rows(plan: SinglePlan):
    """``(ref (m,) int64, alpha (m,), gather (m,) int, alpha_f (m,), alpha_t (m,))`` of the
    full-epigraph f2 program of ``plan``: row ``i`` of ``G`` is ``alpha_i f[ref_i]``
    (``0 <= ref_i < c``), ``alpha_i t`` (``ref_i = c``) or 0 (``-1``); ``gather``, ``alpha_f``
    and ``alpha_t`` build the dense ``G = [alpha_f E_s[gather], alpha_t]`` (``alpha_f = 0``
    where the row has no force term; ``gather`` is 0 there). None when a row of ``M`` has more than one nonzero or one with a ``t``
    coefficient."""
    M, col = plan.M, plan.col
    if M is None:
        return None
    m, c = M.shape
    nz = M != 0.0
    if (nz.sum(axis=1) > 1).any() or (nz.any(axis=1) & (col != 0.0)).any():
        return None
    has, j = nz.any(axis=1), nz.argmax(axis=1)
    ref = np.where(has, j, np.where(col != 0.0, c, -1)).astype(np.int64)
    alpha = np.where(has, -M[np.arange(m), j], -col)
    alpha_f = np.where(has, alpha, 0.0)
    alpha_t = np.where(ref == c, alpha, 0.0)
    return ref, alpha, np.where(has, j, 0), alpha_f, alpha_t


def applies(problem: ForceProblem, cost: Cost) -> bool:
    """Whether :func:`solve` is tried: f2, the model with a square ``S``, no ``f_max``, no
    torque limits, at least :data:`FROM` contacts, the compiled routine built."""
    model = problem.model
    return (
        _structured_ipm is not None
        and cost is Cost.F2
        and model is not None
        and problem.k >= FROM
        and model.S.shape[0] == model.S.shape[1]
        and not problem.has_f_max
        and not problem.tau_rows
    )


def _groups(P: np.ndarray, offsets: np.ndarray):
    """``(contact order, column order, contact labels, column labels)``: the contacts and the
    columns of ``P`` (c, n') split into the connected groups of "a contact's rows use a
    column" (the fingers), each group's contacts and columns contiguous in the orders."""
    k = offsets.size - 1
    inc = np.logical_or.reduceat(P != 0.0, offsets[:-1], axis=0)  # (k, n')
    lab = np.arange(k)
    while True:  # smallest label of the group, by propagation through the shared columns
        col_lab = np.where(inc, lab[:, None], k).min(axis=0)
        new = np.minimum(lab, np.where(inc, col_lab[None, :], k).min(axis=1))
        if (new == lab).all():
            break
        lab = new
    return np.argsort(lab, kind="stable"), np.argsort(col_lab, kind="stable"), lab, col_lab


@dataclass(frozen=True, eq=False)
class _Layout:
    """The finger structure of one sparsity pattern of ``K J`` (cached, :func:`_layout`):
    ``perm`` (c,) the force rows by group and contact, ``zorder`` (n',) the columns by group,
    ``bstart``/``gfs``/``gz`` (int64) the contact blocks, the groups' force rows and columns in
    those orders, ``nnz`` the entries of the groups' dense blocks, ``ref`` (m,) int64 the
    program's rows in the permuted forces."""

    perm: np.ndarray
    zorder: np.ndarray
    bstart: np.ndarray
    gfs: np.ndarray
    gz: np.ndarray
    nnz: int
    ref: np.ndarray


_LAYOUTS: dict = {}
#: Layouts kept (:func:`_layout`; a planner's grasps repeat a few contact-link patterns).
LAYOUT_CACHE = 256


def _layout(ref0: np.ndarray, cones, P: np.ndarray) -> _Layout:
    """The :class:`_Layout` of ``P`` (c, n'), cached by ``(cones, P's nonzero pattern)``: the
    groups follow from the pattern alone, as the dense path's plan follows from the cones;
    ``ref0``, the rows' force references of the plan of ``(cones, e = n')``, follows from the
    key too."""
    nz = P != 0.0
    key = (cones, P.shape, np.packbits(nz).tobytes())
    hit = _LAYOUTS.get(key)
    if hit is not None:
        return hit
    c, n = P.shape
    offsets = cones.offsets
    corder, zorder, lab, col_lab = _groups(P, offsets)
    sizes = np.diff(offsets)[corder]
    starts = offsets[:-1][corder]
    perm = np.repeat(starts - np.concatenate([[0], np.cumsum(sizes)[:-1]]), sizes) + np.arange(c)
    bstart = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    glab = lab[corder]
    first = np.concatenate([[True], glab[1:] != glab[:-1]])
    gfs = np.concatenate([bstart[:-1][first], [c]]).astype(np.int64)
    zlab = col_lab[zorder]
    gz = np.concatenate([np.searchsorted(zlab, glab[first]), [n]]).astype(np.int64)
    nnz = int(np.diff(gfs) @ np.diff(gz))
    pinv = np.empty(c, dtype=np.int64)
    pinv[perm] = np.arange(c)
    ref = np.where((ref0 >= 0) & (ref0 < c), pinv[np.clip(ref0, 0, c - 1)], ref0)
    out = _Layout(
        perm.astype(np.int64), zorder.astype(np.int64), bstart, gfs, gz, nnz, ref.astype(np.int64)
    )
    if len(_LAYOUTS) >= LAYOUT_CACHE:
        _LAYOUTS.clear()
    _LAYOUTS[key] = out
    return out


def _radius(E, gather, alpha_f, alpha_t, h, zd, plan: SinglePlan) -> float:
    """:func:`.ipm.infeasibility_radius` of the dense program ``G = [alpha_f E_s[gather],
    alpha_t]`` (m, e_s + 1) for the dual ``zd`` (m,), without forming ``G``: ``G^T zd =
    (E_s^T g, alpha_t^T zd)`` with ``g`` (c,) the rows' sums ``alpha_f zd`` by force row."""
    g = np.bincount(gather, weights=alpha_f * zd, minlength=E.shape[0])
    eg = E.T @ g
    gz = np.sqrt(float(eg @ eg) + float(alpha_t @ zd) ** 2)
    hz = float(h @ zd)
    if not (hz < 0.0 and bool(in_cone(zd[None], plan.l, plan.q)[0])):
        return 0.0
    return -hz / gz if gz > 0.0 else float("inf")


def _force_map(model):
    """``(M, G)``: :func:`~synergrasp.forces.structured.force_map` of ``model`` (c, n'' + 6)
    by the compiled routine (K's zeros skipped, the zero columns dropped); ``G`` (6, c)
    C-ordered."""
    K, J, G = (np.ascontiguousarray(a, dtype=np.float64) for a in (model.K, model.J, model.G))
    c, n = J.shape
    M = np.empty(c * (n + 6))
    w = _structured_ipm.force_map(K, J, G, M, c, n)  # pyright: ignore[reportOptionalMemberAccess]
    return M[: c * w].reshape(c, w), G


def solve(problem: ForceProblem):
    """The f2 GFO of ``problem`` (:func:`applies`) in the model's coordinates: a
    :class:`~.single.FastSolution` (certified optimum), an :class:`~.single.InfeasibleProgram`
    (the Farkas ray proves the dense program infeasible), or None where the structure does not
    apply or nothing is proved (the dense fast path follows)."""
    model, cones, E, f0 = problem.model, problem.cones, problem.E_s, problem.f0
    plan = single_plan(Cost.F2, cones, problem.e, False, (), reduce=False)
    rows = _rows(plan)
    if rows is None or model is None:
        return None
    ref0, alpha, gather, alpha_f, alpha_t = rows
    c, e = E.shape
    Mf, G = _force_map(model)
    n = Mf.shape[1] - 6
    if n != e:  # F rank-deficient (or e_s short of it): the dense method's coordinates
        return None
    lay = _layout(ref0, cones, Mf[:, :n])
    Pg, Q, Cz, Cw = np.empty(lay.nnz), np.empty((c, 6)), np.empty((6, n)), np.empty((6, 6))
    _structured_ipm.gather(Mf, G, lay.perm, lay.zorder, lay.gfs, lay.gz, Pg, Q, Cz, Cw, c, n)  # pyright: ignore[reportOptionalMemberAccess]
    v = np.zeros(c + 2)
    v[:c] = f0
    v[c] = problem.f_min
    h = plan.M_lim @ v  # pyright: ignore[reportOptionalOperand]  # set with M (_rows)
    m = h.size
    cvec = np.zeros(n + 1)
    cvec[n] = 1.0
    x, s, zd, Nw, fz = np.zeros(n + 1), np.zeros(m), np.zeros(m), np.empty((6, n)), np.empty(c)
    st, it = _structured_ipm.solve(  # pyright: ignore[reportOptionalMemberAccess]  # applies()
        lay.ref, alpha, lay.bstart, lay.gfs, lay.gz, Pg, Q, Cz, Cw, Nw, h, cvec, plan.q, x, s,
        zd, m, c, n, plan.l, plan.q.size - 1, TOL, MAX_ITER, REFINE, fz,
    )  # fmt: skip
    if st == ZERO_PIVOT and it == 0:  # the structure's own failure: the dense method
        return None
    if st == INFEASIBLE:
        radius = _radius(E, gather, alpha_f, alpha_t, h, zd, plan)
        return InfeasibleProgram(it, radius) if radius >= INFEASIBLE_RADIUS else None
    Gy = np.empty((m, e + 1))
    np.multiply(alpha_f[:, None], E[gather], out=Gy[:, :e])
    Gy[:, e] = alpha_t
    d = np.empty(c)
    d[lay.perm] = fz  # F z, the compiled call's
    xy = np.empty(e + 1)
    xy[:e] = E.T @ d
    xy[e] = x[n]
    f, out = certificates(plan, Gy, h, xy, zd, E, f0, plan.q, plan.heads, plan.tails,
                          plan.tail_owner)  # fmt: skip
    upper = float(out[9])
    if not accept(plan, Cost.F2, out, upper):
        return None
    z_out = _clarabel_duals(plan, zd, upper, plan.m_clarabel)
    status = f"{_STATUS_TEXT.get(st) or f'ipm status {st}, certified'}, model coordinates"
    tau = None if problem.J is None else problem.J.T @ f
    diag = (f, float(out[0]), float(out[1]), float(out[2]), tau, None)
    return _fast_solution(xy[:e], z_out, it, status, diag, plan.ref)


__all__ = ["FROM", "applies", "solve"]
