"""The compiled interior-point method's kernels and refinement schedule (``_ipm.c``): seeded
random programs of every size the dense kernels treat differently (rows in blocks of four and
a remainder, 1 to 13 variables) against Clarabel on the same programs, results independent of
the thread count on them, and the instance that converges only because the corrector is
refined near the optimum; primal infeasibility stopped with a Farkas certificate, recomputed
independently (analytic programs and the power grasp's infeasible force programs, against the
Clarabel path)."""

from __future__ import annotations

import itertools

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from synergrasp.forces.batch import ipm
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import (
    CONVERGED,
    INFEASIBLE,
    infeasibility_radius,
    solve_cone_batch,
)
from synergrasp.forces.batch.programs import gfo_stack
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp
from test_batch import _random_cone_programs

POWER = (
    __import__("pathlib").Path(__file__).parents[1]
    / "examples"
    / "grasps"
    / "power_six_contacts.toml"
)


def _clarabel(G, h, c, l, q):
    st = clarabel.DefaultSettings()
    st.verbose = False
    cones = [clarabel.NonnegativeConeT(l)] + [clarabel.SecondOrderConeT(int(k)) for k in q]
    n = G.shape[1]
    return clarabel.DefaultSolver(sp.csc_matrix((n, n)), c, sp.csc_matrix(G), h, cones, st).solve()


# (nx, q): m = 2 nx + sum(q) takes every remainder mod 4 of the four-row blocks of gemv_t and
# gram, and nx = 1 and 13 the shortest and the longest rows of the power grasp's programs
SIZES = [(1, [3]), (2, [3, 4]), (5, [3, 3, 4, 6]), (7, [3, 3, 3, 3, 3, 3]), (13, [3, 4, 19])]


@pytest.mark.parametrize(("nx", "q"), SIZES)
def test_random_programs_agree_with_clarabel(nx, q):
    rng = np.random.default_rng(100 + nx)
    G, h, c, l = _random_cone_programs(rng, 12, nx, q)
    x, s, z, st, it = solve_cone_batch(G, h, c, l, q)
    assert np.all(st == CONVERGED) and np.all(it < 40)
    for b in range(G.shape[0]):
        ref = _clarabel(G[b], h[b], c, l, q)
        assert str(ref.status) == "Solved"
        assert c @ x[b] == pytest.approx(ref.obj_val, rel=1e-7, abs=1e-8)
        # the method's own certificates, recomputed here: residuals and the gap
        assert np.linalg.norm(G[b] @ x[b] + s[b] - h[b]) < 1e-7
        assert np.linalg.norm(G[b].T @ z[b] + c) < 1e-7
        assert 0.0 <= s[b] @ z[b] < 1e-7


def test_refinement_settings_reach_the_same_optima_bit_identical_over_threads():
    G, h, c, l = _random_cone_programs(np.random.default_rng(5), 80, 7, [3, 3, 3, 3, 3, 3])
    q = [3] * 6
    before = ipm.get_num_threads()
    try:
        out = {}
        for n in (1, 3):
            ipm.set_num_threads(n)
            out[n] = solve_cone_batch(G, h, c, l, q)
    finally:
        ipm.set_num_threads(before)
    for a, b in zip(out[1], out[3], strict=True):
        assert np.array_equal(a, b)  # bit for bit whatever the thread count
    x1, st1 = out[1][0], out[1][3]
    x0, _, _, st0, _ = solve_cone_batch(G, h, c, l, q, refine=0)
    assert np.all(st1 == CONVERGED) and np.all(st0 == CONVERGED)
    # well-conditioned programs: refinement changes the optimum only within the tolerance
    assert np.max(np.abs(x1 @ c - x0 @ c) / np.maximum(1.0, np.abs(x1 @ c))) < 1e-8


