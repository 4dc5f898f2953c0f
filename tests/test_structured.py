"""The block-sparse ||f||_2 program (forces.structured) against the dense Clarabel path:
statuses identical, optima and forces to 1e-6, on seeded random grasps c = 3..30; an analytic
grasp; the formulation's invariants (its force set is range(E_s), G f = w_E, the rows of M
local to one finger)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from synergrasp.errors import SynergraspWarning
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import solve_gfo
from synergrasp.forces.problem import ForceProblem, force_problem
from synergrasp.forces.structured import (
    force_map,
    solve_program,
    solve_structured,
    structured_program,
)
from synergrasp.linalg import null_space, skew
from synergrasp.model.random import random_grasp, random_hand
from synergrasp.model.stiffness import contact_stiffness
from synergrasp.model.subspaces import internal_forces


def bench_grasp(c: int, k: int, n_synergies: int | None = None, w_E=None):
    """Grasp ``k`` of ``c`` contacts of ``benchmarks/bench_solve_growth.py`` (same seeds, hand,
    mu = 1, mu_t = 0.01 m, f_min = 0.1 N, no f_max)."""
    rng = np.random.default_rng(7000 + 100 * c + k)
    hand = random_hand(rng, n_fingers=math.ceil(c / 2), joints=(3, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SynergraspWarning)
        g = random_grasp(rng, hand, c, n_synergies=n_synergies)
    g = dataclasses.replace(g, mu=1.0, mu_t=0.01, f_min=0.1)
    if w_E is not None:
        g = dataclasses.replace(g, w_E=np.asarray(w_E, dtype=float))
    return g


def _agree(ref, got):
    assert got is not None, "the structured program did not decide a benchmark grasp"
    assert got.status is ref.status, (ref.reason, got.reason)
    assert got.method == "structured"
    if not ref.status.has_solution:
        assert got.value is None and got.f is None
        return
    scale = max(1.0, float(np.max(np.abs(ref.f))))
    assert got.value == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
    # ½||f||² has Hessian I: a feasible force within eps of the optimum is within sqrt(2 eps)
    # of f*; each solve stops at a gap of 1e-10 max(1, obj) (conic.solver_settings), so the
    # two forces (and their y = E_s^T f) are within 2 sqrt(2e-10 max(1, obj)) of each other.
    bound = 2.0 * math.sqrt(2e-10 * max(1.0, 0.5 * ref.value**2))
    assert np.linalg.norm(got.f - ref.f) <= bound
    assert np.linalg.norm(got.y - ref.y) <= bound
    assert got.cone_violation <= 1e-6 * scale and got.normal_margin >= -1e-6
    # the same Lagrange multipliers of the same rows (the dense program's layout)
    for a, b in ((got.dual_cone, ref.dual_cone), (got.dual_f_min, ref.dual_f_min)):
        np.testing.assert_allclose(a, b, atol=1e-4 * max(1.0, float(np.max(np.abs(b)))))


@pytest.mark.parametrize("c", [3, 4, 6, 8, 10, 12, 15, 20, 25, 30])
def test_structured_matches_dense_on_benchmark_grasps(c):
    """Every grasp of the growth benchmark's first four per c: status (OPTIMAL,
    NOT_FORCE_CLOSURE, INFEASIBLE) and optimum equal to the dense Clarabel path's."""
    cache = SolverCache()
    statuses = set()
    for k in range(4):
        p = force_problem(bench_grasp(c, k))
        ref = solve_gfo(p, "f2", cache)
        _agree(ref, solve_structured(p, "f2", cache))
        statuses.add(ref.status.name)
    assert statuses <= {"OPTIMAL", "NOT_FORCE_CLOSURE", "INFEASIBLE"}, statuses


def test_structured_covers_every_status():
    """The benchmark's c = 25 and 30 grasps, unloaded and with a small load w_E, include
    optimal, not force-closure and infeasible ones (loaded margin-0 grasps whose closure test
    is INACCURATE; unloaded, their infeasible GFO proves them not force-closure): all three
    agree, and the unloaded ones are never INFEASIBLE."""
    cache = SolverCache()
    seen = {None: set(), "load": set()}
    w_E = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
    for c in (25, 30):
        for k in range(8):
            for load in seen:
                p = force_problem(bench_grasp(c, k, w_E=None if load is None else w_E))
                ref = solve_gfo(p, "f2", cache)
                _agree(ref, solve_structured(p, "f2", cache))
                seen[load].add(ref.status.name)
    assert seen[None] == {"OPTIMAL", "NOT_FORCE_CLOSURE"}
    assert seen["load"] == {"OPTIMAL", "NOT_FORCE_CLOSURE", "INFEASIBLE"}


