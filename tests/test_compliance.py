"""Compliant synergies (K_z), the grasp stiffness matrix and the quasi-static response."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import subspace_angles

from synergrasp.io.grasp_file import load_grasp
from synergrasp.model.compliance import (
    equivalent_contact_stiffness,
    grasp_quasistatic,
    grasp_stiffness,
    grasp_stiffness_of,
    quasistatic_response,
)
from synergrasp.model.random import random_grasp
from synergrasp.model.subspaces import synergy_response

from .conftest import EXAMPLES


def _grasps():
    rng = np.random.default_rng(21)
    yield load_grasp(EXAMPLES / "precision_sphere.toml"), 4
    yield load_grasp(EXAMPLES / "power_six_contacts.toml"), 6
    for _ in range(3):
        yield random_grasp(rng, n_contacts=4, n_synergies=6), 4


@pytest.mark.parametrize("case", range(5))
def test_rigid_limit_reproduces_todays_results(case):
    g, s = list(_grasps())[case]
    S = g.synergy_matrix(first=s)
    K_inf = equivalent_contact_stiffness(g.J, g.C_s_matrix, g.C_q_matrix, S, np.inf)
    np.testing.assert_array_equal(K_inf, g.K)  # exactly the paper's (6)
    stiff = dataclasses.replace(g, k_z=1e13)  # K_z -> infinity
    rel = np.max(np.abs(stiff.K_with(S) - g.K)) / np.max(np.abs(g.K))
    assert rel < 1e-9
    a, b = g.internal_forces(first=s), stiff.internal_forces(first=s)
    assert a.ranks() == b.ranks()
    if a.e_s:
        assert np.max(subspace_angles(a.E_s, b.E_s)) < 1e-9
    np.testing.assert_allclose(b.G_KR, a.G_KR, rtol=0, atol=1e-9 * np.max(np.abs(a.G_KR)))


@pytest.mark.parametrize("case", range(5))
def test_quasistatic_response_matches_the_efficient_algorithm(case):
    # rigid synergies: commanding the synergy_response's delta_sigma yields its internal force,
    # object motion, joint motion and torques -- the (23)-(28) algorithm against a direct solve
    g, s = list(_grasps())[case]
    model = g.internal_forces(first=s)
    if model.e_s == 0:
        pytest.skip("no active internal force")
    y = np.linspace(1.0, -0.5, model.e_s)
    resp = synergy_response(model, y, g.C_q_matrix)
    q = grasp_quasistatic(g, resp.delta_sigma, first=s)
    scale = np.max(np.abs(resp.f))
    np.testing.assert_allclose(q.delta_lambda, resp.f, atol=1e-8 * scale)
    np.testing.assert_allclose(
        q.delta_u, resp.delta_xi_E, atol=1e-8 * np.max(np.abs(q.delta_u)) + 1e-14
    )
    np.testing.assert_allclose(q.delta_q, resp.delta_q, atol=1e-8 * np.max(np.abs(q.delta_q)))
    np.testing.assert_allclose(q.delta_tau, resp.delta_tau, atol=1e-8 * np.max(np.abs(q.delta_tau)))
    np.testing.assert_allclose(q.delta_z, resp.delta_sigma, atol=0)  # rigid: z = z_r


@pytest.mark.parametrize("k_z", [np.inf, 0.05, 2.0])
def test_grasp_stiffness_is_spd_and_a_finite_difference_of_the_response(k_z):
    for g, s in _grasps():
        g = dataclasses.replace(g, k_z=k_z)
        if g.internal_forces(first=s).rank_G < 6:
            continue
        KG = grasp_stiffness_of(g, first=s)
        assert np.max(np.abs(KG - KG.T)) <= 1e-12 * np.max(np.abs(KG))
        ev = np.linalg.eigvalsh(KG)
        assert ev[0] > 0  # rank G = 6: positive definite
        # finite difference: the object's displacement under small external wrenches
        h = 1e-3
        base = grasp_quasistatic(g, np.zeros(s), first=s).delta_u
        dU = np.column_stack(
            [
                (grasp_quasistatic(g, np.zeros(s), first=s, w_ext=h * e).delta_u - base) / h
                for e in np.eye(6)
            ]
        )
        np.testing.assert_allclose(np.linalg.inv(dU), KG, rtol=1e-6, atol=1e-6 * np.max(np.abs(KG)))


def test_synergy_compliance_softens_the_grasp():
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    S = g.synergy_matrix(first=3)
    K_rigid = grasp_stiffness(g.G, g.K)
    K_soft = grasp_stiffness_of(dataclasses.replace(g, k_z=0.01), first=3)
    # series compliance: K_rigid - K_soft is positive semidefinite (and nonzero)
    ev = np.linalg.eigvalsh(K_rigid - K_soft)
    assert ev[0] > -1e-9 * np.max(np.abs(K_rigid)) and ev[-1] > 1e-6 * np.max(np.abs(K_rigid))
    # commanding a compliant synergy: the actual activation lags, delta_z = z_r - C_z sigma
    q = grasp_quasistatic(dataclasses.replace(g, k_z=0.01), np.array([0.1, 0.0, 0.0]), first=3)
    np.testing.assert_allclose(q.delta_z, [0.1, 0, 0] - q.delta_sigma / 0.01, atol=1e-12)
    assert S.shape == (15, 3)


def test_quasistatic_response_needs_rank_6():
    rng = np.random.default_rng(0)
    g = random_grasp(rng, n_contacts=1, n_synergies=3)
    with pytest.raises(Exception, match="rank G < 6"):
        quasistatic_response(g.G, g.J, g.C_s_matrix, g.C_q_matrix, g.synergy_matrix(), np.ones(3))


@pytest.mark.parametrize("case", range(5))
def test_rigid_body_motions_change_no_contact_force(case):
    from synergrasp.model.compliance import rigid_body_motions

    g, s = list(_grasps())[case]
    S = g.synergy_matrix(first=min(s + 4, g.S_full.shape[1]))  # more synergies than e_s
    rb = rigid_body_motions(g.G, g.J, g.K, S)
    model = g.internal_forces(S=S)
    assert rb.Z_rb.shape[1] == S.shape[1] - model.e_s  # (29)
    for i in range(rb.Z_rb.shape[1]):
        q = quasistatic_response(g.G, g.J, g.C_s_matrix, g.C_q_matrix, S, rb.Z_rb[:, i])
        scale = np.max(np.abs(g.K @ g.J @ S))
        assert np.max(np.abs(q.delta_lambda)) < 1e-9 * scale
        np.testing.assert_allclose(q.delta_u, rb.U_rb[:, i], atol=1e-9 * np.max(np.abs(rb.U_rb)))
        np.testing.assert_allclose(q.delta_q, rb.Q_rb[:, i], atol=1e-9)
        # the contacts move as points of the rigid object: J S z = G^T u
        np.testing.assert_allclose(g.J @ S @ rb.Z_rb[:, i], g.G.T @ rb.U_rb[:, i], atol=1e-9)
