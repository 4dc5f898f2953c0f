"""Grasping force optimisation (34): ECOS cross-checks, KKT certificates, hand-known optima."""

import dataclasses
import math

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.forces.closure import force_closure_arrays
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import (
    Cost,
    GFOStatus,
    cost_weight,
    optimize_forces,
    optimize_forces_arrays,
)
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model.contacts import ContactType

from ._cvx_reference import cvx_gfo
from ._scenes import random_mixed_grasp, ring_scene
from .conftest import EXAMPLES as EXAMPLES_DIR

HF, SF, PC = ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS
COSTS = ["f2", "finf", "tau2", "eta2"]
EXAMPLES = ["precision_sphere", "custom_three_finger", "power_six_contacts"]


def _random_case(seed):
    rng = np.random.default_rng(seed)
    g, mu, mu_t = random_mixed_grasp(rng, n_synergies=(3, 10), mu=(0.5, 1.5))
    f_min = float(rng.uniform(0.05, 1.0))
    f_max = math.inf if rng.random() < 0.5 else float(rng.uniform(2.0, 50.0)) * f_min
    model = g.internal_forces()
    # a small external wrench, balanced by G_K^R w_E
    f0 = model.G_KR @ rng.normal(scale=0.05, size=6)
    return g, model, mu, mu_t, f_min, f_max, f0


def _solve_case(g, model, mu, mu_t, f_min, f_max, f0, cost):
    return optimize_forces_arrays(
        model.E_s,
        g.contact_types,
        mu,
        mu_t,
        model.rank_G,
        cost,
        f0,
        f_min,
        f_max,
        model.J,
        model.S,
    )


def _check_against_ecos(res, model, types, mu, mu_t, f_min, f_max, f0, cost):
    status, value, y_ref = cvx_gfo(
        model.E_s, f0, types, mu, mu_t, f_min, f_max, cost, model.J, model.S
    )
    if res.status.has_solution:
        assert status in ("optimal", "optimal_inaccurate")
        assert res.value == pytest.approx(value, rel=1e-6, abs=1e-9)
        if cost == "f2":  # strictly convex in y: the minimiser is unique
            # it is less well determined than the value (a flat valley along active cone
            # boundaries): both solvers at their default tolerances agree to ~1e-6 of |y|
            np.testing.assert_allclose(res.y, y_ref, rtol=0, atol=1e-5 * np.abs(y_ref).max())
    else:
        assert res.status in (GFOStatus.INFEASIBLE, GFOStatus.NOT_FORCE_CLOSURE)
        assert res.y is None and res.value is None
        if model.rank_G == 6 and model.e_s > 0:
            assert status in ("infeasible", "infeasible_inaccurate")
    return status


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize("seed", range(14))
def test_optimum_agrees_with_ecos_on_random_grasps(seed, cost):
    g, model, mu, mu_t, f_min, f_max, f0 = _random_case(seed)
    res = _solve_case(g, model, mu, mu_t, f_min, f_max, f0, cost)
    assert res.status is not GFOStatus.SOLVER_FAILURE
    _check_against_ecos(res, model, g.contact_types, mu, mu_t, f_min, f_max, f0, cost)


def test_random_sample_has_enough_optima():
    n_opt = sum(
        optimize_forces_arrays(
            m.E_s, g.contact_types, mu, mu_t, m.rank_G, "f2", f0, fl, fu
        ).status.has_solution
        for g, m, mu, mu_t, fl, fu, f0 in map(_random_case, range(14))
    )
    assert n_opt >= 5


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize("name", EXAMPLES)
@pytest.mark.parametrize("n_syn", [1, 2, 4, 12, 15])
def test_examples_agree_with_ecos(name, n_syn, cost):
    g = load_grasp(EXAMPLES_DIR / f"{name}.toml")
    n_syn = min(n_syn, g.S_full.shape[1])
    res = optimize_forces(g, cost, first=n_syn)
    model = g.internal_forces(first=n_syn)
    f0 = model.G_KR @ g.w_E
    if name == "precision_sphere" or n_syn >= 12:
        assert res.status is GFOStatus.OPTIMAL
    _check_against_ecos(res, model, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, f0, cost)


