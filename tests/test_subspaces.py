"""Internal-force subspaces (11)-(31): invariants, two algorithms, the full quasi-static model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from synergrasp import efficient_internal_forces, internal_forces, synergy_response
from synergrasp.linalg import projector


def _selections(n: int):
    return [1, max(1, n // 3), max(1, (2 * n) // 3), n]


def test_subspace_invariants_on_random_grasps(random_grasps):
    checked_full_rank = 0
    for g in random_grasps:
        for s in _selections(g.n):
            m = g.internal_forces(first=s)
            scale_f = 1.0  # bases are orthonormal
            if m.rank_G == 6:
                np.testing.assert_allclose(m.G @ m.G_KR, np.eye(6), atol=1e-9)
                checked_full_rank += 1
            else:  # G G_K^R projects onto range(G)
                Pg = projector(m.G)
                np.testing.assert_allclose(m.G @ m.G_KR, Pg, atol=1e-9)
            for B in (m.E_s, m.P_s, m.A, m.E, m.P):
                assert np.abs(m.G @ B).max(initial=0.0) < 1e-10 * scale_f
            assert np.abs((m.J @ m.S).T @ m.P_s).max(initial=0.0) < 1e-10 * np.abs(m.J).max()
            assert np.abs(m.J.T @ m.P).max(initial=0.0) < 1e-10 * np.abs(m.J).max()
            # h = e_s + p_s and h = e + p
            assert m.h == m.e_s + m.p_s
            assert m.h == m.e + m.p
            b = m.rank_bounds()
            assert b["holds"], (m.ranks(), b)
            assert b["lower"] <= m.e_s <= b["upper"]
            # E_s lies inside E (synergies can only restrict)
            if m.e_s:
                np.testing.assert_allclose(projector(m.E) @ m.E_s, m.E_s, atol=1e-9)
    assert checked_full_rank > 20


def test_e_s_plateaus_at_e(random_grasps):
    """Adding synergies grows e_s by at most one each time, and never beyond e (30)."""
    for g in random_grasps:
        es = [g.internal_forces(first=s).e_s for s in range(1, g.n + 1)]
        e = g.internal_forces().e
        assert es[-1] == e
        assert all(0 <= b - a <= 1 for a, b in itertools.pairwise(es))
        assert max(es) <= e


def test_efficient_algorithm_spans_the_same_subspace(random_grasps):
    """range E_s from (12) = range E_s from (22): projectors agree."""
    n_cmp = 0
    for g in random_grasps:
        for s in _selections(g.n):
            m = g.internal_forces(first=s)
            eb = efficient_internal_forces(m.G, m.J, m.K, m.S)
            assert eb.E_s.shape[1] == m.e_s
            np.testing.assert_allclose(projector(eb.E_s), projector(m.E_s), atol=1e-9)
            assert np.abs(eb.Q_s @ eb.B_s).max(initial=0.0) < 1e-9 * np.abs(eb.Q_s).max()
            n_cmp += 1
    assert n_cmp > 40


def _solve_quasi_static(g, S, d_sigma):
    """Solve the full linear quasi-static equations for a synergy command, w_E = 0:

    delta_f = K_s (J delta_q - G^T delta_u)      (contact springs, K_s = C_s^-1)
    delta_q = S delta_sigma - C_q J^T delta_f     (compliant joints)
    G delta_f = 0                                 (object equilibrium)
    """
    G, J = g.G, g.J
    c, n = J.shape
    Ks = np.linalg.inv(g.C_s_matrix)
    Cq = g.C_q_matrix
    # unknowns [delta_q (n), delta_u (6), delta_f (c)]
    A = np.zeros((c + n + 6, n + 6 + c))
    rhs = np.zeros(c + n + 6)
    A[:c, :n] = -Ks @ J
    A[:c, n : n + 6] = Ks @ G.T
    A[:c, n + 6 :] = np.eye(c)
    A[c : c + n, :n] = np.eye(n)
    A[c : c + n, n + 6 :] = Cq @ J.T
    rhs[c : c + n] = S @ d_sigma
    A[c + n :, n + 6 :] = G
    sol = np.linalg.solve(A, rhs)
    return sol[:n], sol[n : n + 6], sol[n + 6 :]


def test_synergy_command_reproduces_the_internal_force(random_grasps):
    """delta_sigma from (23) in the full quasi-static equations yields E_s y; (25)-(28) agree."""
    rng = np.random.default_rng(5)
    done = 0
    for g in random_grasps:
        for s in _selections(g.n):
            m = g.internal_forces(first=s)
            if m.rank_G < 6 or m.e_s == 0:
                continue
            y = rng.normal(size=m.e_s)
            r = synergy_response(m, y, g.C_q_matrix)
            dq, du, df = _solve_quasi_static(g, m.S, r.delta_sigma)
            scale = np.abs(r.f).max()
            np.testing.assert_allclose(df, m.E_s @ y, atol=1e-8 * scale)
            np.testing.assert_allclose(dq, r.delta_q, atol=1e-8 * np.abs(r.delta_q).max())
            np.testing.assert_allclose(
                g.J.T @ df, r.delta_tau, atol=1e-8 * scale * np.abs(g.J).max()
            )
            np.testing.assert_allclose(du, r.delta_xi_E, atol=1e-8 * max(np.abs(du).max(), 1e-12))
            np.testing.assert_allclose(r.delta_eta, m.S.T @ r.delta_tau, atol=1e-14)
            np.testing.assert_allclose(r.delta_q_r, m.S @ r.delta_sigma, atol=1e-15)
            done += 1
    assert done > 20


def test_subset_and_user_matrix_selections(precision_grasp):
    g = precision_grasp
    m_sub = g.internal_forces(subset=[1, 3, 4])
    m_mat = g.internal_forces(S=g.S_full[:, [0, 2, 3]])
    np.testing.assert_allclose(projector(m_sub.E_s), projector(m_mat.E_s), atol=1e-12)
    assert m_sub.s == 3
    m_all = internal_forces(g.G, g.J, g.K)  # S omitted: fully actuated
    assert m_all.e_s == m_all.e == 3


def test_precision_example_has_the_cherry_structure(precision_grasp):
    """The example precision grasp has the paper's cherry structure: c=9, rank G=6, h=e=3, p=0."""
    r = precision_grasp.internal_forces().ranks()
    assert (r["c"], r["rank_G"], r["h"], r["e"], r["p"]) == (9, 6, 3, 3, 0)
    es = [precision_grasp.internal_forces(first=s).e_s for s in range(1, 16)]
    assert es == [1, 2] + [3] * 13


def test_rank_tolerance_is_the_callers(precision_grasp):
    g = precision_grasp
    sv = np.linalg.svd(g.G, compute_uv=False)
    tight = g.internal_forces(tol=0.5 * sv[-1] / sv[0])
    loose = g.internal_forces(tol=2.0 * sv[-1] / sv[0])
    assert tight.rank_G == 6 and loose.rank_G == 5


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"first": 0}, "synergies: expected a number of synergies 1..15, got 0"),
        ({"first": 16}, "synergies: expected a number of synergies 1..15, got 16"),
        ({"subset": [0, 2]}, "subset: expected synergy indices 1..15, got 0"),
        ({"subset": [2, 2]}, r"subset: expected distinct synergy indices, got \[2, 2\]"),
        ({"subset": []}, "subset: expected at least one synergy index, got an empty list"),
        ({"S": np.ones((14, 2))}, "S: expected a synergy matrix with 15 rows"),
        ({"S": np.full((15, 2), np.inf)}, r"S: expected finite numbers, got inf at index \(0, 0\)"),
    ],
)
def test_bad_synergy_selection(precision_grasp, kwargs, message):
    with pytest.raises(ValueError, match=message):
        precision_grasp.internal_forces(**kwargs)
