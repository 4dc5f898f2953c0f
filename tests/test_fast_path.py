"""The single-solve fast path (compiled interior-point method, certified, Clarabel behind)
against the Clarabel path: statuses identical, optima to 1e-6, duals in Clarabel's layout."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces, optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp

from .conftest import EXAMPLES

COSTS = ("f2", "finf", "tau2", "eta2")


def _pair(E_s, g, rank_G, cost, f0, f_min, f_max, J, S, tau_max):
    cache = SolverCache()
    args = (E_s, g.contact_types, g.mu, g.mu_t, rank_G, cost, f0, f_min, f_max, J, S)
    ref = optimize_forces_arrays(*args, cache=cache, tau_max=tau_max)
    fast = optimize_forces_arrays(*args, cache=cache, tau_max=tau_max, method="fast")
    return ref, fast


def _agree(ref, fast):
    assert fast.status is ref.status, (ref.reason, fast.reason, fast.fallback)
    if ref.value is None:
        assert fast.value is None
        return
    assert fast.value == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
    assert fast.cone_violation <= 1e-6 * max(1.0, np.max(np.abs(fast.f)))
    assert fast.normal_margin >= -1e-6


@pytest.mark.parametrize("cost", COSTS)
def test_fast_path_matches_clarabel_on_random_grasps(random_grasps, cost):
    """Seeded random grasps of every contact mix, with and without f_max and torque limits:
    the statuses are Clarabel's and the optima agree to 1e-6; most are decided by the fast
    path itself (not handed back to Clarabel)."""
    decided = total = 0
    for g in random_grasps:
        m = g.internal_forces()
        w_E = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
        f0 = m.G_KR @ w_E
        for f_max, tau_max in ((math.inf, None), (30.0, None), (math.inf, 0.05)):
            ref, fast = _pair(m.E_s, g, m.rank_G, cost, f0, 0.1, f_max, m.J, m.S, tau_max)
            _agree(ref, fast)
            total += 1
            decided += fast.method == "fast"
            if fast.method == "fast":
                assert fast.solver_attempt == 0 and fast.fallback is None
            elif ref.status.has_solution or ref.solver_status != "not called":
                assert fast.fallback  # Clarabel answered, and the reason is recorded
    assert decided >= 0.5 * total, f"only {decided} of {total} decided by the fast path"


def test_fast_path_duals_are_clarabels():
    """On the power grasp (hard fingers, f_max = 30 N) the fast path's duals, mapped to
    Clarabel's rows and the QP's scale, are Clarabel's (the optimum is unique and
    nondegenerate there): cone rows, f_min rows, f_max SOCs, torque rows."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    for cost in COSTS:
        ref, fast = _pair(m.E_s, g, m.rank_G, cost, m.G_KR @ g.w_E, g.f_min, g.f_max, m.J, m.S, 2.0)
        assert fast.method == "fast" and ref.method == "clarabel"
        _agree(ref, fast)
        scale = max(1.0, np.max(np.abs(ref.dual_cone)))
        np.testing.assert_allclose(fast.dual_cone, ref.dual_cone, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_f_min, ref.dual_f_min, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_f_max, ref.dual_f_max, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_tau_max, ref.dual_tau_max, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.f, ref.f, atol=1e-4 * max(1.0, np.max(np.abs(ref.f))))


def test_binding_torque_limit_fast_path():
    """A torque limit that binds (half the unconstrained optimum's largest |tau_j|): same
    status and optimum as Clarabel, the limit met, the binding row's dual positive."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    free = optimize_forces_arrays(
        m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", m.G_KR @ g.w_E, g.f_min, g.f_max, m.J
    )
    tau_max = np.full(m.J.shape[1], np.inf)
    j = int(np.argmax(np.abs(free.tau)))
    tau_max[j] = 0.5 * abs(free.tau[j])
    ref, fast = _pair(m.E_s, g, m.rank_G, "f2", m.G_KR @ g.w_E, g.f_min, g.f_max, m.J, m.S, tau_max)
    _agree(ref, fast)
    assert fast.method == "fast"
    assert fast.value > free.value * (1 + 1e-6)
    assert fast.torque_excess <= 1e-6
    assert np.max(fast.dual_tau_max[j]) > 0.0


def test_infeasible_goes_to_clarabel_with_the_same_status():
    """f_max below f_min's reach: the interior-point method cannot detect infeasibility, so the
    Clarabel path answers (INFEASIBLE, as without the fast path) and ``fallback`` says why."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    ref, fast = _pair(m.E_s, g, m.rank_G, "f2", m.G_KR @ g.w_E, 1.0, 1.05, None, None, None)
    assert ref.status.value == "infeasible"
    assert fast.status is ref.status and fast.method == "clarabel"
    assert fast.fallback.startswith(("interior-point method", "uncertified"))


def test_grasp_level_fast_path_fills_the_palm_fields(precision_grasp):
    ref = optimize_forces(precision_grasp, "f2")
    fast = optimize_forces(precision_grasp, "f2", method="fast")
    _agree(ref, fast)
    assert fast.method == "fast"
    np.testing.assert_allclose(fast.f_palm, ref.f_palm, atol=1e-5)
    np.testing.assert_allclose(fast.delta_sigma, ref.delta_sigma, rtol=1e-4, atol=1e-8)


def test_bad_method_is_an_input_error(precision_grasp):
    with pytest.raises(InputError) as err:
        optimize_forces(precision_grasp, "f2", method="ipm")
    assert str(err.value) == "method: expected one of clarabel, fast, got 'ipm'"


def test_structural_cases_need_no_solver(precision_grasp):
    """rank G < 6 / e_s = 0: NOT_FORCE_CLOSURE without a solve on both paths."""
    m = precision_grasp.internal_forces()
    g = dataclasses.replace(precision_grasp)
    ref, fast = _pair(m.E_s[:, :0], g, m.rank_G, "f2", None, 0.1, math.inf, None, None, None)
    assert ref.status is fast.status and fast.status.value == "not_force_closure"
    assert fast.solver_status == "not called"
