"""The phase-one infeasibility certificate of the batched GFO (`certificates.infeasible_gfo`):
analytic cases, and the batched statuses against the Clarabel path on a grasp with a load."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from synergrasp.forces.batch import solve
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.certificates import infeasible_gfo
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp

EXAMPLES = __import__("pathlib").Path(__file__).parents[1] / "examples" / "grasps"


def test_two_fingers_analytic():
    cones = contact_cones(["hard_finger", "hard_finger"], 0.5, 0.01)
    f0 = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, -1.0]])  # normals 1 N and -1 N
    # y moves the normals in opposite directions: f_n1 + f_n2 = 0 < 2 f_min for every y
    E_out = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, -1.0]]).T[None] / np.sqrt(2)
    # y moves both normals up: f = f0 + y (0, 0, 1, 0, 0, 1) / sqrt(2) is inside both cones
    E_in = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]]).T[None] / np.sqrt(2)
    assert infeasible_gfo(cones, E_out, f0, 0.1).tolist() == [True]
    assert infeasible_gfo(cones, E_in, f0, 0.1).tolist() == [False]
    # a tangential load larger than mu times any normal force the synergies can add
    f0_t = np.array([[5.0, 0.0, 1.0, 0.0, 0.0, 1.0]])
    E_t = np.array([[0.0, 0.0, 0.0, 0.0, 1.0, 0.0]]).T[None]  # only a tangent of contact 2
    assert infeasible_gfo(cones, E_t, f0_t, 0.1).tolist() == [True]
    # feasible exactly at the boundary of f_min (t* = 0): never certified infeasible
    E_b = np.array([[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]]).T[None]
    f0_b = np.array([[0.0, 0.0, 0.1, 0.0, 0.0, 0.1]])
    assert infeasible_gfo(cones, E_b, f0_b, 0.1).tolist() == [False]
    # per-instance cone scales (own mu): the tangential load fits mu = 6, not mu = 0.5
    E2 = np.repeat(E_t, 2, axis=0)
    F2 = np.repeat(np.array([[5.0, 0.0, 1.0, 0.0, 0.0, 1.0]]), 2, axis=0)
    scale = np.stack([contact_cones(["hard_finger"] * 2, mu, 0.01).scale for mu in (0.5, 6.0)])
    assert infeasible_gfo(cones, E2, F2, 0.1, scale).tolist() == [True, False]


@pytest.mark.parametrize("certify", [True, False])
def test_loaded_grasp_statuses_equal_the_clarabel_path(certify, monkeypatch):
    """close_sphere (gravity on the object): the batched GFO's statuses and optima equal the
    Clarabel path's on 400 seeded subsets, with and without the phase-one certificate; the
    infeasible not-force-closure GFOs are decided by the batch either way (without the
    certificate by the method's Farkas ray), and by Clarabel when neither proof is accepted."""
    monkeypatch.setattr(solve, "CERTIFY_INFEASIBLE", certify)
    g = load_grasp(EXAMPLES / "close_sphere.toml")
    model = shared_model(g.G, g.J, g.K)
    n = g.S_full.shape[1]
    subsets = [t for k in range(1, n + 1) for t in itertools.combinations(range(n), k)]
    pick = np.random.default_rng(4).choice(len(subsets), 400, replace=False)
    subs = [subsets[i] for i in pick]
    E, _ = subset_bases(model, g.S_full, subs)
    f0 = model.G_KR @ g.w_E
    args = (g.contact_types, g.mu, g.mu_t, model.rank_G)
    cl = solve.batched_force_closure(E, *args)
    res = solve.batched_gfo(E, *args, "f2", f0, g.f_min, g.f_max, closure=cl)
    ref = [optimize_forces_arrays(Eb, *args, "f2", f0, g.f_min, g.f_max, cache=None) for Eb in E]
    assert [r.status.value for r in ref] == res.status.tolist()
    for r, v in zip(ref, res.value, strict=True):
        if r.value is not None:
            assert v == pytest.approx(r.value, rel=1e-6)
    nfc = res.status == "not_force_closure"
    assert nfc.sum() > 50
    # with the phase-one certificate or, without it, by the method's own Farkas ray
    # (ipm.INFEASIBLE): every infeasible not-force-closure GFO is decided by the batch
    assert np.all(res.solver[nfc] == solve.BATCHED)
    if not certify:
        from synergrasp.forces.batch import gfo_pass

        monkeypatch.setattr(gfo_pass, "INFEASIBLE_RADIUS", math.inf)  # no proof accepted
        res = solve.batched_gfo(E, *args, "f2", f0, g.f_min, g.f_max, closure=cl)
        assert [r.status.value for r in ref] == res.status.tolist()
        assert np.all(res.solver[nfc] == solve.CLARABEL)
