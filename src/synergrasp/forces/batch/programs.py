"""The shared cone programs (COMMON formulation) as stacked data for :mod:`.ipm`.

Both programs are built for ``B`` instances that share the contact types and ``e_s`` (the
program's *layout*: orthant size, SOC sizes, ``nx``, ``c``); each instance has its own ``E_s``,
``f0`` and, optionally, its own cone scale (``mu``, ``mu_t``: ``scale`` (B, c)), limits
(``f_min``, ``f_max`` (B,)) and torque rows (its own ``J`` and ``tau_max``). The form is
``min c^T x, G x + s = h, s in K`` with the orthant rows first, then the second-order cones
(what :func:`~synergrasp.forces.batch.ipm.solve_cone_batch` takes). Cone vectors ``u = T f`` come from :class:`synergrasp.forces.cones.ContactCones`.

- Margin program (force closure): the normalisation ``sum f_n = 1`` is eliminated,
  ``y = a / ||a||² + N w`` with ``a = sum_i E_s[normal_i]`` and ``N`` an orthonormal basis of
  ``null(a^T)``; ``x = (w, t)``, minimise ``-t``; rows ``u_i - t e`` in each contact's cone.
- GFO (34): ``x = (y, tau)``, minimise ``tau``; rows: friction cones of ``f = f0 + E_s y``,
  ``f_n - f_min >= 0``, for finf ``tau -+ f_j >= 0``, with torque limits
  ``tau_max -+ J^T f >= 0``, with ``f_max`` the SOCs
  ``(f_max, f_t1, f_t2, f_n)``, for the 2-norm costs the epigraph SOC ``(tau, W f)`` in
  reduced form ``(tau, rho, Q^T W f0 + R y)`` with ``W E_s = Q R``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ..closure import eliminate_normalisation
from ..cones import SOC, ContactCones


@dataclass(frozen=True, eq=False)
class StackedProgram:
    """``B`` cone programs of one layout: ``G`` (B, m, nx), ``h`` (B, m), ``c`` (nx,), the
    orthant size ``l`` and SOC sizes ``q``."""

    G: np.ndarray
    h: np.ndarray
    c: np.ndarray
    l: int
    q: np.ndarray


def _friction_rows(cones: ContactCones):
    """Rows of ``u = T f`` split into orthant rows (frictionless) and SOC blocks (others)."""
    lin, soc, q = [], [], []
    for (kind, size), o in zip(cones.cone_blocks(), cones.offsets[:-1], strict=True):
        rows = list(range(int(o), int(o) + size))
        if kind == SOC:
            soc += rows
            q.append(size)
        else:
            lin += rows
    return np.array(lin, dtype=int), np.array(soc, dtype=int), q


def _scaled(cones: ContactCones, scale, A: np.ndarray) -> np.ndarray:
    """``T A`` for ``A`` (B, c, ...) with the cones' scale or a per-instance ``scale`` (B, c)."""
    sc = cones.scale[None, :] if scale is None else scale
    return sc.reshape(sc.shape + (1,) * (A.ndim - 2)) * A[:, cones.perm]


def margin_stack(cones: ContactCones, E: np.ndarray, scale=None):
    """The margin programs of ``E`` (B, c, e), e >= 1; ``scale`` (B, c) per-instance cone
    scales (contacts of the same types with their own ``mu``, ``mu_t``), else the cones'.

    Returns ``(program, y_p (B, e), N (B, e, e - 1), a_norm (B,))``: ``y = y_p + N w``.
    """
    B, c, e = E.shape
    y_p, N, a_norm = eliminate_normalisation(cones, E)
    TE = _scaled(cones, scale, E)  # (B, c, e)
    lin, soc, q = _friction_rows(cones)
    order = np.concatenate([lin, soc])
    TEo = TE[:, order, :]
    first = np.zeros(c)
    first[cones.offsets[:-1]] = 1.0  # t comes off each block's first entry
    G = np.empty((B, c, e))
    G[:, :, : e - 1] = -(TEo @ N)
    G[:, :, e - 1] = first[order]
    h = np.einsum("bce,be->bc", TEo, y_p)
    cvec = np.zeros(e)
    cvec[-1] = -1.0
    return StackedProgram(G, h, cvec, lin.size, np.array(q, dtype=int)), y_p, N, a_norm


