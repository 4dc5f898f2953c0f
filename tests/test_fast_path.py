"""The single-solve fast path (compiled interior-point method, certified, Clarabel behind)
against the Clarabel path: statuses identical, optima to 1e-6, duals in Clarabel's layout."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces, optimize_forces_arrays
from synergrasp.forces.status import Status
from synergrasp.io.grasp_file import load_grasp

from .conftest import EXAMPLES

COSTS = ("f2", "finf", "tau2", "eta2")


def _pair(E_s, g, rank_G, cost, f0, f_min, f_max, J, S, tau_max):
    cache = SolverCache()
    args = (E_s, g.contact_types, g.mu, g.mu_t, rank_G, cost, f0, f_min, f_max, J, S)
    ref = optimize_forces_arrays(*args, cache=cache, tau_max=tau_max)
    fast = optimize_forces_arrays(*args, cache=cache, tau_max=tau_max, method="fast")
    return ref, fast


def _agree(ref, fast):
    assert fast.status is ref.status, (ref.reason, fast.reason, fast.fallback)
    if ref.value is None:
        assert fast.value is None
        return
    assert fast.value == pytest.approx(ref.value, rel=1e-6, abs=1e-9)
    assert fast.cone_violation <= 1e-6 * max(1.0, np.max(np.abs(fast.f)))
    assert fast.normal_margin >= -1e-6


@pytest.mark.parametrize("cost", COSTS)
def test_fast_path_matches_clarabel_on_random_grasps(random_grasps, cost):
    """Seeded random grasps of every contact mix, with and without f_max and torque limits:
    the statuses are Clarabel's and the optima agree to 1e-6; most are decided by the fast
    path itself (not handed back to Clarabel)."""
    decided = total = 0
    for g in random_grasps:
        m = g.internal_forces()
        w_E = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
        f0 = m.G_KR @ w_E
        for f_max, tau_max in ((math.inf, None), (30.0, None), (math.inf, 0.05)):
            ref, fast = _pair(m.E_s, g, m.rank_G, cost, f0, 0.1, f_max, m.J, m.S, tau_max)
            _agree(ref, fast)
            total += 1
            decided += fast.method == "fast"
            if fast.method == "fast":
                assert fast.solver_attempt == 0 and fast.fallback is None
            elif ref.status.has_solution or ref.solver_status != "not called":
                assert fast.fallback  # Clarabel answered, and the reason is recorded
    assert decided >= 0.5 * total, f"only {decided} of {total} decided by the fast path"


def test_fast_path_duals_are_clarabels():
    """On the power grasp (hard fingers, f_max = 30 N) the fast path's duals, mapped to
    Clarabel's rows and the QP's scale, are Clarabel's (the optimum is unique and
    nondegenerate there): cone rows, f_min rows, f_max SOCs, torque rows."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    for cost in COSTS:
        ref, fast = _pair(m.E_s, g, m.rank_G, cost, m.G_KR @ g.w_E, g.f_min, g.f_max, m.J, m.S, 2.0)
        assert fast.method == "fast" and ref.method == "clarabel"
        _agree(ref, fast)
        scale = max(1.0, np.max(np.abs(ref.dual_cone)))
        np.testing.assert_allclose(fast.dual_cone, ref.dual_cone, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_f_min, ref.dual_f_min, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_f_max, ref.dual_f_max, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.dual_tau_max, ref.dual_tau_max, atol=1e-4 * scale)
        np.testing.assert_allclose(fast.f, ref.f, atol=1e-4 * max(1.0, np.max(np.abs(ref.f))))


def test_binding_torque_limit_fast_path():
    """A torque limit that binds (half the unconstrained optimum's largest |tau_j|): same
    status and optimum as Clarabel, the limit met, the binding row's dual positive."""
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    free = optimize_forces_arrays(
        m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", m.G_KR @ g.w_E, g.f_min, g.f_max, m.J
    )
    tau_max = np.full(m.J.shape[1], np.inf)
    j = int(np.argmax(np.abs(free.tau)))
    tau_max[j] = 0.5 * abs(free.tau[j])
    ref, fast = _pair(m.E_s, g, m.rank_G, "f2", m.G_KR @ g.w_E, g.f_min, g.f_max, m.J, m.S, tau_max)
    _agree(ref, fast)
    assert fast.method == "fast"
    assert fast.value > free.value * (1 + 1e-6)
    assert fast.torque_excess <= 1e-6
    assert np.max(fast.dual_tau_max[j]) > 0.0


