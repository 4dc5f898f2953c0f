"""The planner's batched analysis of a generation equals the per-candidate one.

Two independent paths on seeded generations: the stacked models and batched closure of
:mod:`synergrasp.plan.analysis` against each candidate's own ``force_problem`` (the Grasp's
model) and Clarabel closure test (:meth:`PlanProblem.analyse`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")

from synergrasp.forces.closure import solve_closure
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.problem import force_problem
from synergrasp.plan.analysis import generation_closures, generation_problems
from synergrasp.plan.evaluate import close_generation, evaluate_batch
from synergrasp.plan.planner import make_problem

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"


@pytest.fixture(
    scope="module",
    params=[("barrier", "hard_finger"), ("f2", "hard_finger"), ("f2", "soft_finger")],
    ids=["barrier", "f2", "f2-soft"],
)
def problem(request):
    quality, contact_type = request.param
    p = make_problem(TEMPLATE, "sphere:r=0.035", 2, quality)[0]
    return replace(p, contact_type=contact_type)


def test_stacked_problems_equal_each_grasps_force_problem(problem):
    """E_s spans the same space (projectors to 1e-9), rank_G and e_s equal, f0, J, S equal
    to 1e-9 (relative to their size), for every closed candidate of two seeded generations
    (several contact counts among them)."""
    grasps = [
        ev.grasp
        for s in (0, 1)
        for ev in evaluate_batch(
            problem, np.random.default_rng(s).uniform(-1, 1, (16, problem.space.dim))
        )
        if ev.grasp is not None
    ]
    assert len({len(g.contacts) for g in grasps}) >= 2
    assert {t for g in grasps for t in g.contact_types} == {problem.contact_type}
    stacked = generation_problems(grasps, problem.k)
    for g, p in zip(grasps, stacked, strict=True):
        q = force_problem(g, first=problem.k)
        assert (p.rank_G, p.e, p.cones.types) == (q.rank_G, q.e, q.cones.types)
        np.testing.assert_allclose(p.E_s @ p.E_s.T, q.E_s @ q.E_s.T, rtol=0, atol=1e-9)
        np.testing.assert_allclose(p.f0, q.f0, rtol=0, atol=1e-9 * max(1.0, np.abs(q.f0).max()))
        np.testing.assert_allclose(p.J, q.J, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(p.S, q.S)
        assert (p.f_min, p.f_max) == (q.f_min, q.f_max)


def test_batched_closures_decide_as_clarabel(problem):
    """Statuses identical to the per-candidate Clarabel closure; margins to 1e-8 where the
    batch decided (not force-closure), equal where Clarabel solved (force-closure)."""
    grasps = [
        ev.grasp
        for ev in evaluate_batch(
            problem, np.random.default_rng(2).uniform(-1, 1, (24, problem.space.dim))
        )
        if ev.grasp is not None
    ]
    fps = generation_problems(grasps, problem.k)
    got = generation_closures(fps, SolverCache())
    statuses = set()
    for g, r in zip(grasps, got, strict=True):
        ref = solve_closure(force_problem(g, first=problem.k), SolverCache())
        assert r.status is ref.status and (r.rank_G, r.e_s) == (ref.rank_G, ref.e_s)
        statuses.add(r.status.value)
        if ref.margin is not None:
            tol = 1e-8 if r.solver_status.startswith("batched") else 1e-9
            assert r.margin == pytest.approx(ref.margin, abs=tol)
    assert statuses == {"force_closure", "not_force_closure"}


def test_a_generation_analysed_together_equals_each_candidate_analysed_alone(problem):
    """evaluate_batch (stacked models, batched closure) against PlanProblem.analyse (each
    candidate's Grasp model and Clarabel) on the same closings: statuses and reasons' stage
    identical, qualities and forces of accepted candidates to 1e-9, rejected losses to 1e-7."""
    U = np.random.default_rng(7).uniform(-1, 1, (24, problem.space.dim))
    batch = evaluate_batch(problem, U)
    objs, closings = close_generation(problem, U)
    accepted = 0
    for u, obj, cl, b in zip(U, objs, closings, batch, strict=True):
        a = problem.analyse(u, obj, cl, 0.0)
        assert a.status == b.status and (a.rank_G, a.e_s) == (b.rank_G, b.e_s)
        assert b.loss == pytest.approx(a.loss, rel=1e-9, abs=1e-7)
        if a.ok:
            accepted += 1
            assert b.quality == pytest.approx(a.quality, rel=1e-9)
            assert b.margin == pytest.approx(a.margin, rel=1e-9)
            np.testing.assert_allclose(b.f, a.f, rtol=0, atol=1e-7 * np.abs(a.f).max())
        elif a.status != "not_closure":
            assert a.reason == b.reason
    assert accepted >= 1 and any(ev.status == "not_closure" for ev in batch)


@pytest.mark.parametrize("contact_type", ["hard_finger", "soft_finger"])
def test_stacked_barrier_newton_equals_each_grasps_solve_barrier(contact_type):
    """generation_barriers (V's Newton stacked over a generation's force-closure grasps)
    against solve_barrier of each grasp's own problem: quality 1/V* to 1e-9, forces to 1e-7 of
    their largest; a problem that is not force-closure by its structure is left to the
    per-candidate path (None)."""
    from synergrasp.forces.barrier import solve_barrier
    from synergrasp.plan.barrier_batch import generation_barriers

    p = make_problem(TEMPLATE, "sphere:r=0.035", 2, "barrier")[0]
    p = replace(p, contact_type=contact_type)
    U = np.random.default_rng(8).uniform(-1, 1, (40, p.space.dim))
    grasps = [ev.grasp for ev in evaluate_batch(p, U) if ev.grasp is not None]
    fps = generation_problems(grasps, p.k)
    cache = SolverCache()
    fc = [
        fp for fp, c in zip(fps, generation_closures(fps, cache), strict=True) if c.is_force_closure
    ]
    assert len(fc) >= 3 and len({fp.cones.types for fp in fc}) >= 2  # several stacks
    scores = generation_barriers(fc, cache)
    for fp, sc in zip(fc, scores, strict=True):
        ref = solve_barrier(fp, cache=cache)
        assert sc is not None and ref.quality is not None
        assert sc.value == pytest.approx(ref.quality, rel=1e-9, abs=0)
        np.testing.assert_allclose(sc.f, ref.f, rtol=0, atol=1e-7 * np.abs(ref.f).max())
    # the same grasp with other limits in the same call: never stacked with the first (each
    # stack takes its limits and cone terms from its first member)
    f_max = fc[0].f_max * 3 if np.isfinite(fc[0].f_max) else 50.0
    mixed = [fc[0], replace(fc[0], f_max=f_max), replace(fc[0], f_min=2 * fc[0].f_min)]
    for fp, sc in zip(mixed, generation_barriers(mixed, cache), strict=True):
        ref = solve_barrier(fp, cache=cache)
        assert sc is not None and ref.quality is not None
        assert sc.value == pytest.approx(ref.quality, rel=1e-9, abs=0)
    assert len({sc.value for sc in generation_barriers(mixed, cache)}) == 3
    low = replace(fc[0], rank_G=5)  # the same grasp with a rank-deficient G: no solve
    assert low.structural_reason() is not None
    assert generation_barriers([low, fc[0]], cache)[0] is None


def test_batched_phase_one_starts_are_strictly_feasible_and_optimal():
    """feasible_starts (the phase-1 programs of a generation solved by the batched
    interior-point method): every start makes every psi of V strictly negative and its margin
    s* is Clarabel's optimum (strictly_feasible_start) to 1e-7 relative, over several
    contact-type stacks; a grasp without a strictly feasible force (f_min above f_max) gets
    Clarabel's answer itself (s* <= 0)."""
    from synergrasp.forces.barrier_function import EPS_DEFAULT, barrier_of
    from synergrasp.forces.barrier_phase1 import strictly_feasible_start
    from synergrasp.plan.barrier_batch import feasible_starts

    p = make_problem(TEMPLATE, "sphere:r=0.035", 2, "barrier")[0]
    U = np.random.default_rng(9).uniform(-1, 1, (48, p.space.dim))
    cache = SolverCache()
    Bs = []
    for contact_type in ("hard_finger", "soft_finger"):
        q = replace(p, contact_type=contact_type)
        grasps = [ev.grasp for ev in evaluate_batch(q, U) if ev.grasp is not None]
        fps = generation_problems(grasps, q.k)
        closures = generation_closures(fps, cache)
        fc = [fp for fp, c in zip(fps, closures, strict=True) if c.is_force_closure]
        Bs += [barrier_of(fp, EPS_DEFAULT) for fp in fc]
    assert len(Bs) >= 6 and len({B.cones.pattern for B in Bs}) >= 3
    bad = barrier_of(replace(fc[0], f_min=0.1, f_max=0.12), EPS_DEFAULT)  # cannot hold w_E
    starts = feasible_starts([*Bs, bad], cache)
    for B, (y0, s) in zip(Bs, starts[:-1], strict=True):
        ref_s = strictly_feasible_start(B, cache)[1]
        assert s == pytest.approx(ref_s, rel=1e-7) and s > 0
        assert max(float(np.max(v)) for v in B.psi(y0).values() if v.size) <= -s * (1 - 1e-7)
    y_bad, s_bad, _ = strictly_feasible_start(bad, cache)  # a reused Clarabel: to round-off
    assert s_bad < 0 and starts[-1][1] == pytest.approx(s_bad, rel=1e-9)
    np.testing.assert_allclose(starts[-1][0], y_bad, rtol=1e-7, atol=1e-9)
