"""The cone program of one force optimisation on the fast path: its fixed part per pattern
(:class:`SinglePlan`, :func:`single_plan`, cached) and its assembly for one problem
(:func:`_assemble`). The row layout is described in :mod:`.single`; this module is split from
it to keep each module small.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..cones import NONNEG, ContactCones
from ..gfo_program import Cost, GFOPlan, gfo_plan
from ..problem import ForceProblem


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
    epigraph after ``M``'s rows (:data:`REDUCED_F2`; None otherwise); ``rows`` ``(ref, alpha,
    gstart)`` the program's rows as multiples of rows of ``E_s`` or of unit vectors for the
    compiled ``solve_rows`` (:func:`_structured_rows`; None where a row is neither);
    ``G_fixed`` (m, e + 1) ``G`` with zeros where ``-(M E_s)`` goes (the ``t`` column and the
    tail; with ``M``), copied and completed per problem by one product; ``ref`` the pattern's
    Clarabel plan (:func:`~synergrasp.forces.gfo_program.gfo_plan`, for the duals' layout);
    ``gather`` ``(ours, theirs)`` as pairs of slices, one per run of rows consecutive in both
    (the duals copied by slicing; None where there are many); ``dims`` ``(m, nx, m0)`` the
    program's rows, columns and ``M``'s rows, ``zero_tail`` (read-only zeros, ``m - m0``) the
    reduced epigraph's ``(rho, E_s^T f0)`` of ``f0 = 0`` (with ``M``); ``f_owner`` (c,) int64
    the contact of each component of ``f`` that is a force, -1 for the others (soft fingers'
    ``m_n``), for the compiled largest ``||f_i||``; ``fused_rows`` ``rows`` of the reduced f2
    program without ``f_max`` cones from :data:`FUSED_ROWS_FROM` contacts, for the fused
    ``solve_single`` (None otherwise); ``lim_csr`` ``M_lim``'s nonzeros (:func:`_nonzeros`,
    with ``M``), which the fused call reads instead of ``neg_M`` and ``M_lim`` (a row of ``M``
    has one or two nonzeros: the dense scan was O(m c) per call).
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
    rows: tuple | None = None
    G_fixed: np.ndarray | None = None
    ref: GFOPlan | None = None
    gather: tuple | None = None
    dims: tuple[int, int, int] = (0, 0, 0)
    zero_tail: np.ndarray | None = None
    f_owner: np.ndarray | None = None
    fused_rows: tuple | None = None
    lim_csr: tuple | None = None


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
    M_lim = None if M is None else _with_limits(M, n_fmin, k, fmax_rows)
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
        M_lim=M_lim,
        lim_csr=None if M_lim is None else _nonzeros(M_lim),
        tail=tail,
        G_fixed=None if M is None else _fixed_part(col, tail, e),
        rows=_structured_rows(M, col, cones, e)
        if M is not None and tail is not None and has_f_max
        else None,
        fused_rows=_structured_rows(M, col, cones, e)
        if M is not None and tail is not None and not has_f_max and k >= FUSED_ROWS_FROM
        else None,
        ref=ref,
        gather=_runs(ours, theirs[ours]),
        dims=(m_rows := len(rows) + (0 if tail is None else e + 1), e + 1, len(rows)),
        zero_tail=None if M is None else _read_only(np.zeros(m_rows - len(rows))),
        f_owner=_force_owner(cones),
        spec=np.array(
            [l, n_fmin, k, l - 2 * n_tau, l, 0, n_csoc, n_csoc, n_csoc + (k if has_f_max else 0)]
            + [int(reduced)],
            dtype=np.int64,
        ),
    )


def _structured_rows(M: np.ndarray, col: np.ndarray, cones: ContactCones, e: int):
    """``(ref (m,) int64, alpha (m,), gstart (k + 1,) int64)`` of the reduced f2 program
    ``G = [-(M E_s), -col; tail]`` for ``_ipm.solve_rows``: row ``i`` is ``alpha_i E_s[ref_i]``
    (padded with a zero ``t`` entry; ``0 <= ref_i < c``), ``alpha_i e_(ref_i - c)`` (a unit row
    of ``x = (y, t)``) or zero (``ref_i = -1``); ``E_s``'s rows grouped by contact
    (``cones.offsets``), so that each cone's rows lie in one contact. None when a row of ``M``
    has more than one nonzero or one together with a ``t`` coefficient (not the case for any
    reduced f2 program; checked, not assumed). Built **(choice)** for programs with ``f_max``
    cones (``rows``: on the power grasp the program with them, 62 rows, is solved 1.16x faster
    this way) and, for the fused ``solve_single``, for those without from
    :data:`FUSED_ROWS_FROM` contacts (``fused_rows``: below it, e.g. the power grasp's 38-row
    f_max relaxation, the products with ``E_s`` and the per-cone terms cost what the dense
    normal matrix saves)."""
    m0, c = M.shape
    nz = M != 0.0
    if (nz.sum(axis=1) > 1).any() or (nz.any(axis=1) & (col[:m0] != 0.0)).any():
        return None
    ref = np.full(m0 + e + 1, -1, dtype=np.int64)
    alpha = np.zeros(m0 + e + 1)
    has, j = nz.any(axis=1), nz.argmax(axis=1)
    ref[:m0] = np.where(has, j, np.where(col[:m0] != 0.0, c + e, -1))
    alpha[:m0] = np.where(has, -M[np.arange(m0), j], -col[:m0])
    ref[m0 + 1 :] = c + np.arange(e)  # the tail: rho (zero), then -y
    alpha[m0 + 1 :] = -1.0
    alpha[ref < 0] = 0.0
    return ref, alpha, cones.offsets.astype(np.int64)


def _runs(ours: np.ndarray, theirs: np.ndarray) -> tuple | None:
    """``((ours, theirs), ...)`` slices of the runs of rows consecutive in both, when there are
    at most :data:`MAX_RUNS` (the duals copied by slicing), else None."""
    n = ours.size
    if not n:
        return None
    cut = np.nonzero((np.diff(ours) != 1) | (np.diff(theirs) != 1))[0] + 1
    if cut.size >= MAX_RUNS:
        return None
    bounds = [0, *cut.tolist(), n]
    return tuple(
        (slice(int(ours[a]), int(ours[a]) + b - a), slice(int(theirs[a]), int(theirs[a]) + b - a))
        for a, b in itertools.pairwise(bounds)
    )


#: Most runs of consecutive rows for which the duals are copied by slices (one slice copy is
#: about 0.2 us, a fancy-indexed copy of the power grasp's 24 rows about 0.7 us).
MAX_RUNS = 4


def _force_owner(cones: ContactCones) -> np.ndarray:
    """(c,) int64: contact ``i`` at the components of ``f`` that are its forces, else -1."""
    out = np.full(cones.c, -1, dtype=np.int64)
    out[cones.force_rows] = cones.force_owner
    return _read_only(out)


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a``, made read-only (shared by every solve of a pattern)."""
    a.flags.writeable = False
    return a


