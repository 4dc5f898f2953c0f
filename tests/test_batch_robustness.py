"""The batched path never crashes, and agrees with the Clarabel path where it used to.

Every synergy subset of the six-contact power grasp with cost eta2 and mu = 0.9 used to end in a
``ZeroDivisionError`` inside the compiled solver: on two subsets ({1,2,3,8,11,15} and
{2,4,5,6,10,11,12,14,15}) the dual residual stalled above its tolerance, the iterate ran into a
friction cone's boundary to working precision and the Nesterov-Todd scaling divided by zero
(:mod:`synergrasp.forces.batch.ipm`). Here a sweep over every cost and a range of mu, its subsets
including the second of those, runs to the end, and every row equals the Clarabel path's.
"""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.batch.ipm import (
    CONVERGED,
    NON_FINITE,
    NOT_INTERIOR,
    STATUS_NAMES,
    ZERO_PIVOT,
    solve_cone_batch,
)
from synergrasp.forces.batch.solve import CLARABEL, batched_gfo, fallback_reason
from synergrasp.forces.closure import force_closure_arrays
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.sweep_file import load_sweep
from synergrasp.sweep.chunk import run_chunk

ROOT = __import__("pathlib").Path(__file__).parents[1]
POWER = ROOT / "examples" / "grasps" / "power_six_contacts.toml"
MUS = [0.5, 0.9, 1.3]
COSTS = ["f2", "finf", "tau2", "eta2"]


@pytest.fixture(scope="module")
def sweep_rows(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "power.toml").write_text(POWER.read_text())
    (d / "s.toml").write_text(
        'name = "robust"\ngrasp = "power.toml"\nchunk_size = 4000\n'
        '[subsets]\nmode = "all"\nfrom = [2, 4, 5, 6, 10, 11, 12, 14, 15]\n'
        f"[axes]\nmu = {MUS}\ncosts = {COSTS}\n".replace("'", '"')
    )
    sweep = load_sweep(d / "s.toml")
    tables = [run_chunk(sweep, i) for i in range(len(sweep.chunk_bounds()) - 1)]
    import pyarrow as pa

    return sweep, pa.concat_tables(tables).to_pandas()


def test_sweep_over_every_cost_and_mu_completes_and_matches_clarabel(sweep_rows):
    sweep, df = sweep_rows
    assert len(df) == 511 * len(MUS) * len(COSTS) == sweep.n_problems
    g = sweep.grasp
    crash = df[(df.subset == "2,4,5,6,10,11,12,14,15") & (df.cost == "eta2") & (df.mu == 0.9)]
    assert len(crash) == 1 and crash.gfo.iloc[0] == "optimal"
    cases = {}
    for row in df.itertuples():
        key = (row.subset, row.mu)
        if key not in cases:
            subset = [int(i) for i in row.subset.split(",")]
            m = g.internal_forces(subset=subset)
            cases[key] = (m, force_closure_arrays(m.E_s, g.contact_types, row.mu, g.mu_t, m.rank_G))
        m, cl = cases[key]
        assert row.closure == cl.status.value, (row.subset, row.mu)
        if cl.margin is not None:
            assert row.margin == pytest.approx(cl.margin, rel=1e-6, abs=1e-9)
        f0 = m.G_KR @ g.w_E
        ref = optimize_forces_arrays(
            m.E_s,
            g.contact_types,
            row.mu,
            g.mu_t,
            m.rank_G,
            row.cost,
            f0,
            g.f_min,
            g.f_max,
            m.J,
            m.S,
        )
        assert row.gfo == ref.status.value, (row.subset, row.mu, row.cost)
        if ref.value is not None:
            assert row.value == pytest.approx(ref.value, rel=1e-6), (row.subset, row.mu, row.cost)
        else:
            assert np.isnan(row.value)
    # both closure outcomes and an infeasible GFO occur: the comparison is not vacuous
    assert {"force_closure", "not_force_closure"} <= set(df.closure)
    assert {"optimal", "not_force_closure"} <= set(df.gfo)


