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
        g, mu=mu, mu_t=mu_t, f_min=0.5, f_max=float(rng.choice([5.0, 30.0])),
        w_E=rng.normal(scale=0.3, size=6),
    )  # fmt: skip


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
    outcomes = set()
    for seed in range(12):
        g = _case(seed)
        outcomes.add(optimize_forces(g, "f2").status)
        outcomes.add(barrier_quality(g).status)
    assert {GFOStatus.OPTIMAL, GFOStatus.NOT_FORCE_CLOSURE, GFOStatus.INFEASIBLE} <= outcomes
    assert {BarrierStatus.OPTIMAL, BarrierStatus.NO_STRICTLY_FEASIBLE_START} <= outcomes
