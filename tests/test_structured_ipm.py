"""The fast path's f2 solve in the stiffness model's coordinates (forces.batch.structured_ipm):
its iterates are the dense compiled method's on the same program written out densely, its
certified optima are dense Clarabel's to 1e-6 with the same statuses on the seeded benchmark
grasps c = 12..30 (unloaded and loaded) and on a mix of hard, soft-finger and frictionless
contacts, and what it does not decide goes to the dense path."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from synergrasp.errors import SynergraspWarning
from synergrasp.forces.batch import ipm, single, structured_ipm
from synergrasp.forces.batch.ipm import CONVERGED, solve_cone_batch
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.optimize import solve_gfo
from synergrasp.forces.problem import force_problem
from synergrasp.forces.structured import force_map
from synergrasp.model.random import random_grasp, random_hand
from test_structured import bench_grasp

needs_build = pytest.mark.skipif(
    structured_ipm._structured_ipm is None, reason="compiled _structured_ipm not built"
)

W_E = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])


def test_built_beside_ipm():
    """Wherever the compiled method is built, this one is too (both are optional extensions of
    the same setup.py; a C error in _structured_ipm.c would otherwise only skip these tests)."""
    assert ipm._ipm is None or structured_ipm._structured_ipm is not None


def _capture(problem):
    """The arguments of the compiled call for ``problem`` and its result."""
    seen = {}
    real = structured_ipm._structured_ipm

    class Spy:
        force_map, gather = real.force_map, real.gather  # pyright: ignore[reportOptionalMemberAccess]

        @staticmethod
        def solve(*args):
            inputs = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
            out = real.solve(*args)
            inputs[9] = args[9].copy()  # Nw: computed by the call
            seen["args"] = inputs[:24]
            return out

    structured_ipm._structured_ipm = Spy()  # pyright: ignore[reportAttributeAccessIssue]
    try:
        out = structured_ipm.solve(problem)
    finally:
        structured_ipm._structured_ipm = real
    return seen["args"], out


@needs_build
@pytest.mark.parametrize(("c", "k"), [(12, 0), (12, 1), (15, 1), (20, 3), (20, 7)])
def test_iterates_are_the_dense_methods(c, k):
    """The program's G written out densely from the compiled call's own data (rows alpha_i
    (F z)[ref_i], F = P + Q Nw) and solved by the dense compiled method (solve_cone_batch,
    refinement 1): the same status and iteration count, x, s and z within 1e-6 — the
    block-arrow KKT solve is a solve of the same Newton systems."""
    p = force_problem(bench_grasp(c, k))
    args, _ = _capture(p)
    ref, alpha, _, gfs, gz, Pg, Q, Cz, Cw, Nw, h, cvec, q = args[:13]
    # the compiled balance map, independently: Nw = -Cw^-1 Cz, so G F = Cz + Cw Nw = 0
    assert np.allclose(Nw, -np.linalg.solve(Cw, Cz), rtol=1e-10, atol=1e-12)
    assert np.abs(Cz + Cw @ Nw).max() <= 1e-12 * max(1.0, np.abs(Cz).max())
    m, cc, n, l = args[16:20]
    P = np.zeros((cc, n))
    o = 0
    for g in range(gfs.size - 1):
        rows, cols = gfs[g + 1] - gfs[g], gz[g + 1] - gz[g]
        P[gfs[g] : gfs[g + 1], gz[g] : gz[g + 1]] = Pg[o : o + rows * cols].reshape(rows, cols)
        o += rows * cols
    assert o == Pg.size
    F = P + Q @ Nw
    Gz = np.zeros((m, n + 1))
    f_rows = (ref >= 0) & (ref < cc)
    Gz[f_rows, :n] = alpha[f_rows, None] * F[ref[f_rows]]
    Gz[ref == cc, n] = alpha[ref == cc]
    X, S, Z, st, it = solve_cone_batch(Gz[None], h[None], cvec, l, q, 1e-8, 1e-8, 30, 1)
    assert st[0] == CONVERGED
    x, s, z = (np.zeros(n + 1), np.zeros(m), np.zeros(m))
    a = list(args)
    a[13], a[14], a[15] = x, s, z
    st2, it2 = structured_ipm._structured_ipm.solve(*a)  # pyright: ignore[reportOptionalMemberAccess]
    assert (st2, it2) == (CONVERGED, int(it[0]))
    for mine, theirs in ((x, X[0]), (s, S[0]), (z, Z[0])):
        assert np.abs(mine - theirs).max() <= 1e-6 * max(1.0, np.abs(theirs).max())


@needs_build
@pytest.mark.parametrize("load", [None, "load"])
def test_agrees_with_clarabel(load, monkeypatch):
    """On the benchmark grasps c = 12, 15, 20, 25, 30 (8 each), unloaded and with a load w_E:
    every optimum the model-coordinate solve certifies is the Clarabel path's (OPTIMAL, value
    to 1e-6, force within the certificates' gap bound), every program it proves infeasible is
    one the Clarabel path finds without an optimum, and method="fast" (which uses it from
    FROM contacts, here set to 12 so that it does on every grasp) has the Clarabel path's
    status on every grasp. It decides at least 30 of the 40 unloaded grasps itself."""
    monkeypatch.setattr(structured_ipm, "FROM", 12)
    cache = SolverCache()
    decided = 0
    for c in (12, 15, 20, 25, 30):
        for k in range(8):
            p = force_problem(bench_grasp(c, k, w_E=None if load is None else W_E))
            ref = solve_gfo(p, "f2", cache)
            direct = structured_ipm.solve(p)
            if isinstance(direct, single.FastSolution):
                decided += 1
                assert ref.status.has_solution, (c, k, ref.reason)
                f = direct.diag[0]
                value = math.sqrt(float(f @ f))
                assert value == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
                # ½||f||² has Hessian I: a feasible force within GAP_TOL = 1e-7 (relative) of
                # the optimum in cost lies within sqrt(2e-7) ||f*|| of f* (test_fast_path's)
                f_ref = np.asarray(ref.f)
                assert np.linalg.norm(f - f_ref) <= 2 * math.sqrt(2e-7) * np.linalg.norm(f_ref)
            elif isinstance(direct, single.InfeasibleProgram):
                decided += 1
                assert not ref.status.has_solution, (c, k)
                assert direct.radius >= single.INFEASIBLE_RADIUS
            got = solve_gfo(p, "f2", cache, method="fast")
            assert got.status is ref.status, (c, k, ref.reason, got.reason)
            if ref.status.has_solution:
                assert got.value == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
    if load is None:
        assert decided >= 30, decided


def _optimal_at_from():
    """The first benchmark grasp of FROM contacts (mu = 3: with mu = 1 the grasps of 35 and
    more contacts are almost never force-closure) with an optimum (Clarabel), as a problem."""
    for k in range(8):
        g = dataclasses.replace(bench_grasp(structured_ipm.FROM, k), mu=3.0)
        p = force_problem(g)
        if solve_gfo(p, "f2", SolverCache()).status.has_solution:
            return p
    raise AssertionError(f"no grasp of {structured_ipm.FROM} contacts with an optimum")


@needs_build
def test_solution_is_certified_in_the_dense_programs_terms():
    """A decided grasp of FROM contacts (the default, where method="fast" starts using it):
    y = E_s^T (f - f0) reproduces the force (f in f0 + range E_s), G f = 0 (no load) to 1e-9,
    every normal force >= f_min - 1e-7, method="fast" returns it, and the dense path (the
    model-coordinate solve off) reaches the same optimum to 1e-7 relative."""
    p = _optimal_at_from()
    assert structured_ipm.applies(p, Cost.F2)
    got = structured_ipm.solve(p)
    assert isinstance(got, single.FastSolution)
    f = got.diag[0]
    assert np.allclose(p.f0 + p.E_s @ got.x, f, atol=1e-12)
    assert np.abs(p.model.G @ f).max() <= 1e-9  # pyright: ignore[reportOptionalMemberAccess]
    assert (f[p.cones.normal] >= p.f_min - 1e-7).all()
    fast = solve_gfo(p, "f2", SolverCache(), method="fast")
    assert "model coordinates" in str(fast.solver_status)
    single.STRUCTURED_IPM = False
    try:
        dense = solve_gfo(p, "f2", SolverCache(), method="fast")
    finally:
        single.STRUCTURED_IPM = True
    assert "model coordinates" not in str(dense.solver_status)
    assert math.sqrt(float(f @ f)) == pytest.approx(dense.value, rel=1e-7)


@needs_build
def test_not_applied_below_from_or_with_fewer_synergies():
    """Below FROM contacts (the default), and with fewer synergies than joints, the dense
    path solves; at FROM contacts the f2 GFO (not finf) is the model-coordinate solve's."""
    c = structured_ipm.FROM
    small = force_problem(bench_grasp(c - 1, 0))
    assert not structured_ipm.applies(small, Cost.F2)
    coupled = force_problem(bench_grasp(c, 0, n_synergies=10))
    assert not structured_ipm.applies(coupled, Cost.F2)
    at_from = force_problem(bench_grasp(c, 4))
    assert not structured_ipm.applies(at_from, Cost.FINF)
    assert structured_ipm.applies(at_from, Cost.F2)


