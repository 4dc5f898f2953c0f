"""Torque limits |tau_j| <= tau_max_j, tau = J^T f, in every cost and in the batched path."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from synergrasp import ForceProblem, SolverCache, load_grasp, optimize_forces, solve_gfo
from synergrasp.errors import GraspFileError, InputError
from synergrasp.forces.batch import batched_force_closure, batched_gfo, shared_model, subset_bases
from synergrasp.forces.optimize import optimize_forces_arrays

GRASPS = Path(__file__).parents[1] / "examples" / "grasps"
COSTS = ("f2", "finf", "tau2", "eta2")
HF = "hard_finger"


def _two_fingers(tau_max, J_cols=((0, 0, 1, 0, 0, -1),)):
    """Two hard fingers, y = the normal forces, a tangential load of 2 N on contact 1.

    f = (2, 0, y1, 0, 0, y2); with mu = 0.5 and f_min = 1 N the ||f||_2 optimum without limits is
    y = (4, 1) (contact 1 on its cone, contact 2 at f_min). The coordinate tau_0 = f_n1 - f_n2
    = 3 N·m there, so a limit of 1.5 N·m binds: y = (4, 2.5) with tau_0 = 1.5 exactly.
    """
    E = np.zeros((6, 2))
    E[2, 0] = E[5, 1] = 1.0
    f0 = np.array([2.0, 0, 0, 0, 0, 0])
    J = np.array(J_cols, dtype=float).T
    return ForceProblem.from_arrays(E, [HF, HF], 0.5, 1.0, 6, f0, 1.0, math.inf, J, None, tau_max)


def test_analytic_case_where_the_limit_binds():
    free = solve_gfo(_two_fingers(None), "f2")
    np.testing.assert_allclose(free.y, [4.0, 1.0], atol=1e-7)
    assert free.tau[0] == pytest.approx(3.0, abs=1e-7)
    res = solve_gfo(_two_fingers(1.5), "f2")
    assert res.status.value == "optimal" and res.status.certified
    np.testing.assert_allclose(res.y, [4.0, 2.5], atol=1e-7)
    assert res.tau[0] == pytest.approx(1.5, abs=1e-8)  # on the bound
    assert res.value == pytest.approx(math.sqrt(4 + 16 + 6.25), rel=1e-9)
    assert abs(res.torque_excess) < 1e-8
    # dual certificate: stationarity of ½||f||² in y gives the torque multiplier
    # lambda = f_n2 = 2.5 (the y2 row), the lower-side multiplier is 0 and f_min is slack
    assert res.dual_tau_max[0] == pytest.approx([2.5, 0.0], abs=1e-6)
    np.testing.assert_allclose(res.dual_f_min, 0.0, atol=1e-7)
    p = _two_fingers(1.5)
    T = p.cones.cone_matrix()
    N = np.zeros((2, 6))
    N[0, 2] = N[1, 5] = 1.0
    z_up, z_lo = res.dual_tau_max[:, 0], res.dual_tau_max[:, 1]
    grad = p.E_s.T @ res.f  # d(½||f||²)/dy
    KKT = grad - p.E_s.T @ (T.T @ res.dual_cone) - p.E_s.T @ (N.T @ res.dual_f_min)
    KKT += p.E_s.T @ (p.J @ (z_up - z_lo))
    np.testing.assert_allclose(KKT, 0.0, atol=1e-6)
    # complementarity: a positive multiplier only where the limit is active
    assert z_up[0] * (1.5 - res.tau[0]) == pytest.approx(0.0, abs=1e-7)


def test_too_small_a_limit_is_infeasible():
    # a second coordinate loaded by f_n1 alone, which must be >= 4 N: a 3 N·m limit is infeasible
    p = _two_fingers([1.5, 3.0], J_cols=((0, 0, 1, 0, 0, -1), (0, 0, 1, 0, 0, 0)))
    for cost in ("f2", "finf"):
        res = solve_gfo(p, cost)
        assert res.status.value == "infeasible" and res.value is None
        assert "|tau_j| <= tau_max_j" in res.reason
    ok = _two_fingers([1.5, 4.0 + 1e-6], J_cols=((0, 0, 1, 0, 0, -1), (0, 0, 1, 0, 0, 0)))
    assert solve_gfo(ok, "f2").status.value == "optimal"


def test_slack_and_infinite_limits_give_the_same_results():
    g = load_grasp(GRASPS / "power_six_contacts.toml")
    slack = dataclasses.replace(
        g, tau_max=50.0
    )  # slack (the optima need < 0.1 N·m), below the N·mm warning
    none = dataclasses.replace(g, tau_max=[math.inf] * g.n)
    for cost, k in itertools.product(COSTS, (6, 9, 15)):
        ref = optimize_forces(g, cost, first=k, cache=SolverCache())
        a = optimize_forces(slack, cost, first=k)
        b = optimize_forces(none, cost, first=k, cache=SolverCache())
        assert a.status == b.status == ref.status
        if ref.value is not None:
            assert a.value == pytest.approx(ref.value, rel=1e-7)
            np.testing.assert_array_equal(b.y, ref.y)  # inf limits: no rows at all
            assert a.torque_excess < -45.0 and b.torque_excess is None


def test_limits_bind_in_every_cost_on_the_power_grasp():
    g = dataclasses.replace(load_grasp(GRASPS / "power_six_contacts.toml"), tau_max=0.1)
    seen = set()
    for cost in COSTS:
        for k in (6, 7, 9, 15):
            res = optimize_forces(g, cost, first=k)
            free = optimize_forces(dataclasses.replace(g, tau_max=None), cost, first=k)
            seen.add(res.status.value)
            if res.status.has_solution:
                assert np.max(np.abs(res.tau)) <= 0.1 + 1e-7
                assert res.value >= free.value * (1 - 1e-7)  # a constraint can only cost
                if np.max(np.abs(free.tau)) > 0.1 + 1e-6:
                    assert res.torque_excess == pytest.approx(0.0, abs=1e-7)  # it binds
                    assert np.max(res.dual_tau_max) > 0.0
    assert {"optimal", "infeasible"} <= seen


def test_batched_path_equals_clarabel_with_limits():
    g = load_grasp(GRASPS / "power_six_contacts.toml")
    model = shared_model(g.G, g.J, g.K)
    subsets = [s for k in (9, 11, 13) for s in itertools.combinations(range(15), k)][::25]
    E, _ = subset_bases(model, g.S_full, subsets)
    S_list = [g.S_full[:, list(s)] for s in subsets]
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    tau_max = np.full(g.n, 0.15)  # between the 30 and 50 % points of the free optima's max|tau|
    tau_max[3] = math.inf  # an unlimited coordinate among limited ones
    statuses, binding = set(), 0
    for cost in COSTS:
        res = batched_gfo(
            E,
            g.contact_types,
            g.mu,
            g.mu_t,
            model.rank_G,
            cost,
            None,
            g.f_min,
            g.f_max,
            model.J,
            S_list,
            cl,
            tau_max=tau_max,
        )
        # the optima come from the batch (infeasible ones, which the compiled method cannot
        # detect, from the Clarabel path with the iteration limit as the recorded reason)
        assert np.mean(res.solver[res.status == "optimal"] == "batched") >= 0.9
        on_clarabel = res.solver == "clarabel"
        assert all(
            r.startswith(("interior-point", "uncertified")) for r in res.fallback[on_clarabel]
        )
        for i, Eb in enumerate(E):
            ref = optimize_forces_arrays(
                Eb,
                g.contact_types,
                g.mu,
                g.mu_t,
                model.rank_G,
                cost,
                None,
                g.f_min,
                g.f_max,
                model.J,
                S_list[i],
                tau_max=tau_max,
            )
            assert res.status[i] == ref.status.value, (cost, subsets[i])
            if ref.value is not None:
                assert res.value[i] == pytest.approx(ref.value, rel=1e-6), (cost, subsets[i])
                tau = np.max(np.abs(np.delete(model.J.T @ res.f[i], 3)))
                assert tau <= 0.15 * (1 + 1e-6)
                binding += tau > 0.15 * (1 - 1e-6)
            statuses.add(ref.status.value)
    assert {"optimal", "infeasible", "not_force_closure"} <= statuses
    assert binding >= 20


def _grasp_file(tmp_path, tau_line):
    text = (GRASPS / "precision_sphere.toml").read_text()
    assert "[forces]" in text
    p = tmp_path / "g.toml"
    p.write_text(text.replace("[forces]", f"[forces]\n{tau_line}", 1))
    return p


def test_grasp_file_tau_max(tmp_path):
    g = load_grasp(_grasp_file(tmp_path, "tau_max = 0.05"))
    np.testing.assert_array_equal(g.tau_max, np.full(g.n, 0.05))
    lst = [0.05] * (g.n - 1) + ["inf"]
    g2 = load_grasp(_grasp_file(tmp_path, f"tau_max = [{', '.join(map(str, lst))}]"))
    assert g2.tau_max[-1] == math.inf and g2.tau_max[0] == 0.05
    res = optimize_forces(g, "f2", first=3)
    assert res.status.has_solution and np.max(np.abs(res.tau)) <= 0.05 + 1e-7
    assert load_grasp(GRASPS / "precision_sphere.toml").tau_max is None
    with pytest.raises(GraspFileError) as exc:
        load_grasp(_grasp_file(tmp_path, "tau_max = [0.1, 0.2]"))
    assert str(exc.value) == (
        f"g.toml: forces.tau_max: expected a number or a list of {g.n} numbers "
        "(N·m, one per hand coordinate), got shape (2,); give one limit per coordinate"
    )
    with pytest.raises(GraspFileError, match=r"forces.tau_max: expected limits > 0 \(N·m; inf "):
        load_grasp(_grasp_file(tmp_path, "tau_max = -1.0"))


def test_array_level_errors():
    E = np.zeros((6, 1))
    with pytest.raises(InputError, match=r"^tau_max: torque limits need the hand Jacobian J"):
        optimize_forces_arrays(E, [HF, HF], 0.5, 1.0, 6, tau_max=1.0)
    with pytest.raises(InputError, match=r"^tau_max: expected limits > 0"):
        optimize_forces_arrays(E, [HF, HF], 0.5, 1.0, 6, J=np.ones((6, 2)), tau_max=[1.0, 0.0])