def test_infeasible_is_proved_by_the_farkas_ray_with_the_clarabel_status(monkeypatch):
    """f_max below f_min's reach: the method stops INFEASIBLE with a Farkas ray, whose radius
    (recomputed from G, h, z) exceeds 1e8, so the fast path answers INFEASIBLE itself, the
    status of the Clarabel path (its closure test says force-closure); with the radius
    threshold out of reach the same problem goes to Clarabel, and ``fallback`` says why."""
    from synergrasp.forces.batch import single

    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    args = (m.E_s, g, m.rank_G, "f2", m.G_KR @ g.w_E, 1.0, 1.05, None, None, None)
    ref, fast = _pair(*args)
    assert ref.status.value == "infeasible"
    assert fast.status is ref.status and fast.method == "fast" and fast.fallback is None
    assert fast.reason == ref.reason
    head, radius = fast.solver_status.split(", radius ")
    assert head == "ipm infeasible (Farkas certificate)"
    assert float(radius) >= single.INFEASIBLE_RADIUS == 1e8
    monkeypatch.setattr(single, "INFEASIBLE_RADIUS", math.inf)
    ref, fast = _pair(*args)
    assert fast.status is ref.status and fast.method == "clarabel"
    assert fast.fallback == "interior-point method: infeasible (Farkas certificate)"


def test_grasp_level_fast_path_fills_the_palm_fields(precision_grasp):
    ref = optimize_forces(precision_grasp, "f2")
    fast = optimize_forces(precision_grasp, "f2", method="fast")
    _agree(ref, fast)
    assert fast.method == "fast"
    np.testing.assert_allclose(fast.f_palm, ref.f_palm, atol=1e-5)
    np.testing.assert_allclose(fast.delta_sigma, ref.delta_sigma, rtol=1e-4, atol=1e-8)


def test_bad_method_is_an_input_error(precision_grasp):
    with pytest.raises(InputError) as err:
        optimize_forces(precision_grasp, "f2", method="ipm")
    assert str(err.value) == "method: expected one of clarabel, fast, structured, got 'ipm'"


def test_structural_cases_need_no_solver(precision_grasp):
    """rank G < 6 / e_s = 0: NOT_FORCE_CLOSURE without a solve on both paths."""
    m = precision_grasp.internal_forces()
    g = dataclasses.replace(precision_grasp)
    ref, fast = _pair(m.E_s[:, :0], g, m.rank_G, "f2", None, 0.1, math.inf, None, None, None)
    assert ref.status is fast.status and fast.status.value == "not_force_closure"
    assert fast.solver_status == "not called"


def _program(problem, cost, W):
    """The fast path's program of ``problem`` and the interior-point iterate of it."""
    from synergrasp.forces.batch.single import _assemble, _solve_alone, single_plan

    plan = single_plan(cost, problem.cones, problem.e, problem.has_f_max, problem.tau_rows)
    W_u = None if W is None else W / (np.linalg.norm(W) or 1.0)
    G, h, q, heads, tails, owner = _assemble(plan, problem, W_u)
    x, z, _, _ = _solve_alone(G, h, plan.cvec, plan.l, q)
    return plan, (G, h, q, heads, tails, owner), x, z


