"""Every outcome is a status with finite numbers or None: never an exception, never NaN."""

import dataclasses
import math

import numpy as np
import pytest

from synergrasp.forces.barrier import BarrierStatus, barrier_quality
from synergrasp.forces.closure import ClosureStatus, force_closure
from synergrasp.forces.optimize import GFOStatus, optimize_forces

from ._scenes import random_mixed_grasp


def _finite_or_none(result):
    for field in dataclasses.fields(result):
        v = getattr(result, field.name)
        if v is None or isinstance(v, str | bool | int) or hasattr(v, "value"):
            continue
        if isinstance(v, tuple):
            v = np.concatenate([np.ravel(x) for x in v]) if v else np.zeros(0)
        a = np.asarray(v, dtype=float)
        assert not np.any(np.isnan(a)), field.name
        if field.name != "force_excess":  # -inf there means "no upper bound"
            assert np.all(np.isfinite(a)), field.name


def _case(seed):
    """A random grasp with a random load and force limits (optimal, infeasible and
    not-force-closure cases all occur among seeds 100-111)."""
    rng = np.random.default_rng(100 + seed)
    g, mu, mu_t = random_mixed_grasp(rng, n_synergies=(1, 8))
    return dataclasses.replace(
        g,
        mu=mu,
        mu_t=mu_t,
        f_min=0.5,
        f_max=float(rng.choice([5.0, 30.0])),
        w_E=rng.normal(scale=0.3, size=6),
    )


@pytest.mark.parametrize("seed", range(12))
def test_random_grasps_give_statuses_with_finite_fields(seed):
    g = _case(seed)
    res = force_closure(g)
    assert res.status is not ClosureStatus.SOLVER_FAILURE
    _finite_or_none(res)
    for cost in ("f2", "finf", "tau2", "eta2"):
        r = optimize_forces(g, cost)
        assert r.status is not GFOStatus.SOLVER_FAILURE
        assert (r.value is None) == (not r.status.has_solution)
        _finite_or_none(r)
    b = barrier_quality(g)
    assert b.status is not BarrierStatus.SOLVER_FAILURE
    _finite_or_none(b)
    if b.V is not None:
        assert math.isfinite(b.quality) and b.quality > 0


def test_the_random_sample_reaches_every_outcome():
    # one status vocabulary for every program: keep the programs' outcomes apart
    gfo, barrier = set(), set()
    for seed in range(12):
        g = _case(seed)
        gfo.add(optimize_forces(g, "f2").status)
        barrier.add(barrier_quality(g).status)
    assert {GFOStatus.OPTIMAL, GFOStatus.NOT_FORCE_CLOSURE, GFOStatus.INFEASIBLE} <= gfo
    assert {BarrierStatus.OPTIMAL, BarrierStatus.NO_STRICTLY_FEASIBLE_START} <= barrier


def test_one_vocabulary_and_its_predicates():
    from synergrasp import Status

    assert ClosureStatus is GFOStatus is BarrierStatus is Status
    # the JSON names the CLI prints
    assert {s.value for s in Status} == {
        "force_closure",
        "not_force_closure",
        "optimal",
        "inaccurate",
        "infeasible",
        "no_strictly_feasible_start",
        "max_iterations",
        "solver_failure",
    }
    has = {s.value for s in Status if s.has_solution}
    assert has == {"optimal", "inaccurate", "force_closure", "max_iterations"}
    cert = {s.value for s in Status if s.certified}
    assert cert == {
        "optimal",
        "force_closure",
        "not_force_closure",
        "infeasible",
        "no_strictly_feasible_start",
    }
    # has_solution is what the results carry: an answer point exactly then
    for seed in range(12):
        g = _case(seed)
        for r in (optimize_forces(g, "f2"), barrier_quality(g), force_closure(g)):
            if r.status.has_solution:
                assert r.f is not None and r.y is not None
            elif r.status is not Status.NOT_FORCE_CLOSURE:  # may carry a diagnostic force
                assert r.f is None