@pytest.mark.parametrize("c", [6, 10])
def test_structured_with_fewer_synergies_and_an_external_wrench(c):
    """s < n (J' = J S, the synergies couple the fingers) and w_E != 0 (f0 = G_K^R w_E): the
    optimum is the dense path's and the force balances w_E, G f = w_E."""
    cache = SolverCache()
    w_E = np.array([0.0, 0.0, -0.5, 0.01, 0.0, 0.0])
    n_done = 0
    for k in range(8):
        g = bench_grasp(c, k, n_synergies=c, w_E=w_E)
        p = force_problem(g)
        if p.structural_reason() is not None:
            continue
        ref = solve_gfo(p, "f2", cache)
        got = solve_structured(p, "f2", cache)
        _agree(ref, got)
        if ref.status.has_solution:
            n_done += 1
            # the program's own force f0 + M x (before the result re-expresses it in E_s)
            prog = structured_program(p)
            assert prog is not None
            f = p.f0 + prog.M @ solve_program(prog, cache).x
            np.testing.assert_allclose(p.model.G @ f, w_E, atol=1e-8 * max(1.0, np.abs(f).max()))
            d = f - p.f0
            assert np.linalg.norm(d - p.E_s @ (p.E_s.T @ d)) <= 1e-8 * max(1.0, np.abs(f).max())
            assert np.linalg.norm(f - got.f) <= 1e-7 * max(1.0, np.abs(f).max())
    assert n_done >= 1


def test_force_set_is_range_of_E_s():
    """The formulation's claim, independent of any solver: {M x : G M x = 0} = range(E_s), for
    all synergies (J' = J) and for s < n (J' = J S), checked as equal projectors."""
    for n_syn in (None, 5):
        for k in range(3):
            m = bench_grasp(12, k, n_synergies=n_syn).internal_forces()
            M = force_map(m.G, m.J, m.K, m.S)
            N = null_space(m.G @ M)
            rank = np.linalg.matrix_rank(M @ N, tol=1e-9 * np.linalg.norm(M @ N, 2))
            assert rank == m.e_s
            U = np.linalg.svd(M @ N, full_matrices=False)[0][:, :rank]
            np.testing.assert_allclose(U @ U.T, m.E_s @ m.E_s.T, atol=1e-9)


def test_rows_are_local_to_a_finger():
    """The block structure the program relies on: K is block-diagonal by finger (exactly), and
    each row of M has nonzeros only in its finger's joints and the 6 columns of w."""
    g = bench_grasp(20, 1)
    m = g.internal_forces()
    fingers = [f.name for f in g.hand.fingers]
    owner = np.repeat([fingers.index(s.finger) for s in g.contacts], 3)  # hard fingers
    assert np.all(m.K[owner[:, None] != owner[None, :]] == 0.0)
    M = force_map(m.G, m.J, m.K, m.S)
    assert M.shape[1] <= m.n + 6
    per_row = np.count_nonzero(M[:, :-6], axis=1)
    assert per_row.max() <= 3  # 3 joints per finger
    col_owner = []
    for j in range(M.shape[1] - 6):
        owners = set(owner[M[:, j] != 0.0])
        assert len(owners) == 1  # each joint column is one finger's
        col_owner.append(owners.pop())
    col_owner = np.array(col_owner)
    prog = structured_program(force_problem(g))
    assert prog is not None
    P_zz = prog.P[:-6, :-6]  # P = M^T M: a block arrow (fingers, then w)
    assert np.all(P_zz[col_owner[:, None] != col_owner[None, :]] == 0.0)
    assert np.count_nonzero(P_zz) <= 9 * len(fingers)