def _kkt(res, model, cones, f_min, f_max, cost):
    """Check an optimum's certificate: primal feasibility, dual cones, complementary slackness
    and stationarity of the Clarabel form (QP for the 2-norms, LP for finf)."""
    f = res.f
    tol = 1e-7 * max(1.0, np.abs(f).max())
    assert res.cone_violation <= tol
    assert res.normal_margin >= -tol
    u = cones.cone_vector(f)
    for a, b, t in zip(cones.offsets[:-1], cones.offsets[1:], cones.types, strict=True):
        z = res.dual_cone[a:b]
        if t is PC:
            assert z[0] >= -1e-9
        else:
            assert z[0] >= np.linalg.norm(z[1:]) - 1e-9
        assert abs(z @ u[a:b]) <= 1e-7 * max(1.0, np.linalg.norm(u[a:b]))
    assert np.all(res.dual_f_min >= -1e-9)
    slack = cones.normal_residuals(f, f_min)
    assert np.all(np.abs(res.dual_f_min * slack) <= 1e-7)
    # -A^T z collects the dual forces: E^T (T^T z_cone + N^T z_min [+ f_max terms])
    T = cones.cone_matrix()
    dual_force = T.T @ res.dual_cone
    dual_force[cones.normal] += res.dual_f_min
    if math.isfinite(f_max):
        for i in range(cones.k):
            rows = cones.force_rows[cones.force_owner == i]
            z = res.dual_f_max[i, : 1 + rows.size]
            assert z[0] >= np.linalg.norm(z[1:]) - 1e-9
            v = np.concatenate([[f_max], f[rows]])
            assert abs(z @ v) <= 1e-7 * f_max
            dual_force[rows] -= z[1:]
    grad = model.E_s.T @ dual_force
    if cost == "finf":
        return  # stationarity of the LP involves the epigraph rows, not returned
    W = cost_weight(Cost(cost), model.c, model.J, model.S)
    W = np.eye(model.c) if W is None else W / np.linalg.norm(W)  # the QP's scaling
    np.testing.assert_allclose(model.E_s.T @ (W.T @ (W @ f)), grad, atol=1e-7)


def test_certificate_cases_mostly_have_an_optimum():
    """The certificate test below returns early where there is no optimum; keep it meaningful:
    most of its seeded cases must have one (8 of 14 at the time of writing)."""
    solved = sum(_solve_case(*_random_case(seed), "f2").status.has_solution for seed in range(14))
    assert solved >= 7


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize("seed", range(14))
def test_optimality_certificate_on_random_grasps(seed, cost):
    g, model, mu, mu_t, f_min, f_max, f0 = _random_case(seed)
    res = _solve_case(g, model, mu, mu_t, f_min, f_max, f0, cost)
    if not res.status.has_solution:
        return
    _kkt(res, model, contact_cones(g.contact_types, mu, mu_t), f_min, f_max, cost)


def test_three_fingertips_at_120_degrees_squeeze_with_f_min():
    _, _G, E, r = ring_scene(3, [HF] * 3)
    f_min = 0.7
    res = optimize_forces_arrays(E, [HF] * 3, 0.5, 1.0, r, "f2", f_min=f_min)
    assert res.status is GFOStatus.OPTIMAL
    # ||f||^2 >= sum f_n^2 >= 3 f_min^2, attained by the symmetric squeeze
    assert res.value == pytest.approx(math.sqrt(3) * f_min, rel=1e-7)
    np.testing.assert_allclose(res.f.reshape(3, 3), [[0, 0, f_min]] * 3, atol=1e-7)
    assert res.normal_margin == pytest.approx(0.0, abs=1e-8)
    res = optimize_forces_arrays(E, [HF] * 3, 0.5, 1.0, r, "finf", f_min=f_min)
    assert res.value == pytest.approx(f_min, rel=1e-7)