@pytest.mark.skipif(
    __import__("synergrasp.forces.batch.single_closure", fromlist=["_certify"])._certify is None,
    reason="the compiled certificates are not built",
)
@pytest.mark.parametrize("cost", COSTS)
def test_compiled_certificates_match_numpy(random_grasps, cost):
    """The compiled certificate quantities (``_certify.c``) against the numpy ones on the
    iterates of seeded random grasps (every contact mix, f_max, torque limits): the force to
    1e-13 and every quantity to 1e-12 relative to the problem's scale, the dual-cone verdict
    identical — two implementations of the same sums."""
    from synergrasp.forces.batch.single_certify import _certify_numpy, certificates
    from synergrasp.forces.gfo_program import Cost, weight_of
    from synergrasp.forces.problem import ForceProblem

    cost = Cost.parse(cost)
    n = 0
    for g in random_grasps:
        m = g.internal_forces()
        f0 = m.G_KR @ np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
        for f_max, tau_max in ((math.inf, None), (30.0, None), (math.inf, 0.05)):
            p = ForceProblem.from_arrays(
                m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, f0, 0.1, f_max, m.J, m.S, tau_max
            )
            if p.structural_reason() is not None:
                continue
            plan, (G, h, q, *rows), x, z = _program(p, cost, weight_of(cost, p.J, p.S))
            f_c, out_c = certificates(plan, G, h, x, z, p.E_s, p.f0, q, *rows)
            f_n, out_n = _certify_numpy(plan, G, h, x, z, p.E_s, p.f0, q, *rows)
            scale = 1.0 + np.abs(out_n[np.isfinite(out_n)]).max()
            np.testing.assert_allclose(f_c, f_n, rtol=0, atol=1e-13 * scale)
            assert np.array_equal(np.isfinite(out_c), np.isfinite(out_n))
            fin = np.isfinite(out_n)
            np.testing.assert_allclose(out_c[fin], out_n[fin], rtol=0, atol=1e-12 * scale)
            assert out_c[7] == out_n[7]
            n += 1
    assert n >= 30


def test_certificates_reject_a_wrong_iterate():
    """The certificates can fail: on the power grasp (f_max = 30 N) the interior-point iterate
    is accepted, while the same iterate moved off the optimum (y + 1e-3 in one coordinate, a
    feasible but suboptimal force: the gap fails), with a dual entry flipped out of its cone,
    with the dual scaled by 1.1 (no longer a tight bound) or with a NaN is rejected, by the
    compiled and by the numpy certificates alike."""
    from synergrasp.forces.batch.single_certify import _certify_numpy, accept, certificates
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.problem import ForceProblem

    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    p = ForceProblem.from_arrays(
        m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ g.w_E, g.f_min, g.f_max
    )
    plan, (G, h, q, *rows), x, z = _program(p, Cost.F2, None)

    def verdicts(x, z):
        out = []
        for fn in (certificates, _certify_numpy):
            _, o = fn(plan, G, h, x, z, p.E_s, p.f0, q, *rows)
            out.append(accept(plan, Cost.F2, o, float(o[9])))
        return out

    assert verdicts(x, z) == [True, True]
    x_off = x.copy()
    x_off[0] += 1e-3
    z_out = z.copy()
    z_out[plan.l] = -abs(z_out[plan.l]) - 1.0  # an SOC head below its tail's norm
    z_nan = z.copy()
    z_nan[3] = np.nan
    for xb, zb in ((x_off, z), (x, z_out), (x, 1.1 * z), (x, z_nan)):
        assert verdicts(xb, zb) == [False, False]


def _growth_models(contacts, per_c):
    """The models of the seeded random grasps ``benchmarks/bench_solve_growth.py`` builds
    (``ceil(c / 2)`` fingers x 3 joints, c hard-finger contacts: ``3 c`` force components),
    ``per_c`` per c."""
    import warnings

    from synergrasp.errors import SynergraspWarning
    from synergrasp.model.random import random_grasp, random_hand

    out = []
    for c in contacts:
        for k in range(per_c):
            rng = np.random.default_rng(7000 + 100 * c + k)
            hand = random_hand(rng, n_fingers=math.ceil(c / 2), joints=(3, 3))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SynergraspWarning)
                out.append(random_grasp(rng, hand, c).internal_forces())
    return out