def _triangle_problem():
    """Three hard fingers at 120 deg in the plane z = 0, normals to the centre, each on its
    own finger of three joints (J block-diagonal, each 3x3 block invertible), S = I."""
    rng = np.random.default_rng(3)
    r = 0.04
    G_blocks, J = [], np.zeros((9, 9))
    for i in range(3):
        a = 2 * np.pi * i / 3
        p = r * np.array([np.cos(a), np.sin(a), 0.0])
        n = -p / r
        t1 = np.array([0.0, 0.0, 1.0])
        R = np.column_stack([t1, np.cross(n, t1), n])
        G_blocks.append(np.vstack([R, skew(p) @ R]))
        J[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = rng.normal(
            scale=0.03, size=(3, 3)
        ) + 0.05 * np.eye(3)
    G = np.hstack(G_blocks)
    K = contact_stiffness(J, np.eye(9) / 1000.0, np.eye(9) / 0.1)
    m = internal_forces(G, J, K)
    cones = contact_cones(["hard"] * 3, 1.0, 1.0)
    return ForceProblem(cones, m.E_s, m.rank_G, np.zeros(9), 0.1, model=m), m


def test_analytic_triangle():
    """Equal squeezes f_n = f_min along the three normals are internal (the lines meet at the
    centre) and every internal force with f_n >= f_min has ||f|| >= f_min sqrt(3): the
    optimum is f_i = (0, 0, 0.1), ||f|| = 0.1 sqrt(3)."""
    p, m = _triangle_problem()
    assert m.e_s == 3  # all of null(G)
    got = solve_structured(p, "f2", SolverCache())
    assert got is not None and got.status.name == "OPTIMAL"
    assert got.value == pytest.approx(0.1 * math.sqrt(3), rel=1e-7)
    np.testing.assert_allclose(got.f, np.tile([0.0, 0.0, 0.1], 3), atol=1e-7)
    np.testing.assert_allclose(m.G @ got.f, 0.0, atol=1e-9)


def test_declines_what_it_does_not_formulate():
    """f_max, torque limits, costs other than f2 and problems without their model: None (the
    dense path answers)."""
    p, _ = _triangle_problem()
    cache = SolverCache()
    assert solve_structured(dataclasses.replace(p, f_max=30.0), "f2", cache) is None
    assert solve_structured(p, "finf", cache) is None
    assert solve_structured(p, "tau2", cache) is None
    assert solve_structured(dataclasses.replace(p, model=None), "f2", cache) is None


def test_solve_gfo_methods_use_the_structured_program(precision_grasp):
    """``method="structured"`` answers from the block-sparse program (a grasp's problem has its
    model) and fills the grasp-level fields as the Clarabel path; from arrays it has no model
    and the Clarabel path answers, ``fallback`` saying why; an unknown method names all three."""
    from synergrasp.errors import InputError
    from synergrasp.forces.optimize import optimize_forces, optimize_forces_arrays

    ref = optimize_forces(precision_grasp, "f2")
    got = optimize_forces(precision_grasp, "f2", method="structured")
    assert got.method == "structured" and got.fallback is None
    assert got.status is ref.status and got.value == pytest.approx(ref.value, rel=1e-6)
    np.testing.assert_allclose(got.f_palm, ref.f_palm, atol=1e-5 * max(1.0, ref.value))
    m = precision_grasp.internal_forces()
    g = precision_grasp
    arr = optimize_forces_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, 6, method="structured")
    assert arr.method == "clarabel" and "no model" in arr.fallback
    with pytest.raises(InputError, match="clarabel, fast, structured"):
        optimize_forces(precision_grasp, "f2", method="dense")


def test_fast_path_hands_what_it_does_not_decide_to_the_structured_program():
    """The benchmark's grasp (c = 20, k = 2): without the early Farkas ray test
    (``_ipm.farkas_ray(False)``) the compiled method stops at a zero pivot; with the model the
    structured program decides it (NOT_FORCE_CLOSURE, as Clarabel), ``fallback`` keeping the
    method's reason. With the test (the default) the compiled call proves it infeasible itself,
    the same status."""
    from synergrasp.forces.batch.ipm import _ipm

    if _ipm is None or not hasattr(_ipm, "farkas_ray"):
        pytest.skip("the compiled interior-point method is not built")
    cache = SolverCache()
    p = force_problem(bench_grasp(20, 2))
    ref = solve_gfo(p, "f2", cache)
    was = _ipm.farkas_ray(False)  # pyright: ignore[reportOptionalMemberAccess]
    try:
        got = solve_gfo(p, "f2", cache, method="fast")
    finally:
        _ipm.farkas_ray(was)  # pyright: ignore[reportOptionalMemberAccess]
    assert got.status is ref.status
    assert got.method == "structured"
    assert got.fallback == "interior-point method: zero pivot"
    early = solve_gfo(p, "f2", cache, method="fast")
    assert early.status is ref.status and early.method == "fast" and early.fallback is None
    assert "Farkas" in str(early.solver_status)