@needs_build
def test_contact_mix(monkeypatch):
    """Hard, soft-finger and frictionless contacts mixed (every other contact not hard), c = 20
    and 30, six seeded grasps each: every optimum the model-coordinate solve certifies is the
    Clarabel path's to 1e-6, every Farkas ray it proves is on a grasp without an optimum,
    method="fast" (FROM set to 20: it tries the solve on every grasp) has the Clarabel path's
    status on every grasp; it decides at least 8."""
    monkeypatch.setattr(structured_ipm, "FROM", 20)
    kinds = ("hard_finger", "soft_finger", "frictionless")
    cache = SolverCache()
    decided = 0
    for c in (20, 30):
        for k in range(6):
            rng = np.random.default_rng(500 + 10 * c + k)
            hand = random_hand(rng, n_fingers=math.ceil(c / 2), joints=(3, 3))
            types = [kinds[(i + k) % 3] if i % 2 else "hard_finger" for i in range(c)]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SynergraspWarning)
                g = random_grasp(rng, hand, c, types=types)
            p = force_problem(dataclasses.replace(g, mu=1.0, mu_t=0.01, f_min=0.1))
            ref = solve_gfo(p, "f2", cache)
            direct = structured_ipm.solve(p)
            if isinstance(direct, single.FastSolution):
                decided += 1
                f = direct.diag[0]
                assert ref.status.has_solution
                assert math.sqrt(float(f @ f)) == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
            elif isinstance(direct, single.InfeasibleProgram):
                decided += 1
                assert not ref.status.has_solution
            assert solve_gfo(p, "f2", cache, method="fast").status is ref.status, (c, k)
    assert decided >= 8, decided