def test_two_opposed_soft_fingers_squeeze_with_f_min():
    *_, E, r = ring_scene(2, [SF, SF])
    f_min = 0.4
    res = optimize_forces_arrays(E, [SF, SF], 0.8, 0.01, r, "f2", f_min=f_min)
    assert res.status is GFOStatus.OPTIMAL
    # squeeze along the common normal: f_n = f_min each, no tangential force, no twist
    assert res.value == pytest.approx(math.sqrt(2) * f_min, rel=1e-7)
    np.testing.assert_allclose(res.f, [0, 0, f_min, 0, 0, 0, f_min, 0], atol=1e-7)
    res = optimize_forces_arrays(E, [SF, SF], 0.8, 0.01, r, "finf", f_min=f_min)
    assert res.value == pytest.approx(f_min, rel=1e-7)


def test_two_opposed_soft_fingers_holding_a_weight():
    # a 1 N load along z, tangential at both contacts: each carries 0.5 N of friction, so
    # f_n >= 0.5 / mu = 1 N > f_min and ||f||_2 = sqrt(2 (1^2 + 0.5^2))
    _, G, E, r = ring_scene(2, [SF, SF])
    w_E = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    f0 = np.linalg.pinv(G) @ -w_E  # contact forces that balance the load (G_K^R with K = I)
    res = optimize_forces_arrays(E, [SF, SF], 0.5, 0.01, r, "f2", f0, f_min=0.1)
    assert res.status is GFOStatus.OPTIMAL
    np.testing.assert_allclose(G @ res.f, -w_E, atol=1e-12)
    assert res.value == pytest.approx(np.sqrt(2.5), rel=1e-7)
    np.testing.assert_allclose(res.f[[2, 6]], 1.0, rtol=1e-7)
    assert res.cone_violation == pytest.approx(0.0, abs=1e-7)  # friction at its limit


def test_infinity_norm_never_below_f_min_and_reaches_it_on_the_example():
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    values = []
    for s in range(1, 16):
        res = optimize_forces(g, "finf", first=s)
        assert res.status is GFOStatus.OPTIMAL
        assert res.value >= g.f_min * (1 - 1e-8)
        values.append(res.value)
    # one synergy cannot squeeze all three tips equally; from three on (e_s = e = 3) the
    # geometry allows the least normal force at every contact at once
    assert values[0] > 1.5 * g.f_min
    np.testing.assert_allclose(values[2:], g.f_min, rtol=1e-7)


def test_infinity_norm_on_random_force_closure_optima():
    for seed in range(14):
        g, model, mu, mu_t, f_min, f_max, _ = _random_case(seed)
        res = optimize_forces_arrays(
            model.E_s, g.contact_types, mu, mu_t, model.rank_G, "finf", None, f_min, f_max
        )
        if res.status.has_solution:
            assert res.value >= f_min * (1 - 1e-8)


def test_not_force_closure_and_infeasible_are_statuses():
    _, G, E, r = ring_scene(2, [HF, HF])
    res = optimize_forces_arrays(E, [HF, HF], 1.0, 1.0, r, "f2")
    assert res.status is GFOStatus.NOT_FORCE_CLOSURE and res.reason.startswith("rank G = 5")
    assert res.solver_status == "not called" and res.value is None and res.f is None
    # rank 6 but not force-closure: the program is infeasible and closure says why
    _, G, E, r = ring_scene(3, [HF] * 3, tilt=np.deg2rad(70))
    assert not force_closure_arrays(E, [HF] * 3, 0.1, 1.0, r).is_force_closure
    res = optimize_forces_arrays(E, [HF] * 3, 0.1, 1.0, r, "f2", f_min=0.1)
    assert res.status is GFOStatus.NOT_FORCE_CLOSURE
    assert res.solver_status == "PrimalInfeasible"
    assert "no controllable internal force lies strictly inside" in res.reason
    # force-closure, but f_max below f_min's cost: infeasible
    _, G, E, r = ring_scene(3, [HF] * 3)
    # force-closure, but a 10 N push along z cannot be balanced with ||f_i|| <= 1.5 N
    f0 = np.linalg.pinv(G) @ np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    res = optimize_forces_arrays(E, [HF] * 3, 0.5, 1.0, r, "f2", f0, f_min=1.0, f_max=1.5)
    assert res.status is GFOStatus.INFEASIBLE and res.value is None
    assert res.reason.startswith("no internal force meets the cones")
    # without the push the symmetric squeeze (||f_i|| = f_min) just fits under f_max
    res = optimize_forces_arrays(E, [HF] * 3, 0.5, 1.0, r, "f2", f_min=1.0, f_max=1.0 + 1e-4)
    assert res.status is GFOStatus.OPTIMAL
    assert res.force_excess <= 1e-7