def test_structured_on_every_contact_mix_and_coupled_hands(random_grasps):
    """The shared seeded grasps of every contact mix (hard, soft, frictionless) and coupled hands
    (J in the hand's coordinates, dense across fingers: correct, only not sparse), with
    w_E != 0: the structured program's status and optimum are dense Clarabel's, and it decides
    nearly all of them itself."""
    cache = SolverCache()
    decided = total = 0
    for g in random_grasps:
        g = dataclasses.replace(g, w_E=np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]))
        p = force_problem(g)
        if p.structural_reason() is not None:
            continue
        ref = solve_gfo(p, "f2", cache)
        got = solve_structured(p, "f2", cache)
        total += 1
        if got is None:  # not decided: the dense path answers, as solve_gfo does
            via = solve_gfo(p, "f2", cache, method="structured")
            assert via.method == "clarabel" and via.fallback and via.status is ref.status
            continue
        decided += 1
        _agree(ref, got)
    assert total >= 10 and decided >= total - 1


def test_a_force_outside_range_E_s_goes_to_the_dense_path():
    """A singular square S, the projector I - v v^T with v F's first right singular vector
    (rank n - 1): the program's force set is range((I - G_K^R G) K J), one dimension more
    than range(E_s) = range(F S), and its optimum leaves range(E_s) (beyond RANGE_TOL), so
    the dense path answers, with its result."""
    g = bench_grasp(6, 0)
    v = np.linalg.svd(g.internal_forces().F)[2][0]
    g = dataclasses.replace(g, synergies=np.eye(v.size) - np.outer(v, v))
    p = force_problem(g)
    assert p.e == np.linalg.matrix_rank(p.model.F, tol=1e-9 * np.linalg.norm(p.model.F, 2)) - 1
    cache = SolverCache()
    ref = solve_gfo(p, "f2", cache)
    assert ref.status.name == "OPTIMAL"
    assert solve_structured(p, "f2", cache) is None
    via = solve_gfo(p, "f2", cache, method="structured")
    assert via.method == "clarabel" and via.value == pytest.approx(ref.value, rel=1e-9)


def test_structured_margin_is_the_dense_margin():
    """The closure margin in the block-sparse coordinates: the analytic triangle's t* = 1/3 (the
    bound 1/k, reached by equal normal squeezes), and on the benchmark's grasps the dense
    program's t* to 1e-8 wherever the dense program is Solved. Where the dense program stops
    AlmostSolved (margin-0 grasps at c = 25, 30: closure INACCURATE), this one is Solved with
    t* <= MARGIN_TOL, i.e. not force-closure, as their infeasible GFO (f0 = 0, f_min > 0)
    already proves."""
    from synergrasp.forces.closure import MARGIN_TOL, solve_closure
    from synergrasp.forces.structured import structured_margin

    p, _ = _triangle_problem()
    cache = SolverCache()
    status, t = structured_margin(p, cache)
    assert status == "Solved" and t == pytest.approx(1 / 3, abs=1e-8)
    assert structured_margin(dataclasses.replace(p, model=None), cache) is None
    almost = 0
    for c, k in [(6, 0), (6, 4), (20, 0), (20, 1), (20, 4), (25, 5), (30, 0)]:
        p = force_problem(bench_grasp(c, k))
        ref = solve_closure(p, cache)
        status, t = structured_margin(p, cache)
        assert status == "Solved"
        if ref.solver_status == "Solved":
            assert t == pytest.approx(ref.margin, abs=1e-8)
            assert (t > MARGIN_TOL) == (ref.status.name == "FORCE_CLOSURE")
        else:
            almost += 1
            assert ref.status.name == "INACCURATE" and t <= MARGIN_TOL
    assert almost >= 1
