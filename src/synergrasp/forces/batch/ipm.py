"""A compiled primal-dual interior-point method for batches of small cone programs.

Every instance of a batch is a cone program in the standard form of Clarabel and ECOS::

    minimise  c^T x   subject to   G x + s = h,   s ∈ K,

with ``x`` (nx,), ``G`` (m, nx), ``h`` (m,) and ``K`` the product of a nonnegative orthant of
dimension ``l`` (the first ``l`` rows) and second-order cones of dimensions ``q[0], q[1], ...``
(the following rows, in order; a cone ``(u_0, u_1)`` holds ``u_0 >= ||u_1||``). The instances of
one call share ``c``, ``l`` and ``q``; ``G`` and ``h`` differ.

The method is the infeasible-start path-following method of CVXOPT's ``coneqp`` (Vandenberghe,
"The CVXOPT linear and quadratic cone program solvers", 2010): Nesterov-Todd scaling, normal
equations ``G^T W^-2 G`` solved by Cholesky, Mehrotra's predictor-corrector with centring
``sigma = (1 - alpha_aff)^3``. It has no infeasibility detection: an instance that does not meet
the tolerances within ``max_iter`` iterations is reported as not converged, and the caller
(:mod:`synergrasp.forces.batch.solve`) sends it to the Clarabel path. Each instance is solved by one
thread; the batch is split across threads by ``numba.prange``. Compiled functions are cached on
disk (``cache=True``), so only the first call in a fresh environment pays the compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Status codes of :func:`solve_cone_batch`.
CONVERGED = 1
#: Stopped by round-off (the iterate reached a cone boundary) within 100x of the tolerances.
INACCURATE = 2
MAX_ITER = 0
NUMERICAL = -1


@njit(cache=True, inline="always")
def _soc_det(u, a, q):
    d = u[a] * u[a]
    for i in range(a + 1, a + q):
        d -= u[i] * u[i]
    return d


@njit(cache=True)
def _shift_into_cone(u, l, q):
    """``u += (1 + alpha) e`` if ``u`` is not interior (alpha = most negative eigenvalue)."""
    alpha = -1e300
    for i in range(l):
        alpha = max(alpha, -u[i])
    a = l
    for k in range(q.size):
        nrm = 0.0
        for i in range(a + 1, a + q[k]):
            nrm += u[i] * u[i]
        alpha = max(alpha, np.sqrt(nrm) - u[a])
        a += q[k]
    if alpha >= -1e-8:
        for i in range(l):
            u[i] += 1.0 + alpha
        a = l
        for k in range(q.size):
            u[a] += 1.0 + alpha
            a += q[k]


@njit(cache=True)
def _max_step(u, du, l, q):
    """Largest ``alpha`` with ``u + alpha du`` in the cone (u interior); ``1e300`` if none."""
    amax = 1e300
    for i in range(l):
        if du[i] < 0.0:
            amax = min(amax, -u[i] / du[i])
    a = l
    for k in range(q.size):
        qa = du[a] * du[a]
        qb = u[a] * du[a]
        qc = u[a] * u[a]
        for i in range(a + 1, a + q[k]):
            qa -= du[i] * du[i]
            qb -= u[i] * du[i]
            qc -= u[i] * u[i]
        qb *= 2.0
        # smallest positive root of qa t^2 + qb t + qc (qc > 0)
        r = 1e300
        if qa == 0.0:
            if qb < 0.0:
                r = -qc / qb
        else:
            disc = qb * qb - 4.0 * qa * qc
            if disc >= 0.0:
                sq = np.sqrt(disc)
                qq = -0.5 * (qb + sq) if qb >= 0.0 else -0.5 * (qb - sq)
                if qq != 0.0:
                    r1 = qq / qa
                    r2 = qc / qq
                    if r1 > 0.0:
                        r = min(r, r1)
                    if r2 > 0.0:
                        r = min(r, r2)
        amax = min(amax, r)
        a += q[k]
    return amax


@njit(cache=True)
def _scaling(s, z, l, q, d, wbar, eta, lam):
    """Nesterov-Todd scaling W (W z = W^-1 s = lam); False if s or z left the cone.

    Stored as ``d`` (orthant: W = diag(d)) and, per cone, ``eta`` and ``v`` (in ``wbar``) with
    ``W = eta (2 v v^T - J)``, ``v^T J v = 1``.
    """
    for i in range(l):
        if s[i] <= 0.0 or z[i] <= 0.0:
            return False
        d[i] = np.sqrt(s[i] / z[i])
        lam[i] = np.sqrt(s[i] * z[i])
    a = l
    for k in range(q.size):
        n = q[k]
        ds = _soc_det(s, a, n)
        dz = _soc_det(z, a, n)
        if ds <= 0.0 or dz <= 0.0 or s[a] <= 0.0 or z[a] <= 0.0:
            return False
        ns = np.sqrt(ds)
        nz = np.sqrt(dz)
        dot = 0.0
        for i in range(n):
            dot += s[a + i] * z[a + i]
        gamma = np.sqrt(0.5 * (1.0 + dot / (ns * nz)))
        eta[k] = np.sqrt(ns / nz)
        wbar[a] = (s[a] / ns + z[a] / nz) / (2.0 * gamma)
        for i in range(a + 1, a + n):
            wbar[i] = (s[i] / ns - z[i] / nz) / (2.0 * gamma)
        # W = eta P(w)^(1/2) with P(w) = 2 w w^T - J; P(w)^(1/2) = 2 v v^T - J,
        # v = (w + e) / sqrt(2 (w_0 + 1)); store v.
        sc = 1.0 / np.sqrt(2.0 * (wbar[a] + 1.0))
        wbar[a] = (wbar[a] + 1.0) * sc
        for i in range(a + 1, a + n):
            wbar[i] *= sc
        a += n
    _apply_w(z, l, q, d, wbar, eta, lam, False)
    return True


@njit(cache=True)
def _apply_w(v, l, q, d, wbar, eta, out, inverse):
    """``out = W v`` (or ``W^-1 v``); W = eta (2 w w^T - J), W^-1 = (2 J w w^T J - J) / eta.

    Here ``w`` is the vector stored by :func:`_scaling` (``v`` there), with ``w^T J w = 1``.
    """
    for i in range(l):
        out[i] = v[i] / d[i] if inverse else v[i] * d[i]
    a = l
    for k in range(q.size):
        n = q[k]
        if inverse:
            t = wbar[a] * v[a]
            for i in range(a + 1, a + n):
                t -= wbar[i] * v[i]
            e = 1.0 / eta[k]
            out[a] = e * (2.0 * wbar[a] * t - v[a])
            for i in range(a + 1, a + n):
                out[i] = e * (-2.0 * wbar[i] * t + v[i])
        else:
            t = 0.0
            for i in range(a, a + n):
                t += wbar[i] * v[i]
            e = eta[k]
            out[a] = e * (2.0 * wbar[a] * t - v[a])
            for i in range(a + 1, a + n):
                out[i] = e * (2.0 * wbar[i] * t + v[i])
        a += n


@njit(cache=True)
def _jordan(u, v, l, q, out):
    """Jordan product ``out = u ∘ v``."""
    for i in range(l):
        out[i] = u[i] * v[i]
    a = l
    for k in range(q.size):
        t = 0.0
        for i in range(a, a + q[k]):
            t += u[i] * v[i]
        u0, v0 = u[a], v[a]
        out[a] = t
        for i in range(a + 1, a + q[k]):
            out[i] = u0 * v[i] + v0 * u[i]
        a += q[k]


@njit(cache=True)
def _jordan_div(lam, v, l, q, out):
    """``out = lam ⧵ v``, the solution of ``lam ∘ out = v``."""
    for i in range(l):
        out[i] = v[i] / lam[i]
    a = l
    for k in range(q.size):
        n = q[k]
        det = _soc_det(lam, a, n)
        t = lam[a] * v[a]
        for i in range(a + 1, a + n):
            t -= lam[i] * v[i]
        x0 = t / det
        out[a] = x0
        for i in range(a + 1, a + n):
            out[i] = (v[i] - x0 * lam[i]) / lam[a]
        a += n


@njit(cache=True)
def _cholesky(H, L):
    n = H.shape[0]
    for j in range(n):
        t = H[j, j]
        for k in range(j):
            t -= L[j, k] * L[j, k]
        if t <= 0.0:
            return False
        L[j, j] = np.sqrt(t)
        for i in range(j + 1, n):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@njit(cache=True)
def _chol_solve(L, b, x):
    n = L.shape[0]
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]


@njit(cache=True)
def _gemv(A, v, b, alpha, out):
    """``out = b + alpha A v``."""
    for i in range(A.shape[0]):
        t = 0.0
        for j in range(A.shape[1]):
            t += A[i, j] * v[j]
        out[i] = b[i] + alpha * t


@njit(cache=True)
def _gemv_t(A, v, b, alpha, out):
    """``out = b + alpha A^T v``."""
    for j in range(A.shape[1]):
        t = 0.0
        for i in range(A.shape[0]):
            t += A[i, j] * v[i]
        out[j] = b[j] + alpha * t


@njit(cache=True)
def _gram(A, H):
    """``H = A^T A``."""
    n = A.shape[1]
    for i in range(n):
        for j in range(i + 1):
            t = 0.0
            for r in range(A.shape[0]):
                t += A[r, i] * A[r, j]
            H[i, j] = t
            H[j, i] = t


@njit(cache=True)
def _newton(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, tmp):
    """Solve G^T dz = bx, G dx + ds = bz, W dz + W^-1 ds = ds_t (Gs = W^-1 G, L = chol(Gs^T Gs)).

    Also returns the scaled steps ``dzs = W dz`` and ``dss = W^-1 ds``.
    """
    m, nx = G.shape
    _apply_w(bz, l, q, d, wbar, eta, tmp, True)
    for i in range(m):
        tmp[i] = ds_t[i] - tmp[i]  # u
    rhs = np.empty(nx)
    _gemv_t(Gs, tmp, bx, -1.0, rhs)
    _chol_solve(L, rhs, dx)
    _gemv(Gs, dx, tmp, 1.0, dzs)
    for i in range(m):
        dss[i] = ds_t[i] - dzs[i]
    _apply_w(dzs, l, q, d, wbar, eta, dz, True)
    _apply_w(dss, l, q, d, wbar, eta, ds, False)


@njit(cache=True)
def _solve_one(G, h, c, l, q, tol_feas, tol_gap, max_iter, x, s, z):
    m, nx = G.shape
    nsoc = q.size
    nu = l + nsoc
    H = np.zeros((nx, nx))
    L = np.zeros((nx, nx))
    # --- initial point: least-squares x, minimum-norm z, shifted into the cone ---
    _gram(G, H)
    if not _cholesky(H, L):
        return NUMERICAL, 0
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
        gtol = tol_gap * max(1.0, min(abs(pcost), abs(dcost)))
        if pres <= tol_feas and dres <= tol_feas and gap <= gtol and abs(pcost - dcost) <= gtol:
            return CONVERGED, it
        close = (
            pres <= 1e2 * tol_feas
            and dres <= 1e2 * tol_feas
            and gap <= 1e2 * gtol
            and abs(pcost - dcost) <= 1e2 * gtol
        )
        fail = INACCURATE if close else NUMERICAL
        # scaling and the normal matrix
        if not _scaling(s, z, l, q, d, wbar, eta, lam):
            return fail, it
        for j in range(nx):
            for r in range(m):
                col[r] = G[r, j]
            _apply_w(col, l, q, d, wbar, eta, colo, True)
            for r in range(m):
                Gs[r, j] = colo[r]
        _gram(Gs, H)
        if not _cholesky(H, L):
            return fail, it
        for j in range(nx):
            bx[j] = -rx[j]
        for r in range(m):
            bz[r] = -rz[r]
        # predictor: ds_t = lam ⧵ (-lam∘lam) = -lam
        for r in range(m):
            ds_t[r] = -lam[r]
        _newton(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, tmp)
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
        _newton(G, Gs, L, bx, bz, ds_t, l, q, d, wbar, eta, dx, ds, dz, dzs, dss, tmp)
        amax = min(_max_step(s, ds, l, q), _max_step(z, dz, l, q))
        alpha = min(1.0, 0.99 * amax)
        if close and alpha < 1e-8:
            return fail, it
        for j in range(nx):
            x[j] += alpha * dx[j]
        for r in range(m):
            s[r] += alpha * ds[r]
            z[r] += alpha * dz[r]
    return MAX_ITER, max_iter


@njit(cache=True, parallel=True)
def _solve_batch(G, h, c, l, q, tol_feas, tol_gap, max_iter, x, s, z, status, iters):
    for b in prange(G.shape[0]):
        st, it = _solve_one(G[b], h[b], c, l, q, tol_feas, tol_gap, max_iter, x[b], s[b], z[b])
        status[b] = st
        iters[b] = it


def solve_cone_batch(G, h, c, l, q, tol_feas=1e-9, tol_gap=1e-9, max_iter=60):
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

    Returns
    -------
    x (B, nx), s (B, m), z (B, m), status (B,) int8 (CONVERGED, INACCURATE, MAX_ITER,
    NUMERICAL),
    iterations (B,) int32.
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
        _solve_batch(G, h, c, int(l), q, float(tol_feas), float(tol_gap), int(max_iter), x, s, z,
                     status, iters)  # fmt: skip
    return x, s, z, status, iters