def test_the_crashing_instance_converges_with_a_small_dual_residual():
    from synergrasp import load_grasp
    from synergrasp.forces.batch.bases import shared_model, subset_bases
    from synergrasp.forces.batch.programs import gfo_stack
    from synergrasp.forces.cones import contact_cones

    g = load_grasp(POWER)
    sub = [2, 4, 5, 6, 10, 11, 12, 14, 15]
    (E,), _ = subset_bases(shared_model(g.G, g.J, g.K), g.S_full, [[i - 1 for i in sub]])
    S = g.S_full[:, [i - 1 for i in sub]]
    cones = contact_cones(g.contact_types, 0.9, g.mu_t)
    W = S.T @ g.J.T
    W_unit = W / np.linalg.norm(W, 2)
    f0 = np.zeros((1, cones.c))  # w_E = 0 in this grasp file
    prog = gfo_stack(
        cones, E[None], f0, g.f_min, g.f_max, (W_unit @ E)[None], np.zeros((1, W.shape[0]))
    )
    x, s, z, status, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    assert status[0] == CONVERGED and it[0] < 30
    assert np.linalg.norm(np.einsum("bmn,bm->bn", prog.G, z)[0] + prog.c) <= 1e-9  # tol_feas
    assert s[0] @ z[0] < 1e-8
    m = g.internal_forces(subset=sub)
    ref = optimize_forces_arrays(
        m.E_s, g.contact_types, 0.9, g.mu_t, m.rank_G, "eta2", None, g.f_min, g.f_max, m.J, m.S
    )
    assert np.linalg.norm(W @ (E @ x[0, :-1])) == pytest.approx(ref.value, rel=1e-7)


def test_numerical_failures_are_statuses_not_exceptions():
    # rank-deficient G: the first Cholesky meets a zero pivot
    G = np.zeros((2, 4, 2))
    G[:, :, 0] = 1.0
    h = np.ones((2, 4))
    _, _, _, st, _ = solve_cone_batch(G, h, np.array([1.0, 0.0]), 4, [])
    assert list(st) == [ZERO_PIVOT, ZERO_PIVOT]
    # non-finite data: a non-finite residual, reported, not raised
    G = np.tile(np.eye(3)[None], (1, 1, 1))
    h = np.array([[1.0, np.inf, 1.0]])
    _, _, _, st, _ = solve_cone_batch(G, h, np.array([1.0, 1.0, 1.0]), 3, [])
    assert st[0] == NON_FINITE
    for code in (ZERO_PIVOT, NOT_INTERIOR, NON_FINITE):
        assert fallback_reason(code) == f"interior-point method: {STATUS_NAMES[code]}"


def test_fallback_reasons_are_recorded():
    # f_min = 1000 N with f_max just above it: infeasible; the compiled method stops with a
    # Farkas certificate (status INFEASIBLE), which the batched path records as the reason
    # it hands the instance to Clarabel
    g = __import__("synergrasp").load_grasp(POWER)
    m = g.internal_forces(first=15)
    res = batched_gfo([m.E_s], g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, 1e3, 1e3 + 1e-9)
    assert res.solver[0] == CLARABEL
    assert res.fallback[0] == "interior-point method: infeasible (Farkas certificate)"
    ref = optimize_forces_arrays(
        m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, 1e3, 1e3 + 1e-9
    )
    assert res.status[0] == ref.status.value == "infeasible"


def test_sweep_table_records_the_fallback_reasons(sweep_rows):
    _, df = sweep_rows
    on_clarabel = (df.gfo_solver == "clarabel").to_numpy()
    assert np.array_equal(df.gfo_fallback.notna().to_numpy(), on_clarabel)
    assert np.array_equal(
        df.closure_fallback.notna().to_numpy(), (df.closure_solver == "clarabel").to_numpy()
    )
    for reason in df.gfo_fallback.dropna():
        assert reason.startswith(("interior-point method: ", "uncertified: "))
