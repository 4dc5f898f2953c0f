"""The ||f||_2 force optimisation (34) in the block-sparse coordinates of the stiffness model.

The dense programs (:mod:`.gfo_program`, :mod:`.batch.single`) solve in the internal-force
coordinates ``y`` of ``f = f0 + E_s y``: ``E_s`` (c, e_s) is an orthonormal basis, so every cone
row is dense in ``y`` and a Newton step costs ``~ c e_s² + e_s³`` (``e_s`` grows with ``c``).
This module writes the same program in variables whose rows are local to one finger.

By (12)-(13), ``range(E_s) = range(F_s)``, ``F_s = (I - G_K^R G) K J S`` with
``G_K^R = K G^T (G K G^T)^-1`` (rank G = 6). Writing ``w = -(G K G^T)^-1 G K J S z``::

    range(E_s) = { K (J S z + G^T w)  :  G K (J S z + G^T w) = 0 }

(``f = K (J S z + G^T w)`` with ``G f = 0`` gives ``w`` back, and ``f = F_s z``). So, with
``x = (z, w)`` and ``M = [K J', K G^T]`` (c, n' + 6)::

    f = f0 + M x,     G M x = 0    (6 equality rows)

where ``J' = J`` when ``S`` is square (all synergies: ``range(J S) = range(J)`` for an
invertible ``S``; for a singular one the set contains ``range(E_s)``, see :func:`force_map`)
and ``J' = J S`` otherwise. ``K = (C_s + J C_q J^T)^-1`` (6) is block-diagonal by finger when
the compliances are (``J C_q J^T`` couples only the contacts of one finger), ``J`` is
block-sparse by finger, so a contact's rows involve only its finger's coordinates and ``w``:
the program's KKT matrix is a block arrow (fingers, then ``w``), which a sparse LDL factors
in time linear in the number of fingers. Clarabel's (its AMD ordering finds the arrow; the
pattern is the exact zeros of ``M``) is the solver: the QP::

    minimise ½ ||f0 + M x||²        (P = M^T M: block arrow; q = M^T f0)
    s.t.  G M x = 0                                 (zero cone, 6 rows)
          u_i = T_i (f0 + M x) in its cone          (the dense program's cone rows)
          f_n,i - f_min >= 0                        (k rows)

The columns of ``M`` are scaled to unit norm (an exact change of variables; ``K G^T``'s force
and moment columns differ by the lever arms) and zero columns dropped (joints no contact
depends on). ``M`` may have a null space (more ``z`` than ``e_s``, e.g. a finger whose joints
outnumber its contact's components, or an object motion the fingers can follow, ``G^T w`` in
``range(J')``): ``x`` is then not unique, ``f`` is (the cost is strictly convex in ``f``);
Clarabel's regularised KKT needs no full column rank.

Results (:func:`solve_structured`): a ``Solved`` program is OPTIMAL with ``y = E_s^T (f - f0)``
(orthonormal ``E_s``) after checking that ``f - f0`` lies in ``range(E_s)`` to
:data:`RANGE_TOL` (``E_s`` is the numerical range, with a rank tolerance; a force outside it
sends the problem to the dense path); the duals of the cone and ``f_min`` rows are those of the
dense program's rows, in its layout. A primal-infeasible program is infeasible in the dense
form too (its feasible set contains the dense one's); its status, NOT_FORCE_CLOSURE or
INFEASIBLE, comes from the closure test, as on the dense path. Anything else (AlmostSolved, a
numerical failure), a cost other than f2, an ``f_max`` bound, torque limits, a problem without
its model: None, for the dense path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .cones import NONNEG, ZERO
from .conic import DEFAULT_CACHE, ConicPattern, ConicSolution, SolverCache
from .force_optimum import ForceOptimum
from .gfo_program import Cost, gfo_plan
from .problem import ForceProblem
from .status import Status

#: Largest ``||f - f0 - E_s E_s^T (f - f0)|| / max(1, ||f||)`` of an accepted optimum: the
#: structured force must lie in the dense program's ``range(E_s)`` (Clarabel's feasibility
#: tolerance is 1e-8; a direction ``E_s`` dropped by its rank tolerance shows far above it).
RANGE_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class StructuredProgram:
    """The program of one problem (see the module doc), Clarabel's form ``A x + s = b``.

    ``M`` (c, nv): the force map of the scaled variables, ``f = f0 + M x``; ``P`` (nv, nv)
    ``= M^T M``, ``q`` (nv,), ``A`` (6 + c + k, nv), ``b`` (6 + c + k,); ``blocks`` the cones
    (zero cone 6, the contacts' cones, nonnegative k); ``key`` the sparsity pattern (for the
    reused solver).
    """

    M: np.ndarray
    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    blocks: tuple
    key: tuple


def force_map(G: np.ndarray, J: np.ndarray, K: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``M = [K J', K G^T]`` (c, n' + 6) with ``J' = J`` for a square ``S`` (n, n), else
    ``J S``; each column scaled to unit norm, zero columns dropped (N per unit coordinate,
    contact frames). ``range`` of ``M`` restricted to ``G M x = 0`` is ``range(E_s)`` when
    ``S`` is invertible (see the module doc); for a singular square ``S`` it contains
    ``range(E_s)`` (``range(J S)`` within ``range(J)``), which :func:`solve_structured`'s
    range check and infeasibility rule allow for."""
    n, s = S.shape
    M = K @ np.hstack([J if n == s else J @ S, G.T])
    norms = np.sqrt(np.einsum("ij,ij->j", M, M))
    keep = norms > 0.0
    return M[:, keep] / norms[keep] if not keep.all() else M / norms


