"""The barrier quality (35) of a generation's force-closure grasps, Newton's iterations stacked.

:func:`~synergrasp.forces.barrier.solve_barrier` minimises ``V(y)`` (42) of one grasp by damped
Newton (:func:`~synergrasp.forces.barrier_minimize.newton_minimize`) from the phase-1 start:
about 8 iterations, each ``V``, its gradient and Hessian (and a line search of ``V`` values)
computed for one small problem in Python. :func:`generation_barriers` runs the same iteration
for every grasp of a generation whose ``V`` has the same structure (the same contact types: the
same terms of (36)-(38) over the same rows of ``f``), the stacked problems' ``V``, ``dV/dy``
and ``d²V/dy²`` (the formulas of :class:`~synergrasp.forces.barrier_function.BarrierFunction`
on arrays (m, ...)) and the candidates' Newton steps and Armijo line searches advanced in
lockstep, each with its own step length and stopping test (the decrement ``g^T H^-1 g / 2``
below ``1e-15 V``; ``1e-10 V`` when the line search finds no decrease). The start is each
grasp's phase-1 optimum, the phase-1 programs of one pattern solved together by the batched
interior-point method (:func:`feasible_starts`; Clarabel's
:func:`~synergrasp.forces.barrier_phase1.strictly_feasible_start` where it does not give a
strictly feasible start). A grasp whose Hessian needs the shifted solve, whose start is not
strictly feasible or whose problem is not force-closure by its structure gets ``None`` (the
per-candidate path scores it). The quality ``1/V(y*)`` and the forces ``f0 + E_s y*`` equal
the per-candidate ones to round-off (``tests/test_plan_analysis.py``: 1e-9).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..forces.barrier_function import EPS_DEFAULT, _phi, barrier_of
from ..forces.barrier_phase1 import phase1_programs, strictly_feasible_start
from ..forces.batch.ipm import CONVERGED, solve_cone_batch
from ..forces.cones import NONNEG
from ..forces.conic import SolverCache
from ..forces.problem import ForceProblem
from .quality import Score

#: newton_minimize's budget and tolerance.
MAX_ITER, TOL = 200, 1e-15


def generation_barriers(problems: Sequence[ForceProblem], cache: SolverCache) -> list:
    """The barrier :class:`~.quality.Score` of each problem (module docstring), ``None``
    where the per-candidate path must score it."""
    out: list = [None] * len(problems)
    groups: dict[tuple, list] = {}
    todo = [
        (i, barrier_of(p, EPS_DEFAULT))
        for i, p in enumerate(problems)
        if p.structural_reason() is None
    ]
    for (i, B), (y0, s) in zip(todo, feasible_starts([B for _, B in todo], cache), strict=True):
        if y0 is None or s is None or s <= 0.0:
            continue
        # one stack per pattern and parameter set: _Stack takes eps, f_min and the cone terms
        # (mu, mu_t, f_max) from its first member
        key = (B.cones.types, B.e, B.cones.mu, B.cones.mu_t, B.f_min, B.f_max, B.eps)
        groups.setdefault(key, []).append((i, B, np.asarray(y0, float)))
    for members in groups.values():
        stack = _Stack([B for _, B, _ in members])
        Y, ok = _newton(stack, np.array([y for _, _, y in members]))
        for (i, B, _), y, good in zip(members, Y, ok, strict=True):
            if good:
                V = B.value(y)
                out[i] = Score(float(1.0 / V), "", B.forces(y))
    return out


def feasible_starts(Bs: Sequence, cache: SolverCache) -> list[tuple]:
    """A strictly feasible start ``(y0, s*)`` of each barrier function (``s* > 0``: every psi
    ``<= -s*`` at ``y0``), or ``strictly_feasible_start``'s answer ``(y0, s*)``.

    The phase-1 programs (:func:`~synergrasp.forces.barrier_phase1.phase1_program`: maximise
    ``s`` with every psi ``<= -s``) of barriers of one shape are solved together by the
    batched interior-point method (:func:`~synergrasp.forces.batch.ipm.solve_cone_batch`, its
    rows reordered orthant first); a start is kept where the method converged with ``s* >``
    :data:`S_MIN` and every psi of ``V`` is strictly negative at it (checked on ``y0``
    itself). The others go to Clarabel's ``strictly_feasible_start``, as before. Any strictly
    feasible start will do: ``V`` is strictly convex where every psi < 0, so Newton's method
    reaches the one minimiser from either (the qualities agree with Clarabel's start to
    round-off, ``tests/test_plan_analysis.py``)."""
    out: list = [None] * len(Bs)
    programs = _programs(Bs)
    groups: dict[tuple, list[int]] = {}
    for i, (B, prog) in enumerate(zip(Bs, programs, strict=True)):
        groups.setdefault((B.e, tuple(prog[3])), []).append(i)  # one shape and cone list
    for idx in groups.values():
        progs = [programs[i] for i in idx]
        q, _, _, blocks = progs[0]
        at = np.cumsum([0] + [size for _, size in blocks])
        nonneg = [
            r
            for (kind, size), a in zip(blocks, at, strict=False)
            if kind == NONNEG
            for r in range(a, a + size)
        ]
        socs = [(a, size) for (kind, size), a in zip(blocks, at, strict=False) if kind != NONNEG]
        order = np.array(nonneg + [r for a, size in socs for r in range(a, a + size)], int)
        G = np.array([A[order] for _, A, _, _ in progs])
        h = np.array([b[order] for _, _, b, _ in progs])
        x, _, _, status, _ = solve_cone_batch(G, h, q, len(nonneg), [size for _, size in socs])
        for j, i in enumerate(idx):
            B, e = Bs[i], Bs[i].e
            y0, s = x[j, :e].copy(), float(x[j, e])
            if status[j] == CONVERGED and s > S_MIN and _strict(B, y0):
                out[i] = (y0, s)
            else:
                y0, s, _ = strictly_feasible_start(B, cache)
                out[i] = (y0, s)
    return out


def _programs(Bs: Sequence) -> list[tuple]:
    """:func:`~synergrasp.forces.barrier_phase1.phase1_program` of each barrier function,
    built together for those of one structure (contact types, ``mu``, ``mu_t``, ``f_min``,
    ``f_max``: :func:`~synergrasp.forces.barrier_phase1.phase1_programs`, the same
    programs bit for bit)."""
    out: list = [None] * len(Bs)
    groups: dict[tuple, list[int]] = {}
    for i, B in enumerate(Bs):
        c = B.cones
        groups.setdefault((B.e, c.types, c.mu, c.mu_t, B.f_min, B.f_max), []).append(i)
    for idx in groups.values():
        q, A, b, blocks = phase1_programs([Bs[i] for i in idx])
        for j, i in enumerate(idx):
            out[i] = (q, A[j], b[j], blocks)
    return out


#: Least phase-1 margin (N) of a start taken from the batched method.
S_MIN = 1e-6


def _strict(B, y) -> bool:
    """Whether every psi of ``B`` is strictly negative at ``y``."""
    return all(float(np.max(v)) < 0.0 for v in B.psi(y).values() if v.size)


class _Stack:
    """``V``, ``dV/dy`` and ``d²V/dy²`` of m barrier functions of one structure, stacked."""

    def __init__(self, Bs):
        B0 = Bs[0]
        self.eps, self.f_min = B0.eps, B0.f_min
        self.normal = B0.cones.normal
        self.E = np.array([B.E_s for B in Bs])  # (m, c, e)
        self.f0 = np.array([B.f0 for B in Bs])  # (m, c)
        self.terms = [T for T in (B0._fric, B0._max) if T.rows.size]
        self.En = self.E[:, self.normal]
        self.rows = [(T.scale[:, None] * self.E[:, T.rows], self.E[:, T.lin]) for T in self.terms]

    def _norm(self, T, F):
        v = T.scale * F[:, T.rows]
        nrm = np.sqrt(np.add.reduceat(v * v, T.starts, axis=1))
        return v, nrm, T.alpha * nrm + T.gamma * F[:, T.lin] + T.delta

    def value(self, Y, sel) -> np.ndarray:
        """``V`` (k,) of the members ``sel`` at ``Y`` (k, e)."""
        F = self.f0[sel] + (self.E[sel] @ Y[..., None])[..., 0]
        psi = [self.f_min - F[:, self.normal]] + [self._norm(T, F)[2] for T in self.terms]
        return _phi(np.concatenate(psi, 1), self.eps)[0].sum(1)

    def vgh(self, Y, sel):
        """``(V (k,), g (k, e), H (k, e, e))`` of the members ``sel`` at ``Y`` (k, e)."""
        return self._vgh(Y, sel, False)[1:]

    def trial(self, Y, sel):
        """:meth:`value` and :meth:`vgh` of the members ``sel`` at ``Y`` (k, e) in one pass:
        ``(value's V (k,), V, g, H)``, each bit for bit what its own call gives (the same
        psi, each sum taken as that call takes it)."""
        return self._vgh(Y, sel, True)

    def _vgh(self, Y, sel, value: bool):
        F = self.f0[sel] + (self.E[sel] @ Y[..., None])[..., 0]
        En = self.En[sel]
        psis = [self.f_min - F[:, self.normal]]
        v, d1, d2 = _phi(psis[0], self.eps)
        V = v.sum(1)
        EnT = En.transpose(0, 2, 1)
        g = -(EnT @ d1[..., None])[..., 0]
        H = (EnT * d2[:, None, :]) @ En
        for T, (Brow, E_lin) in zip(self.terms, self.rows, strict=True):
            Brow, E_lin = Brow[sel], E_lin[sel]
            vv, nrm, psi = self._norm(T, F)
            psis.append(psi)
            v, d1, d2 = _phi(psi, self.eps)
            V = V + v.sum(1)
            inv = 1.0 / np.maximum(nrm, 1e-300)
            a = np.add.reduceat((vv * inv[:, T.owner])[..., None] * Brow, T.starts, axis=1)
            G = T.alpha[:, None] * a
            if T.gamma != 0.0:
                G = G + T.gamma * E_lin
            GT, aT, BT = G.transpose(0, 2, 1), a.transpose(0, 2, 1), Brow.transpose(0, 2, 1)
            g = g + (GT @ d1[..., None])[..., 0]
            cw = d1 * T.alpha * inv
            H = H + (GT * d2[:, None, :]) @ G + (BT * cw[:, None, T.owner]) @ Brow
            H = H - (aT * cw[:, None, :]) @ a
        Vv = _phi(np.concatenate(psis, 1), self.eps)[0].sum(1) if value else None
        return Vv, V, g, H


def _newton(S: _Stack, Y):
    """Damped Newton with Armijo backtracking (``newton_minimize``) for all members at once:
    the minimisers (m, e) and whether each ended as ``newton_minimize`` would without the
    shifted solve (False: leave it to the per-candidate path)."""
    m = len(Y)
    ok = np.ones(m, bool)
    live = np.arange(m)
    V, g, H = S.vgh(Y, live)
    V, g, H = V.copy(), g.copy(), H.copy()
    for _ in range(MAX_ITER):
        if not len(live):
            break
        gl, Hl, Vl = g[live], H[live], V[live]
        zero = ~np.any(gl != 0, axis=1)
        try:
            d = -np.linalg.solve(Hl, gl[..., None])[..., 0]
        except np.linalg.LinAlgError:
            ok[live] = False  # a singular Hessian: the per-candidate path's shifted solve
            break
        gd = (gl * d).sum(1)
        shift = ~zero & ~(gd < 0.0)
        ok[live[shift]] = False
        dec = -gd / 2.0
        done = zero | shift | (dec <= TOL * np.abs(Vl))
        keep = ~done
        live, d, dec, Vl = live[keep], d[keep], dec[keep], Vl[keep]
        t = np.ones(len(live))
        Ynew = Y[live].copy()
        searching = np.ones(len(live), bool)
        stuck = np.zeros(len(live), bool)
        # the first trial (t = 1, every member) also takes the derivatives there: if every
        # member accepts it, they are the next iteration's, computed on the same members and
        # points as the call below would be (_phi's branch is taken over the whole call)
        first = None
        while searching.any():
            s = np.flatnonzero(searching)
            Yt = Y[live[s]] + t[s, None] * d[s]
            if first is None and len(s):
                first = S.trial(Yt, live[s])
                Vt = first[0]
            else:
                Vt = S.value(Yt, live[s])
            acc = Vt <= Vl[s] - 2e-4 * t[s] * dec[s]
            if len(s) == len(live) and not acc.all():
                first = ()  # not every member at t = 1: the derivatives computed below
            Ynew[s[acc]] = Yt[acc]
            t[s[~acc]] *= 0.5
            lost = ~acc & (t[s] < 1e-10)  # no decrease: newton_minimize stops at y
            stuck[s[lost]] = True
            searching[s[acc | lost]] = False
        live = live[~stuck]
        Y[live] = Ynew[~stuck]
        if len(live):
            V[live], g[live], H[live] = first[1:] if first else S.vgh(Y[live], live)
    return Y, ok
