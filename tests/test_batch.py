"""The batched path (stacked bases + compiled interior-point method) against the core, the
Clarabel path and CVXPY/ECOS."""

from __future__ import annotations

import itertools

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from _cvx_reference import cvx_gfo, cvx_margin
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import CONVERGED, solve_cone_batch
from synergrasp.forces.batch.solve import BATCHED, batched_force_closure, batched_gfo
from synergrasp.forces.closure import force_closure_arrays
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp
from synergrasp.linalg import projector
from synergrasp.model.random import random_grasp

EXAMPLES = __import__("pathlib").Path(__file__).parents[1] / "examples" / "grasps"


def _random_cone_programs(rng, B, nx, q):
    """Strictly feasible, bounded programs: a box on x plus random SOC rows around x0."""
    l = 2 * nx
    m = l + sum(q)
    G = rng.standard_normal((B, m, nx))
    G[:, :nx], G[:, nx:l] = np.eye(nx), -np.eye(nx)
    x0 = rng.uniform(-0.5, 0.5, (B, nx))
    s0 = np.ones((B, m))
    a = l
    for k in q:
        v = rng.standard_normal((B, k - 1))
        s0[:, a], s0[:, a + 1 : a + k] = np.linalg.norm(v, axis=1) + 0.05, v
        a += k
    h = np.einsum("bmn,bn->bm", G, x0) + s0
    h[:, :l] = 1.0
    return G, h, rng.standard_normal(nx), l


@pytest.mark.slow
def test_ipm_matches_clarabel_on_random_cone_programs():
    rng = np.random.default_rng(7)
    q = [3, 3, 4, 6]
    G, h, c, l = _random_cone_programs(rng, 60, 5, q)
    x, s, z, status, _ = solve_cone_batch(G, h, c, l, q)
    assert np.all(status == CONVERGED)
    for b in range(G.shape[0]):
        st = clarabel.DefaultSettings()
        st.verbose = False
        cones = [clarabel.NonnegativeConeT(l)] + [clarabel.SecondOrderConeT(k) for k in q]
        sol = clarabel.DefaultSolver(
            sp.csc_matrix((5, 5)), c, sp.csc_matrix(G[b]), h[b], cones, st
        ).solve()
        assert str(sol.status) == "Solved"
        assert c @ x[b] == pytest.approx(sol.obj_val, rel=1e-7, abs=1e-8)
        # certificates: primal residual, dual residual, complementary gap
        assert np.linalg.norm(G[b] @ x[b] + s[b] - h[b]) < 1e-7
        assert np.linalg.norm(G[b].T @ z[b] + c) < 1e-7
        assert s[b] @ z[b] < 1e-7


def _all_subsets(n):
    return [t for k in range(1, n + 1) for t in itertools.combinations(range(n), k)]


def test_subset_bases_match_the_core_on_every_subset():
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    model = shared_model(g.G, g.J, g.K)
    subsets = _all_subsets(9)
    E, e_s = subset_bases(model, g.S_full, subsets)
    for sub, Eb, e in zip(subsets, E, e_s, strict=True):
        core = g.internal_forces(S=g.S_full[:, list(sub)])
        assert e == core.e_s == Eb.shape[1]
        assert np.allclose(Eb.T @ Eb, np.eye(e), atol=1e-12)
        assert np.allclose(projector(Eb), projector(core.E_s), atol=1e-9)


