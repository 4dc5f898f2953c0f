"""Phase 1 of the barrier minimisation: a strictly feasible start (Clarabel).

Maximise ``s`` over ``(y, s)`` with every psi of :mod:`synergrasp.forces.barrier_function`
``<= -s``; ``s* > 0`` means the optimum ``y`` is strictly feasible (every constraint of V
strictly met), ``s* <= 0`` that no strictly feasible ``y`` exists.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .barrier_function import BarrierFunction
from .cones import NONNEG, SOC
from .conic import DEFAULT_CACHE, ConicPattern, SolverCache


def _unit(B: BarrierFunction) -> BarrierFunction:
    """``B`` with ``E_s`` all ones: every entry of A that can be nonzero is (E_s may hold exact
    zeros), for the sparsity pattern."""
    return replace(B, problem=replace(B.problem, E_s=np.ones_like(B.E_s)))


def _phase1_blocks(B: BarrierFunction):
    blocks = [(SOC, 1 + B._fric.rows[B._fric.owner == j].size) for j in range(len(B._fric.alpha))]
    blocks.append((NONNEG, B.cones.k))
    blocks += [(SOC, 1 + B._max.rows[B._max.owner == j].size) for j in range(B.cones.k)]
    return blocks


def phase1_program(B: BarrierFunction):
    """``(q, A, b, blocks)`` of: maximise ``s`` over ``(y, s)`` with every psi <= -s.

    Rows: per friction contact the SOC ``((f_n - s)/alpha, scale * f_i)``; ``f_n - f_min - s >= 0``
    (k rows); per contact the SOC ``(f_max - s, f_i)``.
    """
    q, A, b, blocks = phase1_programs([B])
    return q, A[0], b[0], blocks


def phase1_programs(Bs):
    """:func:`phase1_program` of every barrier function of ``Bs`` at once: ``(q, A (G, m,
    e + 1), b (G, m), blocks)``. The functions share one structure (the cones' contact types,
    ``mu``, ``mu_t``, ``f_min``, ``f_max``: one row layout and one set of weights, taken from
    the first) and differ in ``E_s`` and ``f0``; each row is the same operation on the same
    values as one function's rows built one at a time (tests/test_barrier_phase1_batch.py), so
    ``A[i]``, ``b[i]`` are its program bit for bit; :func:`phase1_program` is this for one."""
    B0 = Bs[0]
    e, blocks = B0.e, _phase1_blocks(B0)
    m = sum(size for _, size in blocks)
    div, mul, neg, tail, heads, col = [], [], [], [], [], np.zeros(m)
    r, T = 0, B0._fric
    for j, al in enumerate(T.alpha):  # the rows of phase1_program, in its order
        rows = T.rows[T.owner == j]
        div.append((r, T.lin[j], al))
        col[r] = 1.0 / al
        scale = T.scale[T.owner == j]
        mul += [(r + 1 + i, f, w) for i, (f, w) in enumerate(zip(rows, scale, strict=True))]
        r += 1 + rows.size
    nrm = B0.cones.normal
    neg += [(r + i, f, 1.0) for i, f in enumerate(nrm)]
    col[r : r + nrm.size] = 1.0
    r += nrm.size
    T = B0._max
    for j in range(B0.cones.k):
        rows = T.rows[T.owner == j]
        heads.append(r)
        col[r] = 1.0
        tail += [(r + 1 + i, f, 1.0) for i, f in enumerate(rows)]
        r += 1 + rows.size
    E = np.array([B.E_s for B in Bs])  # (G, c, e)
    f0 = np.array([B.f0 for B in Bs])  # (G, c)
    A, b = np.zeros((len(Bs), m, e + 1)), np.zeros((len(Bs), m))
    for rows_, op in ((div, "div"), (mul, "mul"), (neg, "neg"), (tail, "tail")):
        if not rows_:
            continue
        at, src, w = (np.array(v) for v in zip(*rows_, strict=True))
        if op == "div":  # -E[n] / al, f0[n] / al
            A[:, at, :e] = -E[:, src] / w[:, None]
            b[:, at] = f0[:, src] / w
        elif op == "mul":  # -(scale E[rows]), scale f0[rows]
            A[:, at, :e] = -(w[:, None] * E[:, src])
            b[:, at] = w * f0[:, src]
        else:  # -E[rows]; f0[nrm] - f_min, f0[rows]
            A[:, at, :e] = -E[:, src]
            b[:, at] = f0[:, src] - B0.f_min if op == "neg" else f0[:, src]
    b[:, heads] = B0.f_max
    A[:, :, e] = col
    q = np.zeros(e + 1)
    q[e] = -1.0
    return q, A, b, blocks


def strictly_feasible_start(B: BarrierFunction, cache: SolverCache | None = None):
    """``(y0, s*, solver_status)``: the phase-1 optimum, every psi <= -s* at ``y0``.

    ``s* > 0`` means ``y0`` is strictly feasible; ``s* <= 0`` that no strictly feasible ``y``
    exists. ``y0`` is None if the solve failed.
    """
    cache = DEFAULT_CACHE if cache is None else cache
    q, A, b, blocks = phase1_program(B)
    key = ("phase1", B.cones.pattern, B.e)
    # the pattern from unit data: every entry that can be nonzero is (E_s may hold exact zeros)
    solver = cache.get(key, lambda: ConicPattern(phase1_program(_unit(B))[1] != 0.0, blocks))
    sol = solver.solve(q, A, b)
    if not sol.solved:
        return None, None, sol.status
    return sol.x[: B.e].copy(), float(sol.x[B.e]), sol.status
