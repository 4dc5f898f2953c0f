"""Cone algebra of the compiled interior-point method (:mod:`.ipm`).

The cone is a product ``K = R^l_+ x Q^{q_0} x Q^{q_1} x ...`` of a nonnegative orthant (the
first ``l`` entries) and second-order cones ``Q^n = {(u_0, u_1) : u_0 >= ||u_1||}``, stored as
one vector ``u`` (m,); ``q`` (n_soc,) holds the cone sizes. With ``J = diag(1, -I)`` on a cone
block, ``det u = u^T J u = u_0² - ||u_1||²`` (> 0 in the interior) and the identity is
``e = (1, 0, ..., 0)`` per cone, ``1`` on the orthant.

- Jordan product ``u ∘ v`` and its inverse ``lam ⧵ v`` (:func:`_jordan`, :func:`_jordan_div`);
- the Nesterov-Todd scaling ``W`` with ``W z = W^-1 s = lam`` (:func:`_scaling`) and its
  application ``W v``, ``W^-1 v`` (:func:`_apply_w`), as in Vandenberghe (2010), section 4;
- the largest step keeping ``u + alpha du`` in the cone (:func:`_max_step`) and the shift of a
  starting point into the interior (:func:`_shift_into_cone`).

Numerical safety of the scaling: for ``s, z`` interior the normalised product
``v = s^T z / sqrt(det s det z)`` is at least 1 (exactly 1 on the central path) and
``gamma = sqrt((1 + v) / 2)``. When an iterate lies on a cone boundary to working precision
(``det`` at rounding level, e.g. ``2e-16`` for ``u_0 ~ 2``) both determinants are rounding
noise and the computed ``v`` can be anything, ``-1`` included, which made ``gamma`` zero and
divided by it. :func:`_scaling` therefore refuses (returns False: "not interior") any block
whose computed ``v`` is not finite or below :data:`MIN_NORMALISED_PRODUCT`, and any orthant entry
whose ``sqrt(s z)`` or ``sqrt(s / z)`` underflows.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Least trusted value of the normalised product ``s^T z / sqrt(det s det z)`` (>= 1 in exact
#: arithmetic); below it the determinants are rounding noise and the NT scaling is undefined.
MIN_NORMALISED_PRODUCT = 0.5


@njit(cache=True, error_model="numpy", inline="always")
def _soc_det(u, a, q):
    """``det u = u_0² - ||u_1||²`` of the cone block ``u[a : a + q]``."""
    d = u[a] * u[a]
    for i in range(a + 1, a + q):
        d -= u[i] * u[i]
    return d


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def _scaling(s, z, l, q, d, wbar, eta, lam):
    """Nesterov-Todd scaling W (W z = W^-1 s = lam); False if s or z is not (numerically)
    interior, see the module doc.

    Stored as ``d`` (orthant: W = diag(d)) and, per cone, ``eta`` and ``v`` (in ``wbar``) with
    ``W = eta (2 v v^T - J)``, ``v^T J v = 1``.
    """
    for i in range(l):
        if not (s[i] > 0.0 and z[i] > 0.0):
            return False
        d[i] = np.sqrt(s[i] / z[i])
        lam[i] = np.sqrt(s[i] * z[i])
        if not (d[i] > 0.0 and lam[i] > 0.0 and d[i] < np.inf):  # under- or overflow
            return False
    a = l
    for k in range(q.size):
        n = q[k]
        ds = _soc_det(s, a, n)
        dz = _soc_det(z, a, n)
        if not (ds > 0.0 and dz > 0.0 and s[a] > 0.0 and z[a] > 0.0):
            return False
        ns = np.sqrt(ds)
        nz = np.sqrt(dz)
        dot = 0.0
        for i in range(n):
            dot += s[a + i] * z[a + i]
        v = dot / (ns * nz)  # >= 1 in exact arithmetic; see the module doc
        if not (v >= MIN_NORMALISED_PRODUCT and v < np.inf):
            return False
        gamma = np.sqrt(0.5 * (1.0 + v))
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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
