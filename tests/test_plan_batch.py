"""The planner's batched evaluation: a generation at once gives each candidate's evaluation."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")

from synergrasp.objects.closing import close_hand
from synergrasp.plan.evaluate import evaluate_batch
from synergrasp.plan.planner import make_problem

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"


@pytest.fixture(scope="module")
def problem():
    return make_problem(TEMPLATE, "box:size=0.04x0.05x0.06,mass=0.1", 2, "f2")[0]


def test_a_generation_evaluates_as_each_candidate_alone(problem):
    rng = np.random.default_rng(3)
    U = rng.uniform(-1, 1, (6, problem.space.dim))
    batch = evaluate_batch(problem, U)
    assert sum(ev.ok for ev in batch) >= 1 and len({ev.status for ev in batch}) >= 2
    for u, b in zip(U, batch, strict=True):
        a = problem.evaluate(u)
        assert (a.status, a.reason, a.touched) == (b.status, b.reason, b.touched)
        if a.ok:
            assert b.quality == pytest.approx(a.quality, rel=1e-12)
            np.testing.assert_allclose(b.posture, a.posture, rtol=0, atol=1e-12)


def test_the_moved_object_equals_the_checked_one_and_closes_as_the_stepping(problem):
    """placed_object skips the checks of a rigid move: the same pose, centre and weight as the
    checked construction; and the planner's closing makes the stepping's decisions."""
    rng = np.random.default_rng(4)
    u = rng.uniform(-1, 1, problem.space.dim)
    dec = problem.space.decode(u)
    fast = problem.placed_object(dec.dp, dec.omega)
    checked = replace(problem.obj, geom=replace(problem.obj.geom, X_FG=fast.X_PO))
    np.testing.assert_array_equal(fast.centre, checked.centre)
    np.testing.assert_array_equal(fast.w_E(), checked.w_E())
    assert fast.w_E()[2] == pytest.approx(0.1 * 9.80665)
    assert problem.obj.X_PO is not fast.X_PO and not np.array_equal(problem.obj.X_PO, fast.X_PO)
    ev = problem.evaluate(u)
    if ev.status == "closing":
        return
    a = close_hand(
        problem.template.hand,
        problem.shapes,
        fast,
        problem.pre_shape(dec.sigma),
        problem.closing_direction(),
        problem.tolerance,
        problem.contact_type,
        step=problem.step,
        method="steps",
    )
    np.testing.assert_allclose(ev.posture, a.posture, rtol=0, atol=1e-12)
    assert ev.touched == a.touched


def test_the_candidate_grasp_is_the_checked_grasp(problem):
    """candidate_grasp (no construction checks) against dataclasses.replace (checked): every
    field, and the model built from them (G, J, K, E_s), equal."""
    from synergrasp.plan.evaluate import candidate_grasp

    rng = np.random.default_rng(5)
    ev = next(
        e
        for e in (problem.evaluate(u) for u in rng.uniform(-1, 1, (20, problem.space.dim)))
        if e.ok
    )
    t = problem.template
    changes = {
        "posture": ev.posture,
        "p_PE": ev.grasp.p_PE,
        "contacts": ev.contacts,
        "C_s": None,
        "w_E": ev.grasp.w_E,
        "name": "planned",
    }
    fast, checked = candidate_grasp(t, **changes), replace(t, **changes)
    assert fast.contacts == checked.contacts and fast.hand is checked.hand
    np.testing.assert_array_equal(fast.posture, checked.posture)
    for name in ("G", "J", "K", "S_full"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(checked, name))
    np.testing.assert_allclose(fast.internal_forces(2).E_s, checked.internal_forces(2).E_s)


def test_qualities_on_the_shared_problem_are_the_public_functions(problem):
    """The planner solves closure and quality on one ForceProblem: the barrier and f2 scores
    equal barrier_quality / optimize_forces of the grasp (to 1e-9: the planner reuses its
    solvers, so Clarabel's iterates differ in the last digits)."""
    from synergrasp import barrier_quality, force_closure, optimize_forces
    from synergrasp.plan.quality import get_quality

    rng = np.random.default_rng(6)
    ev = next(
        e
        for e in (problem.evaluate(u) for u in rng.uniform(-1, 1, (30, problem.space.dim)))
        if e.ok
    )
    g, k = ev.grasp, problem.k
    closure = force_closure(g, first=k)
    assert closure.margin == pytest.approx(ev.margin, rel=1e-9)
    f2 = get_quality("f2").score(g, k, closure, None)
    assert f2.value == pytest.approx(ev.quality, rel=1e-9)
    assert f2.value == pytest.approx(optimize_forces(g, "f2", first=k).value, rel=1e-12)
    barrier = get_quality("barrier").score(g, k, closure, None)
    assert barrier.value == pytest.approx(barrier_quality(g, first=k).quality, rel=1e-12)


def test_generations_evaluated_together_equal_each_generation_alone(problem):
    """evaluate_generations (three generations in one batch: the lockstep closing's rounds
    shared, more candidates than FEW bisecting and scanning at once) gives each generation's
    evaluate_batch: statuses, reasons, touched links, postures and qualities."""
    from synergrasp.plan.evaluate import evaluate_generations

    rng = np.random.default_rng(3)  # the first six: those of the test above
    Us = [rng.uniform(-1, 1, (m, problem.space.dim)) for m in (6, 8, 5)]
    together = evaluate_generations(problem, Us)
    assert [len(g) for g in together] == [6, 8, 5]
    statuses = set()
    for U, gen in zip(Us, together, strict=True):
        for a, b in zip(evaluate_batch(problem, U), gen, strict=True):
            assert (a.status, a.reason, a.touched) == (b.status, b.reason, b.touched)
            statuses.add(a.status)
            if a.posture is not None:
                np.testing.assert_array_equal(b.posture, a.posture)
            if a.ok:
                # the stacked models of another stack differ by round-off: 1e-9, as the
                # planner's grasp files promise
                assert b.quality == pytest.approx(a.quality, rel=1e-9, abs=0)
                assert b.margin == pytest.approx(a.margin, rel=1e-9, abs=0)
    assert "ok" in statuses and len(statuses) >= 2
    assert evaluate_generations(problem, []) == []