def test_grasp_level_fields_and_synergy_command():
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    res = optimize_forces(g, "f2", first=3)
    model = g.internal_forces(first=3)
    # palm-frame forces are R_PC f_i and balance w_E = 0
    for ct, fc, fp in zip(g.resolved_contacts, res.f_contact, res.f_palm, strict=True):
        np.testing.assert_allclose(fp, ct.R_PC @ fc, atol=1e-15)
    np.testing.assert_allclose(res.f_palm.sum(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(res.tau, model.J.T @ res.f, atol=1e-15)
    np.testing.assert_allclose(res.eta, model.S.T @ res.tau, atol=1e-15)
    # the synergy command (23) reproduces the internal force through the model: with the
    # reference displacement S delta_sigma, F S delta_sigma = E_s y (13)
    np.testing.assert_allclose(model.F_s @ res.delta_sigma, res.f, atol=1e-9)
    assert res.delta_xi_E.shape == (6,)


def test_preload_on_passive_internal_forces_shifts_the_particular_force():
    # five synergies leave one passive internal force; a preload along it can make up for the
    # missing active one (the grasp is not force-closure with E_s alone)
    g = load_grasp(EXAMPLES_DIR / "custom_three_finger.toml")
    model = g.internal_forces(first=5)
    assert model.p_s == 1
    statuses = []
    for z in (np.array([2.0]), np.array([-2.0])):
        res = optimize_forces(g, "f2", first=5, z=z)
        f0 = model.P_s @ z
        if res.status.has_solution:
            np.testing.assert_allclose(res.f, f0 + model.E_s @ res.y, atol=1e-12)
        _check_against_ecos(res, model, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, f0, "f2")
        statuses.append(res.status)
    assert GFOStatus.OPTIMAL in statuses


def test_reused_solver_gives_the_same_answer_as_a_fresh_one():
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    cache = SolverCache()
    first = [optimize_forces(g, c, first=3, cache=cache) for c in COSTS]
    again = [optimize_forces(g, c, first=3, cache=cache) for c in COSTS]
    assert len(cache) == 4
    for a, b in zip(first, again, strict=True):
        np.testing.assert_allclose(a.y, b.y, rtol=1e-12, atol=1e-14)
    # a different problem of the same pattern (other mu, moved object) through the reused solver
    other = dataclasses.replace(g, mu=0.6, p_PE=g.p_PE + np.array([0.002, -0.001, 0.001]))
    reused = optimize_forces(other, "f2", first=3, cache=cache)
    assert len(cache) == 4
    fresh = optimize_forces(other, "f2", first=3, cache=SolverCache())
    assert abs(reused.value - first[0].value) > 1e-4  # really another problem
    # an updated solver keeps the first problem's equilibration scaling, so the two agree to
    # the solver's tolerance, not bit for bit
    np.testing.assert_allclose(reused.y, fresh.y, rtol=1e-7, atol=1e-10)


def test_bad_input_messages():
    *_, E, r = ring_scene(3, [HF] * 3)
    with pytest.raises(InputError, match=r"^cost: expected one of f2, finf, tau2, eta2, got 'l1'$"):
        optimize_forces_arrays(E, [HF] * 3, 1.0, 1.0, r, "l1")
    with pytest.raises(InputError, match=r"^cost tau2: expected the hand Jacobian J"):
        optimize_forces_arrays(E, [HF] * 3, 1.0, 1.0, r, "tau2")
    with pytest.raises(InputError, match=r"^f_min, f_max: expected f_min <= f_max, got 2.0 > 1.0$"):
        optimize_forces_arrays(E, [HF] * 3, 1.0, 1.0, r, "f2", f_min=2.0, f_max=1.0)
    with pytest.raises(InputError, match=r"^f0: expected"):
        optimize_forces_arrays(E, [HF] * 3, 1.0, 1.0, r, "f2", f0=np.zeros(4))
