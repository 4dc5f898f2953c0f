"""The subset bases' Gram-Schmidt path (`forces.batch.bases._prefix_bases`) against the core's
SVD-based `internal_forces`, on seeded random grasps, near-singular subsets and several models."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from synergrasp.forces.batch import bases
from synergrasp.forces.batch.bases import model_subset_bases, shared_model, subset_bases
from synergrasp.linalg import projector
from synergrasp.model.random import random_grasp
from synergrasp.model.subspaces import internal_forces


def _check_against_core(model, S_full, subsets, E, e_s):
    for sub, Eb, e in zip(subsets, E, e_s, strict=True):
        core = internal_forces(model.G, model.J, model.K, S_full[:, list(sub)], model.tol)
        assert e == core.e_s == Eb.shape[1], sub
        np.testing.assert_allclose(Eb.T @ Eb, np.eye(e), atol=1e-12)
        np.testing.assert_allclose(projector(Eb), projector(core.E_s), atol=1e-9)


def _paths(monkeypatch, *args):
    """The bases with and without the Gram-Schmidt path, and how many it decided."""
    calls = []
    real = bases._prefix_bases

    def counted(*a):
        done = real(*a)
        calls.append(int(done.sum()))
        return done

    monkeypatch.setattr(bases, "_prefix_bases", counted)
    fast = model_subset_bases(*args)
    monkeypatch.setattr(bases, "PREFIX_BASES", False)
    svd = model_subset_bases(*args)
    return fast, svd, calls[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gram_schmidt_bases_equal_the_core_on_random_grasps(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    g = random_grasp(rng, n_contacts=int(rng.integers(3, 6)))
    model = shared_model(g.G, g.J, g.K)
    n = g.S_full.shape[1]
    # every subset of up to 4 synergies, in a shuffled order, some with unsorted columns
    subsets = [
        list(t) for k in range(1, min(n, 4) + 1) for t in itertools.combinations(range(n), k)
    ]
    subsets = [subsets[i] for i in rng.permutation(len(subsets))]
    for sub in subsets[::3]:
        sub.reverse()
    (E, e_s), (_, e0), n_gs = _paths(monkeypatch, [model], g.S_full, [0] * len(subsets), subsets)
    np.testing.assert_array_equal(e_s, e0)
    assert n_gs > 0
    _check_against_core(model, g.S_full, subsets, E, e_s)


def test_rank_deficient_and_near_singular_subsets_go_to_the_svd(monkeypatch):
    rng = np.random.default_rng(5)
    g = random_grasp(rng, n_contacts=4)
    model = shared_model(g.G, g.J, g.K)
    S = g.S_full[:, :3]
    u = rng.standard_normal(S.shape[0])
    # column 3 = column 0 (rank deficient); 4: column 0 + 1e-12 u (below rtol = 1e-9 relative:
    # rank deficient by the core's rule); 5: column 0 + 1e-8 u (full rank, but within
    # CERTIFY_FACTOR of the threshold: the SVD decides); 6: a repeated column in one subset
    S_full = np.column_stack([S, S[:, 0], S[:, 0] + 1e-12 * u, S[:, 0] + 1e-8 * u])
    subsets = [[0, 1], [0, 3], [1, 0, 4], [0, 5], [2, 2], [5], [0, 1, 2]]
    (E, e_s), (_, e0), n_gs = _paths(monkeypatch, [model], S_full, [0] * 7, subsets)
    np.testing.assert_array_equal(e_s, e0)
    _check_against_core(model, S_full, subsets, E, e_s)
    assert n_gs == 3  # [0, 1], [5] and [0, 1, 2]; every other subset by the SVD
    assert e_s.tolist() == [2, 1, 2, 2, 1, 1, 3]


def test_several_models_share_one_pass():
    rng = np.random.default_rng(11)
    g = random_grasp(rng, n_contacts=3)
    models = [shared_model(g.G, g.J, g.K * k) for k in (1.0, 2.5)]
    subsets = [[0], [0, 1], [1, 2], [0, 1, 2], [0, 1], [0, 1]]
    which = [0, 1, 1, 0, 0, 1]
    E, e_s = model_subset_bases(models, g.S_full, which, subsets)
    for m in range(2):
        at = [i for i, w in enumerate(which) if w == m]
        _check_against_core(
            models[m], g.S_full, [subsets[i] for i in at], [E[i] for i in at], e_s[at]
        )
    # the same subset of one model, asked twice, gets the same basis; a scaled K the same range
    np.testing.assert_array_equal(E[1], E[5])
    np.testing.assert_allclose(E[1] @ E[1].T, E[4] @ E[4].T, atol=1e-12)


def test_power_grasp_all_subsets_rank_and_range(monkeypatch):
    from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    model = shared_model(g.G, g.J, g.K)
    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)]
    (E, e_s), (E0, e0), n_gs = _paths(monkeypatch, [model], g.S_full, [0] * len(subsets), subsets)
    np.testing.assert_array_equal(e_s, e0)
    assert n_gs == len(subsets) - 121  # the subsets of 13-15 synergies have rank 12 < s
    for i in range(0, len(subsets), 97):
        np.testing.assert_allclose(E[i] @ E[i].T, E0[i] @ E0[i].T, atol=1e-10)
    E1, _ = subset_bases(model, g.S_full, subsets[:50])
    for a, b in zip(E1, E[:50], strict=True):
        np.testing.assert_allclose(a @ a.T, b @ b.T, atol=1e-12)


def test_margin_programs_without_refinement_decide_as_with_it(monkeypatch):
    """``solve.MARGIN_REFINE = 0`` against one refinement step, on 2,000 seeded random subsets
    of the power grasp: the same statuses and solvers, margins within 1e-10."""
    from synergrasp.forces.batch import solve
    from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    model = shared_model(g.G, g.J, g.K)
    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)]
    pick = np.random.default_rng(3).choice(len(subsets), 2000, replace=False)
    E, _ = subset_bases(model, g.S_full, [subsets[i] for i in pick])
    args = (E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    assert solve.MARGIN_REFINE == 0
    fast = solve.batched_force_closure(*args)
    monkeypatch.setattr(solve, "MARGIN_REFINE", 1)
    ref = solve.batched_force_closure(*args)
    np.testing.assert_array_equal(fast.status, ref.status)
    np.testing.assert_array_equal(fast.solver, ref.solver)
    np.testing.assert_allclose(fast.margin, ref.margin, rtol=0, atol=1e-10)
    assert np.mean(fast.solver == "batched") > 0.99


@pytest.mark.parametrize("cost", ["f2", "eta2"])
def test_shared_instances_layouts_group_by_size_and_cost_rows(cost):
    """``SharedInstances.layouts``: every instance of e_s >= 1 in exactly one group, in order,
    keyed by e_s (and the engaged synergies for eta2), keys ascending — against a dict built
    instance by instance."""
    from synergrasp.forces.batch.instances import shared_instances
    from synergrasp.forces.gfo_program import Cost

    rng = np.random.default_rng(8)
    g = random_grasp(rng, n_contacts=4)
    model = shared_model(g.G, g.J, g.K)
    n = g.S_full.shape[1]
    subsets = [list(rng.choice(n, int(rng.integers(1, 5)), replace=False)) for _ in range(60)]
    E, _ = subset_bases(model, g.S_full, subsets)
    E = list(E) + [np.zeros((g.c, 0))]  # e_s = 0: no program
    S = [g.S_full[:, s] for s in subsets] + [g.S_full[:, :1]]
    inst = shared_instances(
        E, g.contact_types, g.mu, g.mu_t, model.rank_G, J=g.J, S_list=S, cost=Cost.parse(cost)
    )
    for gfo in (False, True):
        ref: dict = {}
        for i, Eb in enumerate(E):
            if Eb.shape[1] >= 1:
                key = (Eb.shape[1], S[i].shape[1]) if gfo and cost == "eta2" else (Eb.shape[1],)
                ref.setdefault(key, []).append(i)
        got = inst.layouts(gfo)
        assert list(got) == sorted(ref)
        assert {k: v.tolist() for k, v in got.items()} == ref


@pytest.mark.parametrize("bad", [-1, 99])
def test_column_indices_out_of_range_are_an_input_error(bad):
    from synergrasp.errors import InputError

    g = random_grasp(np.random.default_rng(0), n_contacts=3)
    model = shared_model(g.G, g.J, g.K)
    n = g.S_full.shape[1]
    with pytest.raises(InputError) as err:
        subset_bases(model, g.S_full, [[0], [1, bad]])
    assert str(err.value) == (
        f"subsets: expected 0-based column indices of S_full (0 to {n - 1}), got {bad}; "
        "pass each subset as the columns it engages"
    )


def test_subsets_spanning_range_F_share_one_basis_and_one_program(monkeypatch):
    """The power grasp's 576 subsets with e_s = rank F = 12 get one basis object, the core's
    ``E`` (range F); the batched solvers solve their programs once, and every result equals
    what each subset gets with its own basis (statuses, solvers; margins and optima to 1e-9)."""
    from synergrasp.forces.batch import solve
    from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    model = shared_model(g.G, g.J, g.K)
    subsets = [t for k in range(10, 16) for t in itertools.combinations(range(15), k)]
    E, e_s = subset_bases(model, g.S_full, subsets)
    full = np.nonzero(e_s == 12)[0]
    assert full.size == 576 and len({id(E[i]) for i in full}) == 1
    core_E = internal_forces(model.G, model.J, model.K, g.S_full, model.tol).E
    np.testing.assert_allclose(projector(E[full[0]]), projector(core_E), atol=1e-12)

    counted = []
    real = solve.solve_cone_batch

    def counting(G, *a, **k):
        counted.append(G.shape[0])
        return real(G, *a, **k)

    from synergrasp.forces.batch import gfo_pass

    monkeypatch.setattr(solve, "solve_cone_batch", counting)  # margin programs
    monkeypatch.setattr(gfo_pass, "solve_cone_batch", counting)  # GFO programs
    args = (g.contact_types, g.mu, g.mu_t, model.rank_G)
    f0 = model.G_KR @ g.w_E

    def run(E):
        counted.clear()
        cl = solve.batched_force_closure(E, *args)
        res = solve.batched_gfo(E, *args, "f2", f0, g.f_min, g.f_max, closure=cl)
        return cl, res, sum(counted)

    cl, res, n_shared = run(E)
    monkeypatch.setattr(bases, "SHARE_FULL_RANGE", False)
    E_own, _ = subset_bases(model, g.S_full, subsets)
    assert len({id(E_own[i]) for i in full}) == 576
    cl0, res0, n_own = run(E_own)
    assert n_own - n_shared >= 2 * 575  # one margin and one GFO program instead of 576 each
    np.testing.assert_array_equal(cl.status, cl0.status)
    np.testing.assert_array_equal(res.status, res0.status)
    np.testing.assert_array_equal(cl.solver, cl0.solver)
    np.testing.assert_allclose(cl.margin, cl0.margin, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.value, res0.value, rtol=1e-9)
    assert np.all(cl.margin[full] == cl.margin[full[0]])