def gfo_stack(
    cones: ContactCones,
    E: np.ndarray,
    f0: np.ndarray,
    f_min: float | np.ndarray,
    f_max: float | np.ndarray,
    WE: np.ndarray | None,
    Wf0: np.ndarray | None,
    max_force: bool = False,
    tau: tuple | None = None,
    scale=None,
) -> StackedProgram:
    """The GFO programs of ``E`` (B, c, e) with ``f0`` (B, c) N.

    ``f_min``, ``f_max`` (N) a number or one per instance (B,) (all finite or all inf);
    ``scale`` (B, c) per-instance cone scales (see :func:`margin_stack`).
    ``WE`` (B, r, e) and ``Wf0`` (B, r) are the cost rows ``W E_s`` and ``W f0`` of a 2-norm cost
    (scaled ``W``); both None for finf. With ``max_force`` the program is instead
    ``min tau`` s.t. the cones, ``f_n >= f_min`` and ``||f_i|| <= tau`` for every contact (the
    least achievable largest contact force; ``f_max``, ``WE``, ``Wf0`` unused): a certified
    optimum above ``f_max`` proves the GFO with that ``f_max`` infeasible. ``tau`` =
    ``(J^T E (B, t, e), J^T f0 (B, t), tau_max (t,))`` of the ``t`` limited hand coordinates adds
    the orthant rows ``tau_max -+ J^T f >= 0`` (N·m); ``tau_max`` (t,) or (B, t).
    """
    B, c, e = E.shape
    k = cones.k
    nx = e + 1
    finf = WE is None and not max_force
    lo = np.asarray(f_min, dtype=float).reshape(-1, 1)  # (1 or B, 1)
    hi = np.asarray(f_max, dtype=float).reshape(-1, 1)
    has_f_max = bool(np.all(np.isfinite(hi))) or max_force
    lin, soc, q = _friction_rows(cones)
    TE = _scaled(cones, scale, E)
    Tf0 = _scaled(cones, scale, f0)
    Gs, hs = [], []

    def add(Gb, hb):
        Gs.append(Gb)
        hs.append(hb)

    zeros = lambda r: np.zeros((B, r, 1))  # noqa: E731
    ones = lambda r: np.ones((B, r, 1))  # noqa: E731
    # --- orthant ---
    add(np.concatenate([-TE[:, lin], zeros(lin.size)], axis=2), Tf0[:, lin])
    add(np.concatenate([-E[:, cones.normal], zeros(k)], axis=2), f0[:, cones.normal] - lo)
    if finf:
        add(np.concatenate([E, -ones(c)], axis=2), -f0)
        add(np.concatenate([-E, -ones(c)], axis=2), f0)
    n_tau = 0
    if tau is not None:
        JtE, Jtf0, lim = tau
        n_tau = JtE.shape[1]
        add(np.concatenate([JtE, zeros(n_tau)], axis=2), lim - Jtf0)  # tau_max - J^T f >= 0
        add(np.concatenate([-JtE, zeros(n_tau)], axis=2), lim + Jtf0)  # tau_max + J^T f >= 0
    l = lin.size + k + (2 * c if finf else 0) + 2 * n_tau
    # --- second-order cones ---
    add(np.concatenate([-TE[:, soc], zeros(soc.size)], axis=2), Tf0[:, soc])
    if has_f_max:
        for i in range(k):
            rows = cones.force_rows[cones.force_owner == i]
            Gb = np.zeros((B, 1 + rows.size, nx))
            Gb[:, 1:, :e] = -E[:, rows]
            if max_force:
                Gb[:, 0, e] = -1.0
            head = np.zeros((B, 1)) if max_force else np.broadcast_to(hi, (B, 1))
            hb = np.concatenate([head, f0[:, rows]], 1)
            add(Gb, hb)
            q.append(1 + rows.size)
    if not finf and not max_force:
        if WE is None or Wf0 is None:
            raise InputError("Wf0: expected the cost rows W f0 (B, r) with WE, got None")
        # ||W f0 + W E y||² = ||Q^T W f0 + R y||² + rho², W E = Q R: an SOC of e + 2 rows.
        Q, R = np.linalg.qr(WE)
        proj = np.einsum("bri,br->bi", Q, Wf0)
        rho = np.linalg.norm(Wf0 - np.einsum("bri,bi->br", Q, proj), axis=1)
        r = R.shape[1]
        Gb = np.zeros((B, 2 + r, nx))
        Gb[:, 0, e] = -1.0
        Gb[:, 2:, :e] = -R
        add(Gb, np.concatenate([np.zeros((B, 1)), rho[:, None], proj], axis=1))
        q.append(2 + r)
    cvec = np.zeros(nx)
    cvec[e] = 1.0
    return StackedProgram(
        np.concatenate(Gs, axis=1), np.concatenate(hs, axis=1), cvec, l, np.array(q, dtype=int)
    )