def structured_program(problem: ForceProblem) -> StructuredProgram | None:
    """The block-sparse ||f||_2 program of ``problem`` (None without its model, with ``f_max``
    or torque limits)."""
    model = problem.model
    if model is None or problem.has_f_max or problem.tau_rows:
        return None
    cones, f0 = problem.cones, problem.f0
    c, k = cones.c, cones.k
    M = force_map(model.G, model.J, model.K, model.S)
    nv = M.shape[1]
    A = np.empty((6 + c + k, nv))
    A[:6] = model.G @ M
    A[6 : 6 + c] = -(cones.scale[:, None] * M[cones.perm])
    A[6 + c :] = -M[cones.normal]
    b = np.empty(6 + c + k)
    b[:6] = 0.0
    b[6 : 6 + c] = cones.scale * f0[cones.perm]
    b[6 + c :] = f0[cones.normal] - problem.f_min
    blocks = ((ZERO, 6), *cones.cone_blocks(), (NONNEG, k))
    P = M.T @ M
    mask = np.packbits(M != 0.0).tobytes()  # A's and P's patterns follow from M's
    key = ("structured-f2", blocks, M.shape, mask)
    return StructuredProgram(M, P, M.T @ f0, A, b, blocks, key)


def _pattern(prog: StructuredProgram, blocks: list) -> ConicPattern:
    """The structural pattern of ``prog``'s family (the nonzeros of ``M``): the balance rows
    ``G M`` dense, each cone and ``f_min`` row the pattern of its row of ``M``, ``P = M^T M``
    nonzero where two columns of ``M`` share a row."""
    nz = prog.M != 0.0
    c = nz.shape[0]
    rows = prog.A.shape[0]
    mask_A = np.ones((rows, nz.shape[1]), dtype=bool)
    mask_A[6 : 6 + c] = prog.A[6 : 6 + c] != 0.0
    mask_A[6 + c :] = prog.A[6 + c :] != 0.0
    mask_P = (nz.T.astype(float) @ nz.astype(float)) > 0.0
    return ConicPattern(mask_A, blocks, mask_P, equilibrate=True)