def _growth_problems(contacts, per_c):
    """Seeded random grasps as ``benchmarks/bench_solve_growth.py`` builds them (hard fingers,
    mu = 1, f_min = 0.1 N, f0 = 0, all synergies): many are not force-closure."""
    from synergrasp.forces.problem import ForceProblem

    return [
        ForceProblem.from_arrays(m.E_s, ["hard_finger"] * (m.c // 3), 1.0, 0.01, m.rank_G)
        for m in _growth_models(contacts, per_c)
    ]


def test_closure_test_decides_not_force_closure_as_clarabel():
    """On seeded random grasps with 3-10 and 20 contacts and f0 = 0 (a fifth, at 20 contacts
    five of eight, are not force-closure): every status of the fast path is the Clarabel
    path's; the not-force-closure grasps whose margin (Clarabel's) is below -1e-6 are
    decided by the fast path itself (no Clarabel fallback, ``method="fast"``): by the method's
    Farkas ray where that proves the GFO infeasible (no load, no limits: no margin program
    runs), else by its closure test; and the closure test never calls a force-closure grasp
    not force-closure."""
    from synergrasp.forces.batch.single_closure import not_closure
    from synergrasp.forces.closure import solve_closure
    from synergrasp.forces.optimize import NFC_BY_GFO, solve_gfo

    n_nfc = n_fast_nfc = n_farkas = 0
    for p in _growth_problems((3, 4, 6, 8, 10, 20), 8):
        ref = solve_gfo(p, "f2", SolverCache())
        fast = solve_gfo(p, "f2", SolverCache(), "fast")
        _agree(ref, fast)
        if p.structural_reason() is not None:
            continue
        verdict = not_closure(p)
        if ref.status.value != "not_force_closure":
            assert verdict is None
            continue
        margin = solve_closure(p, SolverCache()).margin
        if margin is None or margin > -1e-6:  # a margin of 0: no margin certificate exists
            continue
        n_nfc += 1
        if verdict is not None:
            assert verdict.upper < 0.0 and verdict.margin <= verdict.upper
            assert fast.method == "fast" and fast.fallback is None and fast.value is None
            n_farkas += fast.reason == NFC_BY_GFO
            if fast.reason != NFC_BY_GFO:
                assert fast.reason.startswith(f"margin {verdict.margin:.3g} <= 1e-07")
            # with an f_max that binds nothing, the infeasibility alone proves nothing: the
            # closure test decides (after the relaxation, proved infeasible, and no full solve)
            capped = dataclasses.replace(p, f_max=1e3)
            fast_c = solve_gfo(capped, "f2", SolverCache(), "fast")
            assert fast_c.status is Status.NOT_FORCE_CLOSURE and fast_c.method == "fast"
            assert fast_c.reason.startswith(f"margin {verdict.margin:.3g} <= 1e-07")
            n_fast_nfc += 1
    assert n_nfc >= 6 and n_fast_nfc == n_nfc, (n_nfc, n_fast_nfc)
    assert n_farkas >= n_nfc // 2, (n_farkas, n_nfc)


def test_closure_test_rejects_a_wrong_iterate():
    """The margin certificate can fail: on a grasp it proves not force-closure, the same
    iterate with its dual scaled by 1.5 (a loose bound), a dual head flipped out of its cone,
    the primal moved off the optimum (the bracket widens) or a NaN decides nothing; a
    force-closure grasp's own iterate is certified force-closure and proves no infeasibility."""
    from synergrasp.forces.batch.single_closure import (
        BATCH_MAX_ITER,
        BATCH_TOL,
        margin_program,
        solve_one,
        verdict,
    )

    problems = _growth_problems((4, 6, 8), 8)
    nfc = fc = None
    for p in problems:
        if p.structural_reason() is not None:
            continue
        prog = margin_program(p)
        x, z, st, it = solve_one(*prog[:5], BATCH_TOL, BATCH_MAX_ITER, 1)
        v = verdict(p, prog, x, z, st, it)
        if v is not None and v.infeasible_gfo and nfc is None:
            nfc = (p, prog, x, z, st, it)
        if v is not None and fc is None and x[-1] > 1e-3:  # a clearly positive margin
            fc = (p, prog, x, z, st, it)
    assert nfc is not None and fc is not None
    p, prog, x, z, st, it = nfc
    l = prog[3]
    x_off = x.copy()
    x_off[0] += 1e-2
    z_out = z.copy()
    z_out[l] = -1.0
    z_nan = z.copy()
    z_nan[0] = np.nan
    for xb, zb in ((x, 1.5 * z), (x, z_out), (x_off, z), (x, z_nan)):
        assert verdict(p, prog, xb, zb, st, it) is None
    v = verdict(*fc)
    assert not v.infeasible_gfo and v.closure is Status.FORCE_CLOSURE and v.margin > 1e-3


def test_an_unloaded_infeasible_gfo_is_not_force_closure_where_the_closure_is_inaccurate():
    """Random grasps with 25 and 30 contacts: four of the sixteen are not force-closure with a
    margin of 0, and Clarabel's own margin program stops at AlmostSolved there (closure
    INACCURATE). Without load and upper limits the infeasible GFO itself proves them not
    force-closure (``ForceProblem.infeasible_means_not_closure``): the Clarabel path and the
    fast path both say NOT_FORCE_CLOSURE, for that reason (before: INFEASIBLE, the closure
    test's undecided verdict). With an ``f_max`` the rule does not apply, and the closure
    test's INACCURATE leaves those grasps INFEASIBLE, as before."""
    from synergrasp.forces.closure import solve_closure
    from synergrasp.forces.optimize import NFC_BY_GFO, solve_gfo

    inaccurate = 0
    for p in _growth_problems((25, 30), 8):
        ref = solve_gfo(p, "f2", SolverCache())
        fast = solve_gfo(p, "f2", SolverCache(), "fast")
        _agree(ref, fast)
        assert p.infeasible_means_not_closure
        if solve_closure(p, SolverCache()).status is not Status.INACCURATE:
            continue
        inaccurate += 1
        assert ref.status is Status.NOT_FORCE_CLOSURE and ref.reason == NFC_BY_GFO
        capped = dataclasses.replace(p, f_max=1e3)
        assert not capped.infeasible_means_not_closure
        assert solve_gfo(capped, "f2", SolverCache()).status is Status.INFEASIBLE
    assert inaccurate >= 3, inaccurate


def test_infeasible_means_not_closure_needs_no_load_no_limits_and_f_min():
    """The rule's conditions, one at a time, on one random grasp's problem."""
    p = _growth_problems((6,), 1)[0]
    assert p.infeasible_means_not_closure
    f0 = np.zeros(p.c)
    f0[2] = 1e-9
    for changed in (
        dataclasses.replace(p, f0=f0),
        dataclasses.replace(p, f_min=0.0),
        dataclasses.replace(p, f_max=50.0),
    ):
        assert not changed.infeasible_means_not_closure


def test_reduced_f2_program_is_the_gfo():
    """The reduced f2 epigraph ``(t, rho, E_s^T f0 + y)`` (``single.REDUCED_F2``) against the
    full ``(t, f)`` on the power grasp (f_max 30 N, w_E = gravity-like, 10 synergy subsets):
    both certified, the same optimum to 1e-8 relative, and E_s's orthonormality measured
    below 1e-12; with a basis of the same range that is not orthonormal the fast path measures
    it, solves the full program instead and still answers Clarabel's optimum."""
    from synergrasp.forces.batch.single import _attempt, single_plan
    from synergrasp.forces.batch.single_certify import accept
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.optimize import solve_gfo
    from synergrasp.forces.problem import ForceProblem

    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    rng = np.random.default_rng(3)
    w_E = np.array([0.0, 0.0, -2.0, 0.0, 0.0, 0.0])
    compared = 0
    for _ in range(10):
        sub = sorted(rng.choice(15, size=int(rng.integers(6, 15)), replace=False))
        m = g.internal_forces(S=g.S_full[:, sub])
        p = ForceProblem.from_arrays(
            m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ w_E, g.f_min, 30.0
        )
        if p.structural_reason() is not None:
            continue
        key = (Cost.F2, p.cones, p.e, True, ())
        red, full = single_plan(*key), single_plan(*key, reduce=False)
        assert red.tail is not None and full.tail is None
        assert red.q[-1] == p.e + 2 and full.q[-1] == p.c + 1
        *_, out_r, up_r, _, _ = _attempt(red, p, Cost.F2, None)
        *_, out_f, up_f, _, _ = _attempt(full, p, Cost.F2, None)
        if not (accept(red, Cost.F2, out_r, up_r) and accept(full, Cost.F2, out_f, up_f)):
            continue  # not force-closure with this subset: nothing to compare
        assert out_r[10] <= 1e-12 and out_f[10] == 0.0
        assert up_r == pytest.approx(up_f, rel=1e-8)
        compared += 1
    assert compared >= 5, compared
    # the same range, a skewed basis: E_s A with A upper triangular (not orthonormal)
    m = g.internal_forces()
    A = np.eye(m.e_s) + np.triu(rng.uniform(0.0, 0.5, (m.e_s, m.e_s)), 1)
    p = ForceProblem.from_arrays(
        m.E_s @ A, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ w_E, g.f_min, 30.0
    )
    red = single_plan(Cost.F2, p.cones, p.e, True, ())
    *_, out_r, _, _, _ = _attempt(red, p, Cost.F2, None)
    assert out_r[10] > 1e-3
    ref = solve_gfo(p, "f2", SolverCache())
    fast = solve_gfo(p, "f2", SolverCache(), "fast")
    assert fast.method == "fast"
    _agree(ref, fast)


def test_numpy_certificates_give_the_same_answers(monkeypatch):
    """Without the compiled certificates (an install without a C compiler builds neither
    extension; here only ``_certify`` is hidden) the numpy ones decide the same: the closure
    test's margins to 1e-12 on not-force-closure random grasps, and the fast path's statuses,
    methods and optima on random grasps and the power grasp."""
    from synergrasp.forces.batch import single_certify, single_closure
    from synergrasp.forces.optimize import solve_gfo
    from synergrasp.forces.problem import ForceProblem

    problems = _growth_problems((4, 6, 8, 10), 4)
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    problems.append(
        ForceProblem.from_arrays(
            m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ g.w_E, g.f_min, g.f_max
        )
    )
    compiled = [
        (solve_gfo(p, "f2", SolverCache(), "fast"), single_closure.margin_certificate(p))
        for p in problems
    ]
    monkeypatch.setattr(single_closure, "_certify", None)
    monkeypatch.setattr(single_certify, "_certify", None)
    n_nfc = 0
    for p, (res, cert) in zip(problems, compiled, strict=True):
        res_n = solve_gfo(p, "f2", SolverCache(), "fast")
        assert (res_n.status, res_n.method) == (res.status, res.method)
        if res.value is not None:
            assert res_n.value == pytest.approx(res.value, rel=1e-12)
        cert_n = single_closure.margin_certificate(p)
        assert (cert_n is None) == (cert is None)
        if cert is not None:
            assert cert_n.margin == pytest.approx(cert.margin, abs=1e-12)
            assert cert_n.upper == pytest.approx(cert.upper, abs=1e-12)
            n_nfc += cert.infeasible_gfo
    assert n_nfc >= 2


def test_margin_certificate_decisions():
    """The decision rules of a certified margin: infeasible (GFO, f0 = 0) only below -1e-4,
    the closure's band of inaccurate margins; the closure status by the batch's rule."""
    from synergrasp.forces.batch.single_closure import MarginCertificate

    def cert(lo, up):
        return MarginCertificate(lo, up, 9, "ipm converged, margin certified")

    assert cert(-2e-4 - 1e-9, -2e-4).infeasible_gfo
    assert not cert(-5e-5 - 1e-9, -5e-5).infeasible_gfo  # Clarabel may call it inaccurate
    assert cert(-5e-5 - 1e-9, -5e-5).closure is Status.NOT_FORCE_CLOSURE
    assert cert(1e-3, 1e-3 + 1e-9).closure is Status.FORCE_CLOSURE
    assert cert(1e-7, 1e-7 + 1e-9).closure is None  # at the threshold: undecided
    assert cert(-0.01, -0.01).reason.startswith("margin -0.01 <= 1e-07")


def test_f_max_relaxation_is_the_full_program(monkeypatch):
    """An f2 GFO with f_max (30 N, no contact near it) solved first without its f_max cones
    (``single.RELAX_F_MAX``): the same status, optimum (1e-8 relative), forces and duals in
    Clarabel's layout (f_max duals 0) as the full program on the fast path, and Clarabel's
    optimum; with f_max below the relaxed optimum's largest force the relaxation is refused
    and the full program answers, as Clarabel does."""
    from synergrasp.forces.batch import single

    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    m = g.internal_forces()
    f0 = m.G_KR @ np.array([0.0, 0.0, -2.0, 0.0, 0.0, 0.0])
    args = (m.E_s, g, m.rank_G, "f2", f0, g.f_min, 30.0, None, None, None)
    ref, relaxed = _pair(*args)
    monkeypatch.setattr(single, "RELAX_F_MAX", False)
    _, full = _pair(*args)
    monkeypatch.setattr(single, "RELAX_F_MAX", True)
    assert relaxed.method == full.method == "fast"
    assert relaxed.solver_status.endswith(", f_max relaxed")
    assert not full.solver_status.endswith(", f_max relaxed")
    _agree(ref, relaxed)
    assert relaxed.value == pytest.approx(full.value, rel=1e-8)
    # both certified to a gap of 1e-7 relative: ||f - f*||^2 <= 2e-7 ||f*||^2 for each (the cost
    # ||f||^2 is 2-strongly convex on the GFO's convex feasible set, f* its minimiser)
    assert np.linalg.norm(relaxed.f - full.f) <= 2 * math.sqrt(2e-7) * np.linalg.norm(full.f)
    assert not np.any(relaxed.dual_f_max) and relaxed.force_excess < 0
    scale = np.abs(full.dual_cone).max()
    np.testing.assert_allclose(relaxed.dual_cone, full.dual_cone, atol=1e-5 * scale)
    np.testing.assert_allclose(relaxed.dual_f_min, full.dual_f_min, atol=1e-5 * scale)
    np.testing.assert_allclose(full.dual_f_max, 0.0, atol=1e-5 * scale)
    # f_max below the optimum's largest contact force: the bound is active
    f_max = 0.95 * max(float(np.linalg.norm(fc[:3])) for fc in relaxed.f_contact)
    ref, fast = _pair(m.E_s, g, m.rank_G, "f2", f0, g.f_min, f_max, None, None, None)
    _agree(ref, fast)
    assert ref.status.value == "optimal" and ref.force_excess == pytest.approx(0.0, abs=1e-6)
    assert fast.method == "fast" and not fast.solver_status.endswith(", f_max relaxed")


def test_result_builder_is_the_constructor(precision_grasp):
    """``optimize._optimum`` (the fields written into the object's dictionary) builds the object
    ``ForceOptimum(...)`` builds: every field the same, defaults included, frozen, on a solved
    fast-path problem and a Clarabel one."""
    from synergrasp.forces.force_optimum import ForceOptimum

    m = precision_grasp.internal_forces()
    for method in ("fast", "clarabel"):
        res = optimize_forces_arrays(
            m.E_s, precision_grasp.contact_types, precision_grasp.mu, precision_grasp.mu_t,
            m.rank_G, "f2", None, 0.1, 30.0, method=method,
        )  # fmt: skip
        assert res.method == method and res.status is Status.OPTIMAL
        # exactly the dataclass's fields: no stray key of the solver's info, none missing
        assert vars(res).keys() == {f.name for f in dataclasses.fields(ForceOptimum)}
        for name in ("f_palm", "m_palm", "delta_sigma", "delta_xi_E", "torque_excess", "eta"):
            assert getattr(res, name) is None, name  # the defaults this problem leaves
        assert res.fallback is None and res.value == pytest.approx(math.sqrt(res.f @ res.f))
        assert np.array_equal(np.concatenate(res.f_contact), res.f)
        with pytest.raises(dataclasses.FrozenInstanceError):
            res.value = 0.0  # type: ignore[misc]


def test_problem_and_solution_builders_are_the_constructors(precision_grasp):
    """``ForceProblem.from_arrays`` and ``single._fast_solution`` (one dictionary update each)
    build the objects their dataclass constructors build: every field the same object, frozen;
    a subclass of ``ForceProblem`` still goes through its constructor."""
    from synergrasp.forces.batch.single import FastSolution, _fast_solution
    from synergrasp.forces.problem import ForceProblem

    g = precision_grasp
    m = g.internal_forces()
    p = ForceProblem.from_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, None, 0.1, 30.0)
    from synergrasp.forces.cones import contact_cones

    cones = contact_cones(g.contact_types, g.mu, g.mu_t)  # the constructor, built on its own
    fresh = ForceProblem(cones, np.array(m.E_s), m.rank_G, np.zeros(m.E_s.shape[0]), 0.1, 30.0)
    assert vars(p).keys() == vars(fresh).keys() and p.model is None and p.f_max == 30.0
    assert p.cones.types == cones.types and np.array_equal(p.cones.normal, cones.normal)
    for name in ("E_s", "f0"):
        assert np.array_equal(getattr(p, name), getattr(fresh, name)), name
    assert (p.rank_G, p.f_min, p.J, p.S, p.tau_max) == (m.rank_G, 0.1, None, None, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.f_max = 1.0  # type: ignore[misc]

    class Sub(ForceProblem):
        pass

    sub = Sub.from_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, None, 0.1, 30.0)
    assert type(sub) is Sub and np.array_equal(sub.E_s, p.E_s)
    args = (np.zeros(3), np.ones(4), 7, "ipm converged, certified", (1.0,), None)
    built, ref = _fast_solution(*args), FastSolution(*args)
    assert vars(built).keys() == vars(ref).keys()
    for f in dataclasses.fields(FastSolution):  # the positional order of the builder's fields
        assert getattr(built, f.name) is getattr(ref, f.name), f.name


def test_relaxation_force_norms_are_the_cones(random_grasps):
    """The relaxed solve's ``||f_i||`` by one product (``single._relaxation``'s ``agg``) equals
    :meth:`ContactCones.force_norms` to rounding on seeded random forces of every contact mix."""
    from synergrasp.forces.batch.single import _relaxation
    from synergrasp.forces.cones import contact_cones

    rng = np.random.default_rng(11)
    for g in random_grasps:
        cones = contact_cones(g.contact_types, g.mu, g.mu_t)
        agg = _relaxation(cones, 1)[2]
        f = rng.standard_normal(cones.c) * 10.0
        np.testing.assert_allclose(np.sqrt(agg @ (f * f)), cones.force_norms(f), rtol=1e-15)


def test_problem_validation_shortcut_is_check_array():
    """``ForceProblem.from_arrays``'s shortcut for float64 arrays (``problem._float_rows``)
    returns what ``check_array`` returns (a copy, equal), sends every bad array to it (the same
    error messages: NaN, infinity, wrong shape; other dtypes converted as it converts them)."""
    from synergrasp.checks import check_array
    from synergrasp.forces.problem import _float_rows

    rng = np.random.default_rng(5)
    E = rng.standard_normal((6, 3))
    out = _float_rows(E, "E_s", 6, 2)
    assert out is not E and np.array_equal(out, check_array(E, "E_s", (6, None)))
    big = np.full((6, 3), 1e308)  # finite, however large
    assert np.array_equal(_float_rows(big, "E_s", 6, 2), big)
    assert np.array_equal(_float_rows(E.astype(np.float32), "E_s", 6, 2), E.astype(np.float32))
    for bad in (np.where(np.eye(6, 3) > 0, np.nan, E), np.where(np.eye(6, 3) > 0, np.inf, E)):
        with pytest.raises(InputError) as mine:
            _float_rows(bad, "E_s", 6, 2)
        with pytest.raises(InputError) as ref:
            check_array(bad, "E_s", (6, None))
        assert str(mine.value) == str(ref.value) and "finite" in str(mine.value)
    with pytest.raises(InputError, match=r"^f0: expected shape \(6\), got \(5,\)"):
        _float_rows(np.zeros(5), "f0", 6, 1)
    with pytest.raises(InputError, match=r"^E_s: expected shape \(6, any\), got \(6,\)"):
        _float_rows(np.zeros(6), "E_s", 6, 2)


def test_a_farkas_proof_skips_the_margin_program_and_the_full_solve(monkeypatch):
    """Not-force-closure random grasps with 20 contacts: where the method's Farkas ray proves
    the GFO infeasible and the problem has no load and no limits, no margin program runs;
    with an f_max, a relaxation proved infeasible is not followed by the full program (one
    solve, then the closure test). Statuses are the Clarabel path's throughout."""
    from synergrasp.forces.batch import single
    from synergrasp.forces.optimize import NFC_BY_GFO, solve_gfo

    calls = {"margin": 0, "solve": 0}  # margin programs, compiled GFO solves
    margin, solve = single.margin_certificate, single._solve_single

    def count(name, fn):
        def wrapped(*a):
            calls[name] += 1
            return fn(*a)

        return wrapped

    monkeypatch.setattr(single, "margin_certificate", count("margin", margin))
    monkeypatch.setattr(single, "_solve_single", count("solve", solve))
    n_farkas = n_relaxed = 0
    for p in _growth_problems((20,), 8):
        for q in (p, dataclasses.replace(p, f_max=1e3)):
            ref = solve_gfo(q, "f2", SolverCache())
            calls.update(margin=0, solve=0)
            fast = solve_gfo(q, "f2", SolverCache(), "fast")
            _agree(ref, fast)
            if fast.reason == NFC_BY_GFO and fast.fallback is None:  # the fast path's proof
                assert q.infeasible_means_not_closure and calls == {"margin": 0, "solve": 1}
                n_farkas += 1
            elif q.has_f_max and fast.method == "fast" and ref.status is Status.NOT_FORCE_CLOSURE:
                if calls["solve"] == 1:  # the relaxation proved it; the closure test decided
                    assert calls["margin"] == 1
                    n_relaxed += 1
    assert n_farkas >= 3 and n_relaxed >= 3, (n_farkas, n_relaxed)