def _compare(g, model, subsets, costs=("f2",), f_min=None, f_max=None, min_batched=0.9):
    """Every instance: status identical to the Clarabel path, optimum to 1e-6 relative.

    Where the Clarabel path itself fails (``solver_failure``: a Clarabel numerical error) or
    reaches only reduced accuracy (Clarabel ``AlmostSolved``), the batched answer is checked
    against CVXPY/ECOS instead; such instances must stay rare.
    """
    E, _ = subset_bases(model, g.S_full, subsets)
    f_min = g.f_min if f_min is None else f_min
    f_max = g.f_max if f_max is None else f_max
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    assert np.mean(cl.solver == BATCHED) >= min_batched
    failures = 0
    for i, Eb in enumerate(E):
        ref = force_closure_arrays(Eb, g.contact_types, g.mu, g.mu_t, model.rank_G)
        if ref.status.value == "solver_failure" or ref.solver_status == "AlmostSolved":
            failures += 1
            st, t = cvx_margin(Eb, g.contact_types, g.mu, g.mu_t)
            assert st == "optimal" and cl.margin[i] == pytest.approx(t, rel=1e-6, abs=1e-8)
            assert cl.status[i] == ("force_closure" if t > 1e-7 else "not_force_closure")
            continue
        assert cl.status[i] == ref.status.value, (i, subsets[i])
        if ref.margin is not None:
            assert cl.margin[i] == pytest.approx(ref.margin, rel=1e-6, abs=1e-9)
    assert failures <= 0.01 * len(E)
    results = {}
    for cost in costs:
        S_list = [g.S_full[:, list(s)] for s in subsets]
        res = batched_gfo(
            E,
            g.contact_types,
            g.mu,
            g.mu_t,
            model.rank_G,
            cost,
            None,
            f_min,
            f_max,
            model.J,
            S_list,
            cl,
        )
        assert np.mean(res.solver != "clarabel") >= min_batched
        for i, Eb in enumerate(E):
            ref = optimize_forces_arrays(
                Eb,
                g.contact_types,
                g.mu,
                g.mu_t,
                model.rank_G,
                cost,
                None,
                f_min,
                f_max,
                model.J,
                S_list[i],
            )
            if ref.status.value == "inaccurate" and res.solver[i] == BATCHED:
                # Clarabel reached reduced accuracy only; the batch's optimum is certified
                assert res.status[i] == "optimal"
            else:
                assert res.status[i] == ref.status.value, (cost, i, subsets[i])
            if ref.value is not None:
                assert res.value[i] == pytest.approx(ref.value, rel=1e-6), (cost, i)
        results[cost] = res
    return cl, results


@pytest.mark.slow
def test_batched_agrees_with_clarabel_on_every_subset_power_grasp():
    # all 4095 subsets of S1..S12 on the six-contact power grasp (both statuses occur); the
    # full 32,767-subset comparison is benchmarks/verify_all_subsets.py
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    model = shared_model(g.G, g.J, g.K)
    cl, _ = _compare(g, model, _all_subsets(12))
    assert {"force_closure", "not_force_closure"} <= set(cl.status)


def test_batched_agrees_with_clarabel_every_cost_and_f_max():
    g = load_grasp(EXAMPLES / "precision_sphere.toml")
    model = shared_model(g.G, g.J, g.K)
    # a finite f_max that binds for some subsets (those fall back and come out infeasible)
    _, results = _compare(
        g, model, _all_subsets(8), costs=("f2", "finf", "tau2", "eta2"), f_max=3.0, min_batched=0.7
    )
    # infeasibility by f_max is certified in the batch too (least largest force > f_max)
    res = results["f2"]
    assert np.any((res.status == "infeasible") & (res.solver == BATCHED))


def test_batched_agrees_with_clarabel_mixed_contact_types():
    rng = np.random.default_rng(3)
    g = random_grasp(
        rng, n_contacts=4, types=["soft_finger", "hard_finger", "frictionless", "hard_finger"]
    )
    model = shared_model(g.G, g.J, g.K)
    _compare(
        g, model, _all_subsets(min(8, g.S_full.shape[1])), costs=("f2", "finf"), min_batched=0.5
    )


@pytest.mark.slow
def test_batched_agrees_with_cvxpy_ecos():
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    model = shared_model(g.G, g.J, g.K)
    rng = np.random.default_rng(11)
    all_subs = _all_subsets(15)
    subsets = [all_subs[i] for i in rng.choice(len(all_subs), 40, replace=False)]
    E, _ = subset_bases(model, g.S_full, subsets)
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    res = batched_gfo(
        E, g.contact_types, g.mu, g.mu_t, model.rank_G, "f2", None, g.f_min, g.f_max, closure=cl
    )
    for i, Eb in enumerate(E):
        st, t = cvx_margin(Eb, g.contact_types, g.mu, g.mu_t)
        # ECOS runs at 1e-10 tolerances; "optimal_inaccurate" means it stopped near them
        assert st in ("optimal", "optimal_inaccurate")
        assert cl.margin[i] == pytest.approx(t, rel=1e-6, abs=1e-8)
        assert (cl.status[i] == "force_closure") == (t > 1e-7)
        st, val, _ = cvx_gfo(
            Eb, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, "f2"
        )
        if res.status[i] == "optimal":
            assert st == "optimal" and res.value[i] == pytest.approx(val, rel=1e-6)
        else:
            # not force-closure, or force-closure but f_max too small for f_min (INFEASIBLE)
            assert st == "infeasible"
            assert res.status[i] == ("infeasible" if t > 1e-7 else "not_force_closure")