def solve_program(prog: StructuredProgram, cache: SolverCache) -> ConicSolution:
    """Clarabel's solution of ``prog`` (``x`` the scaled variables, ``f = f0 + M x``; ``z`` its
    duals, the balance rows first), on the reused solver of its pattern in ``cache`` (the
    retry policy of :mod:`.conic`)."""
    blocks = list(prog.blocks)
    return cache.get(prog.key, lambda: _pattern(prog, blocks)).solve(prog.q, prog.A, prog.b, prog.P)


def solve_structured(
    problem: ForceProblem, cost: Cost | str = Cost.F2, cache: SolverCache | None = None
) -> ForceOptimum | None:
    """The ||f||_2 GFO of ``problem`` (structurally possible: rank G = 6, e_s >= 1) on the
    block-sparse program, or None for the dense path (see the module doc)."""
    from .optimize import _infeasible, _optimum  # optimize imports this module lazily

    cost = Cost.parse(cost)
    if cost is not Cost.F2:
        return None
    prog = structured_program(problem)
    if prog is None:
        return None
    cache = DEFAULT_CACHE if cache is None else cache
    sol = solve_program(prog, cache)
    info: dict[str, Any] = dict(
        solver_status=sol.status,
        iterations=sol.iterations,
        solve_time=sol.solve_time,
        solver_attempt=sol.attempt,
        method="structured",
    )
    if sol.status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        # the structured feasible set contains the dense one: the dense GFO is infeasible too
        return _infeasible(problem, cost, cache, info)
    if sol.status != "Solved":
        return None
    d = prog.M @ sol.x  # f - f0
    y = problem.E_s.T @ d
    f = problem.f0 + d
    if np.linalg.norm(d - problem.E_s @ y) > RANGE_TOL * max(1.0, math.sqrt(float(f @ f))):
        return None
    plan = gfo_plan(cost, problem.cones, problem.e, False, ())
    return _optimum(problem, cost, plan, Status.OPTIMAL, y, sol.z[6:], None, info)


def structured_margin(problem: ForceProblem, cache: SolverCache | None = None):
    """The closure margin (Definition 1, the margin program of :mod:`.closure`) in the
    block-sparse coordinates: ``max t`` over ``(x, t)`` with ``f = M x``, ``G M x = 0``,
    ``sum_i f_n,i = 1`` (equality rows) and every contact's cone with ``f_n`` replaced by
    ``f_n - t``. Its optimum ``t*`` is the dense program's (the margin is a property of the
    force set ``range(E_s)``, not of its coordinates; with ``range(E_s)`` as
    :func:`force_map`'s). Returns ``(Clarabel status, t*)`` (``t*`` None without a solution),
    or None without the model. A measurement of what the closure test would cost in these
    coordinates (``benchmarks/bench_solve_growth.py``); the statuses of the force optimisation
    come from the dense closure test (the module doc)."""
    model = problem.model
    if model is None:
        return None
    cones = problem.cones
    c = cones.c
    M = force_map(model.G, model.J, model.K, model.S)
    nv = M.shape[1]
    A = np.zeros((7 + c, nv + 1))
    A[:6, :nv] = model.G @ M
    A[6, :nv] = M[cones.normal].sum(axis=0)
    A[7:, :nv] = -(cones.scale[:, None] * M[cones.perm])
    A[7 + cones.offsets[:-1], nv] = 1.0
    b = np.zeros(7 + c)
    b[6] = 1.0
    q = np.zeros(nv + 1)
    q[nv] = -1.0
    blocks = [(ZERO, 7), *cones.cone_blocks()]
    key = ("structured-margin", tuple(blocks), M.shape, np.packbits(M != 0.0).tobytes())
    mask = A != 0.0
    mask[:7, :nv] = True
    cache = DEFAULT_CACHE if cache is None else cache
    solver = cache.get(key, lambda: ConicPattern(mask, blocks, equilibrate=True))
    sol = solver.solve(q, A, b)
    return sol.status, (float(sol.x[nv]) if sol.solved else None)


__all__ = [
    "RANGE_TOL",
    "StructuredProgram",
    "force_map",
    "solve_program",
    "solve_structured",
    "structured_margin",
    "structured_program",
]
