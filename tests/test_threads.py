"""Concurrent calls from a thread pool give the results of serial calls (forces/conic.py:
the default solver cache is per thread; an explicitly shared cache is locked per solver)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from synergrasp import SolverCache, force_closure, load_grasp, optimize_forces

GRASPS = Path(__file__).parents[1] / "examples" / "grasps"
COSTS = ("f2", "finf", "tau2", "eta2")


@pytest.fixture(scope="module")
def jobs():
    grasps = [load_grasp(GRASPS / n) for n in ("power_six_contacts.toml", "precision_sphere.toml")]
    out = []
    for g in grasps:
        n_syn = g.S_full.shape[1]
        for k in range(1, n_syn + 1):
            out += [(g, k, cost) for cost in COSTS] + [(g, k, "closure")]
    return out * 8  # ~ 8 threads x 100 calls


def _call(job, cache=None):
    g, k, what = job
    if what == "closure":
        r = force_closure(g, first=k, cache=cache)
        return r.status.value, r.margin
    r = optimize_forces(g, what, first=k, cache=cache)
    return r.status.value, r.value


def _assert_same(serial, parallel):
    assert len(serial) == len(parallel)
    for (st, v), (st_p, v_p) in zip(serial, parallel, strict=True):
        assert st == st_p
        if v is None:
            assert v_p is None
        else:
            assert v_p == pytest.approx(v, rel=1e-8, abs=1e-12)


def test_default_cache_from_eight_threads_equals_serial(jobs):
    assert len(jobs) >= 800
    serial = [_call(j) for j in jobs]
    with ThreadPoolExecutor(8) as pool:
        parallel = list(pool.map(_call, jobs))
    _assert_same(serial, parallel)
    assert {"force_closure", "not_force_closure", "optimal"} <= {s for s, _ in serial}


def test_a_shared_explicit_cache_is_safe(jobs):
    shared = SolverCache()
    serial = [_call(j, SolverCache()) for j in jobs[:300]]
    with ThreadPoolExecutor(8) as pool:
        parallel = list(pool.map(lambda j: _call(j, shared), jobs[:300]))
    _assert_same(serial, parallel)
