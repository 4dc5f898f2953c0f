"""The compiled interior-point method (C, ``synergrasp.forces.batch._ipm``): analytic cone
programs with their exact optimum and status, results independent of the thread split and of
the batch an instance is solved in, and the batched path without the compiled library (every
instance by Clarabel, one warning, the same numbers)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from synergrasp.errors import SynergraspWarning
from synergrasp.forces.batch import ipm
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import CONVERGED, MISSING_MESSAGE, UNAVAILABLE, solve_cone_batch
from synergrasp.forces.batch.solve import CLARABEL, batched_force_closure, batched_gfo
from synergrasp.io.grasp_file import load_grasp
from test_batch import _random_cone_programs

ROOT = __import__("pathlib").Path(__file__).parents[1]
POWER = ROOT / "examples" / "grasps" / "power_six_contacts.toml"


def test_the_compiled_method_is_built():
    # CI and every install with a C compiler build it (setup.py); without it the batched path
    # is Clarabel only (test below)
    assert ipm.available()


def _projection_program(p):
    """min t s.t. ||x - p|| <= t, x ∈ Q^3: variables (x, t), rows (t, x - p) then x."""
    G = np.zeros((7, 4))
    h = np.zeros(7)
    G[0, 3] = -1.0  # s_0 = t
    G[1:4, :3] = -np.eye(3)  # s_1..3 = x - p
    h[1:4] = -p
    G[4:7, :3] = -np.eye(3)  # s_4..6 = x
    return G, h, np.array([0.0, 0.0, 0.0, 1.0])


def test_projection_onto_a_second_order_cone():
    # p = (p0, p1): ||p1|| > |p0| projects onto ((p0 + ||p1||) / 2) (1, p1 / ||p1||) at the
    # distance | ||p1|| - p0 | / sqrt(2); a p inside the cone is its own projection
    cases = [
        (np.array([0.0, 3.0, 4.0]), np.array([2.5, 1.5, 2.0]), 5.0 / np.sqrt(2.0)),
        (np.array([1.0, 0.0, 2.0]), np.array([1.5, 0.0, 1.5]), 1.0 / np.sqrt(2.0)),
        (np.array([-1.0, 2.0, 0.0]), np.array([0.5, 0.5, 0.0]), 3.0 / np.sqrt(2.0)),
        (np.array([2.0, 1.0, -1.0]), np.array([2.0, 1.0, -1.0]), 0.0),
    ]
    progs = [_projection_program(p) for p, _, _ in cases]
    G = np.stack([g for g, _, _ in progs])
    h = np.stack([hh for _, hh, _ in progs])
    x, _, _, st, it = solve_cone_batch(G, h, progs[0][2], 0, [4, 3])
    assert list(st) == [CONVERGED] * 4
    for b, (p, proj, dist) in enumerate(cases):
        assert x[b, 3] == pytest.approx(dist, abs=1e-8)  # the optimum, to the gap tolerance
        # the minimiser only to ~sqrt(gap): t - ||x - proj|| grows quadratically off it
        assert x[b, :3] == pytest.approx(proj, abs=1e-4)
        assert (
            np.linalg.norm(x[b, :3] - p) <= x[b, 3] + 1e-9
            and x[b, 0] >= np.linalg.norm(x[b, 1:3]) - 1e-9
        )
        assert 0 < it[b] < 30


def test_a_linear_program_with_a_known_optimum():
    # min x1 + x2 s.t. x >= 0, x1 + 2 x2 >= 2: optimum 1 at (0, 1)
    G = np.array([[[-1.0, 0.0], [0.0, -1.0], [-1.0, -2.0]]])
    h = np.array([[0.0, 0.0, -2.0]])
    x, _, z, st, _ = solve_cone_batch(G, h, np.array([1.0, 1.0]), 3, [])
    assert st[0] == CONVERGED
    assert x[0] == pytest.approx([0.0, 1.0], abs=1e-8)
    # the unique dual: G^T z = -c with z >= 0 and z_2 s_2 = 0 -> z = (0.5, 0, 0.5)
    assert z[0] == pytest.approx([0.5, 0.0, 0.5], abs=1e-8)


def _seeded_batch(B=300, seed=11):
    """Strictly feasible, bounded programs (nx = 5, cones 3, 3, 4, 6), as test_batch.py's."""
    G, h, c, l = _random_cone_programs(np.random.default_rng(seed), B, 5, [3, 3, 4, 6])
    return G, h, c, l, [3, 3, 4, 6]


