"""The compiled interior-point method's kernels and refinement schedule (``_ipm.c``): seeded
random programs of every size the dense kernels treat differently (rows in blocks of four and
a remainder, 1 to 13 variables) against Clarabel on the same programs, results independent of
the thread count on them, and the instance that converges only because the corrector is
refined near the optimum."""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from synergrasp.forces.batch import ipm
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import CONVERGED, solve_cone_batch
from synergrasp.forces.batch.programs import gfo_stack
from synergrasp.forces.cones import contact_cones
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
