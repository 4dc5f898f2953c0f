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
    E, f0, e = B.E_s, B.f0, B.e
    blocks = _phase1_blocks(B)
    m = sum(size for _, size in blocks)
    A = np.zeros((m, e + 1))
    b = np.zeros(m)
    r = 0
    T = B._fric
    for j, al in enumerate(T.alpha):
        rows = T.rows[T.owner == j]
        scale = T.scale[T.owner == j]
        n = T.lin[j]
        A[r, :e] = -E[n] / al
        A[r, e] = 1.0 / al
        b[r] = f0[n] / al
        A[r + 1 : r + 1 + rows.size, :e] = -(scale[:, None] * E[rows])
        b[r + 1 : r + 1 + rows.size] = scale * f0[rows]
        r += 1 + rows.size
    nrm = B.cones.normal
    A[r : r + nrm.size, :e] = -E[nrm]
    A[r : r + nrm.size, e] = 1.0
    b[r : r + nrm.size] = f0[nrm] - B.f_min
    r += nrm.size
    T = B._max
    for j in range(B.cones.k):
        rows = T.rows[T.owner == j]
        A[r, e] = 1.0
        b[r] = B.f_max
        A[r + 1 : r + 1 + rows.size, :e] = -E[rows]
        b[r + 1 : r + 1 + rows.size] = f0[rows]
        r += 1 + rows.size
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
