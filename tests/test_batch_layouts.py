"""Heterogeneous batches: problems that differ in contacts, mu, limits, J and f0 are batched by
the layout of their cone programs and agree with the Clarabel path one by one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from synergrasp.forces.batch.solve import BATCHED, solve_closure_batch, solve_gfo_batch
from synergrasp.forces.closure import solve_closure
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import solve_gfo
from synergrasp.forces.problem import ForceProblem, force_problem
from synergrasp.io.grasp_file import load_grasp

from .conftest import EXAMPLES


def _mixed_problems(random_grasps):
    """Every random grasp, each with its own mu, f_min, f_max and a weight w_E, twice over."""
    rng = np.random.default_rng(7)
    out = []
    for g in random_grasps:
        for _ in range(2):
            gi = dataclasses.replace(
                g,
                mu=float(rng.uniform(0.3, 1.2)),
                f_min=float(rng.uniform(0.05, 0.5)),
                f_max=float(rng.choice([math.inf, 40.0])),
                w_E=np.array([0.0, 0.0, -float(rng.uniform(0.5, 2.0)), 0.0, 0.0, 0.0]),
            )
            out.append(force_problem(gi))
    return out


def test_heterogeneous_closure_batch_matches_clarabel(random_grasps):
    problems = _mixed_problems(random_grasps)
    res = solve_closure_batch(problems)
    assert len({(p.cones.pattern, p.e, p.cones.mu) for p in problems}) > 10  # really mixed
    for i, p in enumerate(problems):
        ref = solve_closure(p, SolverCache())
        assert res.status[i] == ref.status.value, i
        if res.solver[i] == BATCHED and ref.margin is not None:
            assert res.margin[i] == pytest.approx(ref.margin, abs=1e-6)
    assert np.mean(res.solver == BATCHED) > 0.6


@pytest.mark.parametrize("cost", ["f2", "finf", "tau2"])
def test_heterogeneous_gfo_batch_matches_clarabel(random_grasps, cost):
    problems = _mixed_problems(random_grasps)
    cl = solve_closure_batch(problems)
    res = solve_gfo_batch(problems, cost, cl)
    for i, p in enumerate(problems):
        ref = solve_gfo(p, cost, SolverCache())
        assert res.status[i] == ref.status.value, (i, res.solver[i], ref.reason)
        if ref.value is not None:
            assert res.value[i] == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
            np.testing.assert_allclose(
                res.f[i, : p.c], ref.f, atol=1e-4 * max(1, np.abs(ref.f).max())
            )
    assert np.mean(res.solver == BATCHED) > 0.6


def test_offsets_of_one_grasp_form_one_batch():
    """21 object offsets of the power grasp (own G, J, K, E_s, f0 each) and per-offset torque
    limits: one layout, so one batched solve, and every optimum is Clarabel's."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    problems = []
    for i, dx in enumerate(np.linspace(-0.004, 0.004, 21)):
        gi = dataclasses.replace(g, p_PE=g.p_PE + np.array([dx, 0.0, 0.0]))
        p = force_problem(gi)
        n = p.J.shape[1]
        tau_max = np.full(n, np.inf)
        tau_max[i % n] = 5.0 + i
        problems.append(dataclasses.replace(p, tau_max=tau_max))
    assert all(isinstance(p, ForceProblem) for p in problems)
    res = solve_gfo_batch(problems, "f2", solve_closure_batch(problems))
    assert np.all(res.solver == BATCHED)
    for i, p in enumerate(problems):
        ref = solve_gfo(p, "f2", SolverCache())
        assert res.status[i] == ref.status.value
        assert res.value[i] == pytest.approx(ref.value, rel=1e-6)


def test_relaxed_limits_resolved_where_active():
    """The GFO is solved first without its f_max and torque-limit rows (solve.RELAX_LIMITS);
    where a limit binds the relaxed optimum violates it and the full program is solved. Torque
    limits at 1.5x (inactive) and 0.6x (active) of |J^T f| at the unlimited optimum, f_max = 30 N
    (inactive): every status and optimum is Clarabel's, the active ones above the unlimited optimum, and
    the batch agrees with the batch solved without the relaxation."""
    from synergrasp.forces.batch import solve as batch_solve

    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    p = force_problem(g)
    free = solve_gfo(p, "f2", SolverCache())
    assert p.J is not None and free.f is not None and free.value is not None
    tau_free = p.J.T @ free.f
    n = tau_free.size
    problems = []
    for i in range(2 * n):
        tau_max = np.full(n, np.inf)
        tau_max[i % n] = max(abs(tau_free[i % n]), 1e-3) * (0.6 if i < n else 1.5)
        problems.append(dataclasses.replace(p, tau_max=tau_max))
    cl = solve_closure_batch(problems)
    res = solve_gfo_batch(problems, "f2", cl)
    active = 0
    for i, pi in enumerate(problems):
        ref = solve_gfo(pi, "f2", SolverCache())
        assert res.status[i] == ref.status.value, i
        if ref.value is None:  # too tight: no force meets it
            continue
        assert res.value[i] == pytest.approx(ref.value, rel=1e-6)
        active += bool(ref.value > free.value * (1 + 1e-6))
        if i >= n:  # a limit 1.5x above the unlimited torque does not bind
            assert ref.value == pytest.approx(free.value, rel=1e-6)
    assert 5 <= active <= n  # some torque limits bind, and only tight ones
    assert np.all(res.solver[res.status == "optimal"] == BATCHED)  # infeasible: Clarabel's
    try:
        batch_solve.RELAX_LIMITS = False
        full = solve_gfo_batch(problems, "f2", cl)
    finally:
        batch_solve.RELAX_LIMITS = True
    np.testing.assert_array_equal(full.status, res.status)
    np.testing.assert_array_equal(full.solver, res.solver)
    np.testing.assert_allclose(full.value, res.value, rtol=1e-6)