def _fixed_part(col: np.ndarray, tail: np.ndarray | None, e: int) -> np.ndarray:
    """``G`` of a program with every row fixed (``M`` set) but ``-(M E_s)``: ``-col`` in the
    ``t`` column, then the reduced epigraph's ``tail`` rows (if any)."""
    m0 = col.size
    G = np.zeros((m0 + (0 if tail is None else e + 1), e + 1))
    G[:m0, e] = -col
    if tail is not None:
        G[m0:] = tail
    return G


def _with_limits(M: np.ndarray, n_fmin: int, k: int, fmax_rows: list) -> np.ndarray:
    """``[M, -1 on the f_min rows, 1 on the f_max heads]`` (m, c + 2): ``h`` as one product with
    ``(f0, f_min, f_max)`` — every row has at most two nonzero terms, so it is the sum
    ``_assemble`` computes otherwise, bit for bit."""
    out = np.zeros((M.shape[0], M.shape[1] + 2))
    out[:, :-2] = M
    out[n_fmin + np.arange(k), -2] = -1.0
    out[np.asarray(fmax_rows, dtype=int), -1] = 1.0
    return out


def _nonzeros(A: np.ndarray) -> tuple:
    """``(ptr (m + 1,), idx (nnz,) int64, val (nnz,))``: ``A``'s nonzeros row by row in
    increasing columns (CSR), read-only, for the compiled ``solve_single``."""
    rows, idx = np.nonzero(A)  # row-major order: columns increasing within a row
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=A.shape[0]))])
    return tuple(
        _read_only(np.ascontiguousarray(a))
        for a in (ptr.astype(np.int64), idx.astype(np.int64), A[rows, idx])
    )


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
    if plan.G_fixed is not None:  # the t column and the tail fixed: one copy, one product
        G = plan.G_fixed.copy()
        np.matmul(neg_M, problem.E_s, out=G[:m0, :e])  # -(M E_s): negation is exact
    else:
        G = np.empty((m, e + 1))
        np.matmul(neg_M, problem.E_s, out=G[:m0, :e])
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

#: Contacts from which the reduced f2 program without ``f_max`` cones (the default GFO's, and
#: the f_max relaxation's) is solved on its structured rows inside the fused compiled call
#: (:attr:`SinglePlan.fused_rows`: the normal matrix per contact from ``E_s``'s rows, O(c e^2)
#: over 3c rows instead of the dense O(m e^2) over m ~ 5c + e rows) **(choice)**; below it the
#: dense normal matrix, which costs less there. Measured (the fused call alone, 8 growth grasps
#: per c, interleaved, best of 12 rounds; rows / dense): 1.04 at c = 6, 1.05 at 8, 0.94 at 10,
#: 0.88 at 12; ``benchmarks/solve_profile.py`` prints the table over c = 3..30.
FUSED_ROWS_FROM = 10


__all__ = ["REDUCED_F2", "SinglePlan", "single_plan"]
