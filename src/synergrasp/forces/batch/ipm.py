"""A compiled primal-dual interior-point method for batches of small cone programs: the driver.

Every instance of a batch is a cone program in the standard form of Clarabel and ECOS::

    minimise  c^T x   subject to   G x + s = h,   s ∈ K,

with ``x`` (nx,), ``G`` (m, nx), ``h`` (m,) and ``K`` the product of a nonnegative orthant of
dimension ``l`` (the first ``l`` rows) and second-order cones of dimensions ``q[0], q[1], ...``
(the following rows, in order; a cone ``(u_0, u_1)`` holds ``u_0 >= ||u_1||``). The instances of
one call share ``c``, ``l`` and ``q``; ``G`` and ``h`` differ.

The method is the infeasible-start path-following method of CVXOPT's ``coneqp`` (Vandenberghe,
"The CVXOPT linear and quadratic cone program solvers", 2010): Nesterov-Todd scaling
(:mod:`.cone_algebra`), normal equations ``G^T W^-2 G`` solved by Cholesky (:mod:`.kernels`),
Mehrotra's predictor-corrector with centring ``sigma = (1 - alpha_aff)^3``, and — as CVXOPT
does by default for problems with second-order cones — one step of iterative refinement of
every Newton solve (:func:`_newton_refined`).

Why the refinement. Without it the normal equations lose accuracy as the scaling becomes
ill-conditioned near the optimum (``cond(W)² ~ 1/gap``), and the dual residual, which each
step only reduces by its solve error, stalls above the tolerance: on the six-contact power
grasp with cost eta2 and mu = 0.9 (an instance whose optimal contact force lies on a friction
cone's boundary) it grew from 2e-13 to 2e-8 while the gap fell to 5e-14 far below its
tolerance. The method kept iterating until ``s`` and ``z`` of that cone lay on the cone's
boundary to working precision; their determinants became rounding noise, the computed
normalised product ``s^T z / sqrt(det s det z)`` came out as exactly -1 (it is >= 1), the
scaling's ``gamma`` was 0 and the compiled code divided by it (``ZeroDivisionError`` in
``_solve_batch``). With one refinement step the same instance converges in 14 iterations with
a dual residual of 4e-15.

Statuses (:data:`STATUS_NAMES`). It has no infeasibility detection: an instance that does not
meet the tolerances within ``max_iter`` iterations is MAX_ITER. Every numerical failure is a
status, never an exception (the kernels are compiled with ``error_model="numpy"``, so a stray
division gives ``inf``/``nan`` that is detected): ZERO_PIVOT (the normal matrix is not positive
definite to working precision), NOT_INTERIOR (``s`` or ``z`` left the interior numerically, so
the scaling is undefined), NON_FINITE (a non-finite residual or step). A failure within 100x of
the tolerances is INACCURATE instead (stopped by round-off near the solution). The caller
(:mod:`synergrasp.forces.batch.solve`) decides each instance by certificates computed from its
iterate, whatever the status, and sends the rest to the Clarabel path with the status as the
recorded reason.

Each instance is solved by one thread; the batch is split across threads by
``numba.prange``. Compiled functions are cached on disk (``cache=True``), so only the first call
in a fresh environment pays the compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..status import Status
from .cone_algebra import _apply_w, _jordan, _jordan_div, _max_step, _scaling, _shift_into_cone
from .kernels import _chol_solve, _cholesky, _gemv, _gemv_t, _gram

#: Status codes of :func:`solve_cone_batch`.
CONVERGED = 1
#: Stopped by round-off (the iterate reached a cone boundary) within 100x of the tolerances.
INACCURATE = 2
MAX_ITER = 0
ZERO_PIVOT = -2
NOT_INTERIOR = -3
NON_FINITE = -4
#: Readable name of every status code (what the batched path records as a fallback reason).
STATUS_NAMES = {
    CONVERGED: "converged",
    INACCURATE: "inaccurate",
    MAX_ITER: "iteration limit",
    ZERO_PIVOT: "zero pivot",
    NOT_INTERIOR: "not interior (scaling undefined)",
    NON_FINITE: "non-finite step",
}
#: The status vocabulary of every program (:mod:`synergrasp.forces.status`) for each code: the
#: method's own verdict on its iterate, before the certificates of :mod:`.solve` decide.
AS_STATUS = {
    CONVERGED: Status.OPTIMAL,
    INACCURATE: Status.INACCURATE,
    MAX_ITER: Status.MAX_ITERATIONS,
    ZERO_PIVOT: Status.SOLVER_FAILURE,
    NOT_INTERIOR: Status.SOLVER_FAILURE,
    NON_FINITE: Status.SOLVER_FAILURE,
}


@njit(cache=True, error_model="numpy")
def _newton(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, tmp, rhs):
    """Solve G^T dz = bx, G dx + ds = bz, W dz + W^-1 ds = ds_t (Gs = W^-1 G, L = chol(Gs^T Gs)).

    Also returns the scaled steps ``dzs = W dz`` and ``dss = W^-1 ds``; ``tmp`` (m,) and
    ``rhs`` (nx,) are scratch.
    """
    m = G.shape[0]
    _apply_w(bz, l, q, d, wbar, eta, tmp, True)
    for i in range(m):
        tmp[i] = ds_t[i] - tmp[i]  # u
    _gemv_t(Gs, tmp, bx, -1.0, rhs)
    _chol_solve(L, rhs, dx)
    _gemv(Gs, dx, tmp, 1.0, dzs)
    for i in range(m):
        dss[i] = ds_t[i] - dzs[i]
    _apply_w(dzs, l, q, d, wbar, eta, dz, True)
    _apply_w(dss, l, q, d, wbar, eta, ds, False)


@njit(cache=True, error_model="numpy")
def _newton_refined(
    G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, wx, wm, refine
):
    """:func:`_newton` followed by ``refine`` steps of iterative refinement: the residuals of
    the three equations at the computed step are solved for with the same factorisation and the
    correction added. ``wx`` (2, nx) and ``wm`` (7, m) are scratch."""
    tmp = wm[6]
    _newton(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, tmp, wx[1])
    for _ in range(refine):
        _refine_once(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, wx, wm)


@njit(cache=True, error_model="numpy")
def _refine_once(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, wx, wm):
    m, nx = G.shape
    tmp = wm[6]
    rx, rz, rs = wx[0], wm[0], wm[1]
    _gemv_t(G, dz, bx, -1.0, rx)  # bx - G^T dz
    _gemv(G, dx, bz, -1.0, rz)  # bz - G dx - ds
    for i in range(m):
        rz[i] -= ds[i]
    _apply_w(dz, l, q, d, wbar, eta, wm[2], False)
    _apply_w(ds, l, q, d, wbar, eta, wm[3], True)
    for i in range(m):
        rs[i] = ds_t[i] - wm[2][i] - wm[3][i]  # ds_t - W dz - W^-1 ds
    ex, es, ez, ezs, ess = wx[0], wm[2], wm[3], wm[4], wm[5]
    _newton(G, Gs, L, rx, rz, rs, l, q, d, wbar, eta, ex, es, ez, ezs, ess, tmp, wx[1])
    for i in range(nx):
        dx[i] += ex[i]
    for i in range(m):
        ds[i] += es[i]
        dz[i] += ez[i]
        dzs[i] += ezs[i]
        dss[i] += ess[i]


@njit(cache=True, error_model="numpy")
def _finite(v) -> bool:
    for i in range(v.size):
        if not np.isfinite(v[i]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def _solve_one(G, h, c, l, q, tol_feas, tol_gap, max_iter, refine, x, s, z):
    m, nx = G.shape
    nsoc = q.size
    nu = l + nsoc
    H = np.zeros((nx, nx))
    L = np.zeros((nx, nx))
    # --- initial point: least-squares x, minimum-norm z, shifted into the cone ---
    _gram(G, H)
    if not _cholesky(H, L):
        return ZERO_PIVOT, 0
    zero_m = np.zeros(m)
    zero_n = np.zeros(nx)
    rhs = np.empty(nx)
    _gemv_t(G, h, zero_n, 1.0, rhs)
    _chol_solve(L, rhs, x)
    _gemv(G, x, h, -1.0, s)
    _shift_into_cone(s, l, q)
    tmpx = np.empty(nx)
    _chol_solve(L, c, tmpx)
    _gemv(G, tmpx, zero_m, -1.0, z)
    _shift_into_cone(z, l, q)

    d = np.empty(l)
    wbar = np.empty(m)
    eta = np.empty(nsoc)
    lam = np.empty(m)
    Gs = np.empty((m, nx))
    col = np.empty(m)
    colo = np.empty(m)
    rx = np.empty(nx)
    rz = np.empty(m)
    bx = np.empty(nx)
    bz = np.empty(m)
    ds_t = np.empty(m)
    dx = np.empty(nx)
    ds = np.empty(m)
    dz = np.empty(m)
    dzs = np.empty(m)
    dss = np.empty(m)
    tmp = np.empty(m)
    tmp2 = np.empty(m)
    wx = np.empty((2, nx))
    wm = np.empty((7, m))
    hn = max(1.0, np.sqrt(np.sum(h * h)))
    cn = max(1.0, np.sqrt(np.sum(c * c)))
    for it in range(max_iter):
        # residuals and convergence test
        pcost = 0.0
        for j in range(nx):
            pcost += c[j] * x[j]
        dcost = 0.0
        gap = 0.0
        for r in range(m):
            dcost -= h[r] * z[r]
            gap += s[r] * z[r]
        for r in range(m):
            tmp[r] = s[r] - h[r]
        _gemv(G, x, tmp, 1.0, rz)
        _gemv_t(G, z, c, 1.0, rx)
        pres = np.sum(rz * rz)
        dres = np.sum(rx * rx)
        pres = np.sqrt(pres) / hn
        dres = np.sqrt(dres) / cn
        if not (np.isfinite(pres) and np.isfinite(dres) and np.isfinite(gap)):
            return NON_FINITE, it
        gtol = tol_gap * max(1.0, min(abs(pcost), abs(dcost)))
        if pres <= tol_feas and dres <= tol_feas and gap <= gtol and abs(pcost - dcost) <= gtol:
            return CONVERGED, it
        close = (
            pres <= 1e2 * tol_feas
            and dres <= 1e2 * tol_feas
            and gap <= 1e2 * gtol
            and abs(pcost - dcost) <= 1e2 * gtol
        )
        # scaling and the normal matrix
        if not _scaling(s, z, l, q, d, wbar, eta, lam):
            return INACCURATE if close else NOT_INTERIOR, it
        for j in range(nx):
            for r in range(m):
                col[r] = G[r, j]
            _apply_w(col, l, q, d, wbar, eta, colo, True)
            for r in range(m):
                Gs[r, j] = colo[r]
        _gram(Gs, H)
        if not _cholesky(H, L):
            return INACCURATE if close else ZERO_PIVOT, it
        for j in range(nx):
            bx[j] = -rx[j]
        for r in range(m):
            bz[r] = -rz[r]
        # predictor: ds_t = lam ⧵ (-lam∘lam) = -lam
        for r in range(m):
            ds_t[r] = -lam[r]
        _newton_refined(
            G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, wx, wm, refine
        )
        a_aff = min(1.0, _max_step(s, ds, l, q), _max_step(z, dz, l, q))
        sigma = (1.0 - a_aff) ** 3
        mu = gap / nu
        # corrector: lam∘(...) = -lam∘lam - dss∘dzs + sigma mu e
        _jordan(lam, lam, l, q, tmp)
        _jordan(dss, dzs, l, q, tmp2)
        for r in range(m):
            tmp[r] = -tmp[r] - tmp2[r]
        for r in range(l):
            tmp[r] += sigma * mu
        a = l
        for k in range(nsoc):
            tmp[a] += sigma * mu
            a += q[k]
        _jordan_div(lam, tmp, l, q, ds_t)
        _newton_refined(
            G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, wx, wm, refine
        )
        amax = min(_max_step(s, ds, l, q), _max_step(z, dz, l, q))
        if not (amax > 0.0 and _finite(dx) and _finite(ds) and _finite(dz)):
            return INACCURATE if close else NON_FINITE, it
        alpha = min(1.0, 0.99 * amax)
        if close and alpha < 1e-8:
            return INACCURATE, it
        for j in range(nx):
            x[j] += alpha * dx[j]
        for r in range(m):
            s[r] += alpha * ds[r]
            z[r] += alpha * dz[r]
    return MAX_ITER, max_iter


@njit(cache=True, parallel=True, error_model="numpy")
def _solve_batch(G, h, c, l, q, tol_feas, tol_gap, max_iter, refine, x, s, z, status, iters):
    for b in prange(G.shape[0]):
        st, it = _solve_one(
            G[b], h[b], c, l, q, tol_feas, tol_gap, max_iter, refine, x[b], s[b], z[b]
        )
        status[b] = st
        iters[b] = it


def solve_cone_batch(G, h, c, l, q, tol_feas=1e-9, tol_gap=1e-9, max_iter=60, refine=1):
    """Solve ``B`` cone programs ``min c^T x, G x + s = h, s ∈ K`` (see the module docstring).

    Parameters
    ----------
    G : ndarray, shape (B, m, nx)
    h : ndarray, shape (B, m)
    c : ndarray, shape (nx,)
    l : int
        Dimension of the nonnegative orthant (the first ``l`` rows).
    q : sequence of int
        Dimensions of the second-order cones, in row order after the orthant; ``l + sum(q) = m``.
    tol_feas, tol_gap : float
        Relative primal/dual residual and duality-gap tolerances.
    refine : int
        Iterative-refinement steps per Newton solve (1, see the module doc; 0 only for
        comparison, ``benchmarks/bench_ipm.py``).

    Returns
    -------
    x (B, nx), s (B, m), z (B, m), status (B,) int8 (the codes of :data:`STATUS_NAMES`),
    iterations (B,) int32. Never raises for a numerical failure: that is a status.
    """
    G = np.ascontiguousarray(G, dtype=np.float64)
    h = np.ascontiguousarray(h, dtype=np.float64)
    c = np.ascontiguousarray(c, dtype=np.float64)
    q = np.ascontiguousarray(q, dtype=np.int64)
    B, m, nx = G.shape
    if h.shape != (B, m) or c.shape != (nx,) or int(l) + int(q.sum()) != m:
        raise ValueError(
            f"solve_cone_batch: inconsistent shapes G {G.shape}, h {h.shape}, c {c.shape}"
        )
    x = np.zeros((B, nx))
    s = np.zeros((B, m))
    z = np.zeros((B, m))
    status = np.zeros(B, dtype=np.int8)
    iters = np.zeros(B, dtype=np.int32)
    if B:
        _solve_batch(
            G,
            h,
            c,
            int(l),
            q,
            float(tol_feas),
            float(tol_gap),
            int(max_iter),
            int(refine),
            x,
            s,
            z,
            status,
            iters,
        )
    return x, s, z, status, iters
