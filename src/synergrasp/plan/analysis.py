"""A generation's closed grasps analysed together: stacked models, batched force closure.

:func:`generation_problems` builds the :class:`~synergrasp.forces.problem.ForceProblem` of every
closed candidate of a generation (the grasp model with the first k synergies: ``E_s``,
``rank_G``, ``f0``, ``J``, ``S``) by the stacked builder
:func:`~synergrasp.model.batch.build_grasps` instead of one :class:`~synergrasp.model.grasp.Grasp`
model each: the candidates' contacts differ (links, points, frames) but those with the same
contact types are one stack, the kinematics of all their postures one call, each instance with
its own links' joint masks.
What it gives equals ``force_problem(grasp, first=k)`` of each candidate's grasp to round-off
(``tests/test_plan_analysis.py``): G (43)-(46), J (48)-(52), K (6) and E_s (12)-(13) by the
formulas of :func:`~synergrasp.model.batch.build_postures`, ``rank_G`` and ``G_K^R`` (11) by
the rank rule of :mod:`synergrasp.linalg`.

:func:`generation_closures` decides force closure (Definition 1) of those problems with the
batched, certified interior-point path (:func:`synergrasp.forces.batch.solve_closure_batch`,
statuses identical to the Clarabel path), grouped by contact types and ``rank_G``. A candidate
the batch proves *not* force-closure keeps the batch's margin (its certified lower bound
``t_lo``, within ``BRACKET_TOL`` = 1e-8 of ``t*``; it only grades the rejected candidate's loss).
A force-closure candidate is solved again by the Clarabel path, :func:`~synergrasp.forces.
closure.solve_closure`, so that its reported margin (a quality, and the value a grasp file
re-evaluates to) is the per-candidate one to the 1e-9 the planner's files promise; so is every
candidate the batch does not decide.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from ..forces.batch import solve_closure_batch
from ..forces.batch.solve import BATCHED
from ..forces.closure import ClosureResult, solve_closure
from ..forces.cones import contact_cones
from ..forces.conic import SolverCache
from ..forces.problem import ForceProblem
from ..forces.status import Status
from ..linalg import RankTol, stacked_ranks
from ..model._threads import blas_single_thread
from ..model.batch import build_grasps
from ..model.grasp import Grasp


def generation_problems(grasps: Sequence[Grasp], k: int) -> list[ForceProblem]:
    """``force_problem(g, first=k)`` of every grasp (one hand, one template: stiffness,
    synergies, limits shared; own posture, contacts, centre and ``w_E``), by stacks of the
    grasps with the same contact types (module docstring)."""
    out: list[ForceProblem | None] = [None] * len(grasps)
    groups: dict[tuple, list[int]] = {}
    for i, g in enumerate(grasps):
        groups.setdefault(tuple(c.type for c in g.contacts), []).append(i)
    for idx in groups.values():
        for i, p in zip(idx, _stack([grasps[i] for i in idx], k), strict=True):
            out[i] = p
    return cast(list[ForceProblem], out)


def _stack(grasps: list[Grasp], k: int) -> list[ForceProblem]:
    """The problems of grasps with the same contact types: their models by
    :func:`~synergrasp.model.batch.build_grasps` (with the first k synergies), ``rank_G`` by the
    rank rule, ``f0 = G_K^R w_E`` (11) from the builder's factor of K."""
    g0 = grasps[0]
    S = g0.synergy_matrix(first=k)  # (n, k)
    tol = RankTol()
    with blas_single_thread():
        m = build_grasps(grasps, S, tol)
        rank_G = stacked_ranks(np.linalg.svd(m.G, compute_uv=False), tol)
        f0 = _particular(m.G, m.W, np.array([g.w_E for g in grasps]), tol)  # (B, c) N
    cones = contact_cones(m.types, g0.mu, g0.mu_t)
    tau_max = getattr(g0, "tau_max", None)
    return [
        ForceProblem(
            cones,
            m.basis(b).copy(),
            int(rank_G[b]),
            f0[b],
            g0.f_min,
            g0.f_max,
            m.J[b],
            S,
            tau_max,
        )
        for b in range(len(grasps))
    ]


def _particular(G, W, w_E, tol: RankTol) -> np.ndarray:
    """``f0 = G_K^R w_E = W (G W)^+ w_E`` (B, c) N (11), for a square factor W (B, c, c) of K
    (``K = W W^T``: any such factor gives ``G_K^R``, as
    :func:`~synergrasp.model.subspaces.weighted_pseudoinverse`'s Cholesky factor does), the
    pseudoinverse cut by the rank rule of :func:`~synergrasp.linalg.pinv`."""
    U, sv, Vt = np.linalg.svd(G @ W, full_matrices=False)  # (B, 6, 6), (B, 6), (B, 6, c)
    keep = np.arange(sv.shape[1]) < stacked_ranks(sv, tol)[:, None]
    coef = np.where(keep, np.einsum("bij,bi->bj", U, w_E) / np.where(keep, sv, 1.0), 0.0)
    return np.einsum("bcd,bd->bc", W, np.einsum("bjc,bj->bc", Vt, coef))


def generation_closures(
    problems: Sequence[ForceProblem], cache: SolverCache
) -> list[ClosureResult]:
    """Force closure of every problem: batched where the certificates decide *not*
    force-closure, the Clarabel path (``solve_closure(p, cache)``) otherwise (module
    docstring). Statuses are those of the Clarabel path."""
    out: list[ClosureResult | None] = [None] * len(problems)
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(problems):
        if p.structural_reason() is None:
            groups.setdefault((p.cones.types, p.rank_G), []).append(i)
    for idx in groups.values():
        res = solve_closure_batch([problems[i] for i in idx])
        for j, i in enumerate(idx):
            if res.solver[j] == BATCHED and res.status[j] == Status.NOT_FORCE_CLOSURE.value:
                out[i] = _not_closure(problems[i], float(res.margin[j]), int(res.iterations[j]))
    return [solve_closure(p, cache) if r is None else r for p, r in zip(problems, out, strict=True)]


def _not_closure(p: ForceProblem, t: float, iterations: int) -> ClosureResult:
    """The batch's certified NOT_FORCE_CLOSURE, with the Clarabel path's reason."""
    from ..forces.closure import MARGIN_TOL

    reason = (
        f"margin {t:.3g} <= {MARGIN_TOL:g}: no controllable internal force lies strictly "
        "inside every friction cone"
    )
    none = (None, None, None, None, None)
    return ClosureResult(
        Status.NOT_FORCE_CLOSURE,
        reason,
        t,
        *none,
        p.rank_G,
        p.e,
        solver_status="batched interior point (certified)",
        iterations=iterations,
    )