def test_results_do_not_depend_on_the_thread_count_or_the_batch():
    G, h, c, l, q = _seeded_batch()
    before = ipm.get_num_threads()
    out = {}
    try:
        for n in (1, 2, 5):
            ipm.set_num_threads(n)
            out[n] = solve_cone_batch(G, h, c, l, q)
    finally:
        ipm.set_num_threads(before)
    assert np.all(out[1][3] == CONVERGED)
    for n in (2, 5):
        for a, b in zip(out[1], out[n], strict=True):
            assert np.array_equal(a, b)  # bit for bit
    # each instance alone (a batch of one, the calling thread) gives the same bits
    for b in (0, 17, 150, 299):
        alone = solve_cone_batch(G[b : b + 1], h[b : b + 1], c, l, q)
        for a, full in zip(alone, out[5], strict=True):
            assert np.array_equal(a[0], full[b])


_WITHOUT_LIBRARY = """
import json, sys, warnings
sys.modules["synergrasp.forces.batch._ipm"] = None  # an install without a C compiler
from synergrasp.forces.batch import ipm
from test_ipm_compiled import run_subsets
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    out = run_subsets()
out["available"] = ipm.available()
out["warnings"] = [(c.category.__name__, str(c.message)) for c in w]
print(json.dumps(out))
"""


def run_subsets():
    """Closure and f2 optimisation of 141 synergy subsets of the power grasp, batched."""
    g = load_grasp(POWER)
    model = shared_model(g.G, g.J, g.K)
    subsets = list(itertools.combinations(range(15), 3))[:40]
    subsets += list(itertools.combinations(range(15), 9))[::50]
    E, _ = subset_bases(model, g.S_full, subsets)
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    res = batched_gfo(
        E, g.contact_types, g.mu, g.mu_t, model.rank_G, "f2", model.G_KR @ g.w_E,
        g.f_min, g.f_max, closure=cl,
    )  # fmt: skip
    return {
        "closure": [str(s) for s in cl.status],
        "margin": [float(v) for v in cl.margin],
        "status": [str(s) for s in res.status],
        "value": [float(v) for v in res.value],
        "solver": sorted({str(s) for s in (*cl.solver, *res.solver)}),
        "fallback": sorted({str(s) for s in (*cl.fallback, *res.fallback) if s is not None}),
    }


@pytest.mark.slow
def test_without_the_compiled_library_every_instance_goes_to_clarabel():
    r = subprocess.run(
        [sys.executable, "-c", _WITHOUT_LIBRARY],
        capture_output=True, text=True, timeout=600, cwd=ROOT / "tests",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout)
    assert out["available"] is False
    assert out["warnings"] == [["SynergraspWarning", MISSING_MESSAGE]]  # once, not per call
    assert out["fallback"] == ["interior-point method: compiled method not built"]
    assert set(out["solver"]) <= {CLARABEL, "none"}
    ref = run_subsets()  # the compiled method with its certificates, in this process
    assert out["closure"] == ref["closure"] and out["status"] == ref["status"]
    np.testing.assert_allclose(out["margin"], ref["margin"], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(out["value"], ref["value"], rtol=1e-6, atol=1e-7)
    assert "force_closure" in out["closure"] and "optimal" in out["status"]


def test_missing_library_gives_nan_and_the_status(monkeypatch):
    monkeypatch.setattr(ipm, "_ipm", None)
    monkeypatch.setattr(ipm, "_warned", False)
    G, h, c, l, q = _seeded_batch(B=3)
    with pytest.warns(SynergraspWarning) as rec:
        x, s, z, st, it = solve_cone_batch(G, h, c, l, q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solve_cone_batch(G, h, c, l, q)  # warned once per process
    assert [str(w.message) for w in rec] == [MISSING_MESSAGE]
    assert list(st) == [UNAVAILABLE] * 3 and list(it) == [0, 0, 0]
    assert np.all(np.isnan(x)) and np.all(np.isnan(s)) and np.all(np.isnan(z))