@needs_build
def test_radius_is_the_dense_programs():
    """The infeasibility radius of a Farkas ray, from E_s without the dense G (_radius), is
    ipm.infeasibility_radius on the dense G = [alpha_f E_s[gather], alpha_t] to 1e-6 relative
    (G^T z of a Farkas ray is ~1e-8 of |G| |z|: summed in another order its rounding is ~1e-8
    relative, far inside the radius' margin over INFEASIBLE_RADIUS), on every benchmark grasp c = 20, 25 whose program the model-coordinate solve stops
    INFEASIBLE (at least 3), and 0 for a dual outside the cone or with h^T z >= 0."""
    seen = 0
    for c in (20, 25):
        for k in range(8):
            p = force_problem(bench_grasp(c, k))
            args, out = _capture(p)
            if not isinstance(out, single.InfeasibleProgram):
                continue
            zd = np.zeros(args[16])
            a = list(args)
            a[13], a[14], a[15] = np.zeros(args[18] + 1), np.zeros(args[16]), zd
            real = structured_ipm._structured_ipm
            if real.solve(*a)[0] != ipm.INFEASIBLE:  # pyright: ignore[reportOptionalMemberAccess]
                continue
            seen += 1
            plan = structured_ipm.single_plan(Cost.F2, p.cones, p.e, False, (), reduce=False)
            _, _, gather, alpha_f, alpha_t = structured_ipm._rows(plan)  # pyright: ignore[reportGeneralTypeIssues]
            h, E = args[10], p.E_s
            Gy = np.hstack([alpha_f[:, None] * E[gather], alpha_t[:, None]])
            theirs = float(ipm.infeasibility_radius(Gy[None], h[None], zd[None], plan.l, plan.q)[0])
            mine = structured_ipm._radius(E, gather, alpha_f, alpha_t, h, zd, plan)
            assert theirs > 0.0
            assert mine == pytest.approx(theirs, rel=1e-6)
            assert out.radius == pytest.approx(theirs, rel=1e-6)  # what solve returned
            assert theirs >= single.INFEASIBLE_RADIUS
            assert structured_ipm._radius(E, gather, alpha_f, alpha_t, h, -zd, plan) == 0.0
    assert seen >= 3, seen