def test_the_near_optimum_refinement_decides_a_stalling_instance():
    # the least-largest-force program of the power grasp's subset 1,2,3,4,6,8,11,12,13 (the
    # f_max certificate of forces.batch.certificates): unrefined, the dual residual stalls at
    # 1e-4 until the scaling is undefined (NOT_INTERIOR); refined near the optimum it converges
    g = load_grasp(POWER)
    sub = [0, 1, 2, 3, 5, 7, 10, 11, 12]
    (E,), _ = subset_bases(shared_model(g.G, g.J, g.K), g.S_full, [sub])
    cones = contact_cones(g.contact_types, g.mu, g.mu_t)
    prog = gfo_stack(
        cones, E[None], np.zeros((1, cones.c)), g.f_min, np.inf, None, None, max_force=True
    )
    x, s, z, st, it = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
    assert st[0] == CONVERGED and it[0] < 40
    G = prog.G[0]
    assert np.linalg.norm(G.T @ z[0] + prog.c) <= 1e-9  # tol_feas, ||c|| = 1
    assert np.linalg.norm(G @ x[0] + s[0] - prog.h[0]) <= 1e-9 * np.linalg.norm(prog.h[0])
    ref = _clarabel(G, prog.h[0], prog.c, prog.l, prog.q)
    assert str(ref.status) == "Solved"
    assert x[0] @ prog.c == pytest.approx(ref.obj_val, rel=1e-7)
    _, _, _, st0, _ = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q, refine=0)
    assert st0[0] != CONVERGED


def test_an_infeasible_linear_program_stops_with_its_farkas_ray():
    # x >= 1 and x <= 0: rows -x + s = -1, x + s = 0; the ray z = (1, 1) has G^T z = 0 and
    # h^T z = -1, so no x at all is feasible (radius inf)
    G = np.array([[[-1.0], [1.0]]])
    h = np.array([[-1.0, 0.0]])
    _, _, z, st, it = solve_cone_batch(G, h, np.array([1.0]), 2, [])
    assert st[0] == INFEASIBLE and it[0] < 30
    assert h[0] @ z[0] == pytest.approx(-1.0, abs=1e-12)
    assert z[0] == pytest.approx([1.0, 1.0], rel=1e-8)
    assert infeasibility_radius(G, h, z, 2, [])[0] >= 1e9
    # a vector that proves nothing: outside the cone, or with h^T z >= 0
    assert infeasibility_radius(G, h, np.array([[1.0, -1.0]]), 2, [])[0] == 0.0
    assert infeasibility_radius(G, h, np.array([[0.0, 1.0]]), 2, [])[0] == 0.0


def test_an_infeasible_cone_program_stops_with_its_farkas_ray():
    # x in Q^3 and x_0 <= -1 (no point of the cone has x_0 < 0); x1, x2 free in the cone
    G = np.zeros((1, 4, 3))
    G[0, 0, 0] = 1.0  # s_0 = -1 - x_0 >= 0
    G[0, 1:, :] = -np.eye(3)  # s_1..3 = x in Q^3
    h = np.array([[-1.0, 0.0, 0.0, 0.0]])
    _, _, z, st, _ = solve_cone_batch(G, h, np.array([1.0, 0.5, -0.5]), 1, [3])
    assert st[0] == INFEASIBLE
    assert infeasibility_radius(G, h, z, 1, [3])[0] >= 1e9  # tol_feas 1e-9


def test_infeasible_force_programs_are_certified_and_feasible_ones_never():
    # the ||f||_2 programs (f_max = 30 N) of every 64th synergy subset of the power grasp:
    # each one the Clarabel path finds infeasible (not force-closure, or f_max) stops with a
    # certificate, recomputed here; each feasible one converges
    g = load_grasp(POWER)
    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)][::64]
    model = shared_model(g.G, g.J, g.K)
    E, _ = subset_bases(model, g.S_full, subsets)
    cones = contact_cones(g.contact_types, g.mu, g.mu_t)
    cache = SolverCache()
    seen = set()
    for Eb in E:
        WE = (Eb / np.linalg.norm(np.eye(cones.c), 2))[None]
        prog = gfo_stack(
            cones, Eb[None], np.zeros((1, cones.c)), g.f_min, g.f_max, WE, np.zeros((1, cones.c))
        )
        _, _, z, st, _ = solve_cone_batch(prog.G, prog.h, prog.c, prog.l, prog.q)
        ref = optimize_forces_arrays(
            Eb, g.contact_types, g.mu, g.mu_t, model.rank_G, "f2", None, g.f_min, g.f_max,
            cache=cache,
        )  # fmt: skip
        seen.add(ref.status.value)
        if ref.status.value == "optimal":
            assert st[0] == CONVERGED
        else:
            assert ref.status.value in ("not_force_closure", "infeasible")
            assert st[0] == INFEASIBLE
            assert infeasibility_radius(prog.G, prog.h, z, prog.l, prog.q)[0] >= 1e9
    assert {"optimal", "not_force_closure"} <= seen  # both kinds occur: not vacuous