@needs_build
@pytest.mark.parametrize(("c", "k"), [(12, 2), (20, 5), (30, 1)])
def test_compiled_set_up_is_numpys(c, k):
    """The compiled force map (K's zeros skipped) is structured.force_map's [K J, K G^T] with
    unit columns and its zero columns dropped (the random hands' fingers without a contact:
    fewer columns than J has) to 1e-13, and the compiled gather of the solve's blocks is numpy's: P the
    groups' blocks of M[perm][:, zorder], Q = M[perm, n:], Cz = G M[:, zorder], Cw = G M[:, n:]
    (1e-13), the blocks covering every nonzero of M's first n columns."""
    p = force_problem(bench_grasp(c, k))
    model = p.model
    assert model is not None
    M, G = structured_ipm._force_map(model)
    ref = force_map(model.G, model.J, model.K, model.S)
    assert M.shape == ref.shape
    assert np.abs(M - ref).max() <= 1e-13
    plan = structured_ipm.single_plan(Cost.F2, p.cones, p.e, False, (), reduce=False)
    rows = structured_ipm._rows(plan)
    assert rows is not None
    n = M.shape[1] - 6
    lay = structured_ipm._layout(rows[0], p.cones, M[:, :n])
    Pg, Q, Cz, Cw = np.empty(lay.nnz), np.empty((p.cones.c, 6)), np.empty((6, n)), np.empty((6, 6))
    real = structured_ipm._structured_ipm
    real.gather(M, G, lay.perm, lay.zorder, lay.gfs, lay.gz, Pg, Q, Cz, Cw, p.cones.c, n)  # pyright: ignore[reportOptionalMemberAccess]
    Mp = M[lay.perm][:, lay.zorder]
    blocks, o = np.zeros_like(Mp), 0
    for g in range(lay.gfs.size - 1):
        r0, r1, z0, z1 = lay.gfs[g], lay.gfs[g + 1], lay.gz[g], lay.gz[g + 1]
        blocks[r0:r1, z0:z1] = Pg[o : o + (r1 - r0) * (z1 - z0)].reshape(r1 - r0, z1 - z0)
        o += (r1 - r0) * (z1 - z0)
    assert o == Pg.size
    assert np.array_equal(blocks, Mp[:, :n])
    assert np.array_equal(Q, M[lay.perm, n:])
    GM = model.G @ M
    assert np.abs(Cz - GM[:, lay.zorder]).max() <= 1e-13
    assert np.abs(Cw - GM[:, n:]).max() <= 1e-13
