"""The compiled ``solve_rows`` (the interior-point method with the normal matrix assembled per
contact from the distinct rows of ``E_s``) against the dense ``solve_batch`` on the same
programs: the single solve's reduced f2 programs with ``f_max`` of seeded random grasps (every
contact mix: hard, soft, frictionless; coupled hands) and of the power grasp. The two forms sum
the same terms in a different order, so the iterates agree to rounding, not bit for bit:
statuses and iteration counts equal, ``x`` and ``z`` to 1e-6 of their scale (the stopping
tolerance is 1e-8)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synergrasp.forces.batch import ipm
from synergrasp.forces.batch.single import _solve_alone, _solve_rows
from synergrasp.forces.batch.single_program import _assemble, single_plan
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.problem import ForceProblem
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

pytestmark = pytest.mark.skipif(not ipm.available(), reason="the compiled method is not built")


def _problems(random_grasps):
    power = load_grasp(builtin_grasp_path("power_six_contacts"))
    out = []
    for g in [*random_grasps, power]:
        m = g.internal_forces()
        for w_E in (np.zeros(6), np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])):
            p = ForceProblem.from_arrays(
                m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ w_E, 0.1, 30.0
            )
            if p.structural_reason() is None:
                out.append(p)
    return out


def _dense_G(plan, p):
    """``G`` rebuilt from ``plan.rows``: ``alpha_i`` times a row of ``[E_s, 0]`` or of ``I``."""
    ref, alpha, _ = plan.rows
    Bx = np.vstack([np.hstack([p.E_s, np.zeros((p.c, 1))]), np.eye(p.e + 1)])
    return np.where(ref[:, None] >= 0, alpha[:, None] * Bx[np.maximum(ref, 0)], 0.0)


def test_structured_rows_are_the_program(random_grasps):
    """The row descriptor reproduces the assembled ``G`` exactly on every problem."""
    n = 0
    for p in _problems(random_grasps):
        plan = single_plan(Cost.F2, p.cones, p.e, True, ())
        assert plan.rows is not None
        G = _assemble(plan, p, None)[0]
        assert np.array_equal(_dense_G(plan, p), G)
        n += 1
    assert n >= 20


def test_solve_rows_agrees_with_the_dense_method(random_grasps):
    n = n_conv = 0
    for p in _problems(random_grasps):
        plan = single_plan(Cost.F2, p.cones, p.e, True, ())
        G, h, q, *_ = _assemble(plan, p, None)
        xa, za, sa, ia = _solve_alone(G, h, plan.cvec, plan.l, q)
        xb, zb, sb, ib = _solve_rows(plan, np.ascontiguousarray(p.E_s), h, q)
        assert sa[0] == sb[0]
        assert int(ia[0]) == int(ib[0])
        n += 1
        if sa[0] == ipm.CONVERGED:
            n_conv += 1
            np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-6 * (1.0 + np.abs(xa).max()))
            np.testing.assert_allclose(zb, za, rtol=0, atol=1e-6 * (1.0 + np.abs(za).max()))
    assert n >= 20 and n_conv >= 10


def test_solve_rows_refuses_a_cone_across_two_groups():
    """A cone block whose rows lie in two groups of B (or mix unit rows with rows of B) is
    refused with the reason, not solved wrongly."""
    B = np.eye(4)
    ref = np.array([0, 1, 2, 3], dtype=np.int64)  # one SOC of 4 rows over two groups
    gstart = np.array([0, 2, 4], dtype=np.int64)
    args = (B, ref, np.ones(4), gstart, np.array([1.0, 0, 0, 0]), np.ones(4))
    out = (np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(1, np.int8), np.zeros(1, np.int32))
    q = np.array([4], dtype=np.int64)
    with pytest.raises(ValueError, match="mixes unit rows and rows of B, or two groups"):
        ipm._ipm.solve_rows(*args, q, *out, 4, 4, 0, 4, 1e-8, 1e-8, 30, 0)


def test_solve_rows_refuses_a_group_of_more_than_1024_rows():
    """A group of B's rows is a contact's (3 or 4 rows): one of more than 1024 rows is refused
    before any buffer is read, so that the groups' blocks C_g (n_g^2 each, at most 2^20 rows in
    all) keep int offsets; 1024 rows pass that check (and fail the next one, B's size)."""
    B = np.eye(4)
    ref = np.array([0, 1, 2, 3], dtype=np.int64)
    args = (np.ones(4), np.array([1.0, 0, 0, 0]), np.ones(4))
    out = (np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(1, np.int8), np.zeros(1, np.int32))
    q = np.array([4], dtype=np.int64)
    big = np.array([0, 1025], dtype=np.int64)
    with pytest.raises(ValueError, match="increasing by at most 1024 rows"):
        ipm._ipm.solve_rows(B, ref, args[0], big, *args[1:], q, *out, 4, 4, 0, 4, 1e-8, 1e-8, 30, 0)
    edge = np.array([0, 1024], dtype=np.int64)
    with pytest.raises(ValueError, match=r"^solve_rows: B has 128 bytes, expected 32768$"):
        ipm._ipm.solve_rows(
            B, ref, args[0], edge, *args[1:], q, *out, 4, 4, 0, 4, 1e-8, 1e-8, 30, 0
        )


def test_a_buffer_of_the_wrong_size_names_its_binding():
    """The compiled bindings share one buffer check (``_buffers.h``): a buffer whose size does
    not match its shape is refused with the binding's own name, the argument and both sizes."""
    B = np.eye(4)
    ref = np.array([0, 1, 2, 3], dtype=np.int64)
    gstart = np.array([0, 4], dtype=np.int64)
    args = (B, ref, np.ones(4), gstart, np.array([1.0, 0, 0, 0]), np.ones(4))
    out = (np.zeros(3), np.zeros(4), np.zeros(4), np.zeros(1, np.int8), np.zeros(1, np.int32))
    q = np.array([4], dtype=np.int64)
    with pytest.raises(ValueError, match=r"^solve_rows: x has 24 bytes, expected 32$"):
        ipm._ipm.solve_rows(*args, q, *out, 4, 4, 0, 4, 1e-8, 1e-8, 30, 0)
    G, h, c = np.zeros(3), np.zeros(2), np.zeros(2)
    outs = (np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(1, np.int8), np.zeros(1, np.int32))
    with pytest.raises(ValueError, match=r"^solve_batch: G has 24 bytes, expected 32$"):
        ipm._ipm.solve_batch(
            G, h, c, np.array([2], np.int64), *outs, 1, 2, 2, 0, 1e-8, 1e-8, 9, 0, 1
        )


_WITHOUT_LIBRARY = """
import json, sys, warnings
sys.modules["synergrasp.forces.batch._ipm"] = None  # an install without a C compiler
import numpy as np
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
g = load_grasp(builtin_grasp_path("power_six_contacts"))
m = g.internal_forces()
out = []
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    for f_max in (30.0, 1.7, 1.5):  # relaxation accepted; refused (the full program); infeasible
        a = (m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, g.f_min, f_max)
        r = optimize_forces_arrays(*a, method="fast")
        out.append([r.status.value, r.value, r.method, r.fallback])
print(json.dumps(out))
"""


def test_without_the_compiled_method_the_single_solve_is_clarabels():
    """An install without the compiled method: the fast path (relaxed and full f_max programs,
    the structured rows among them) hands every solve to Clarabel with the reason, and the
    results are the Clarabel path's."""
    import json
    import subprocess
    import sys

    from synergrasp.forces.optimize import optimize_forces_arrays

    r = subprocess.run(
        [sys.executable, "-c", _WITHOUT_LIBRARY], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout)
    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    m = g.internal_forces()
    for (status, value, method, fallback), f_max in zip(out, (30.0, 1.7, 1.5), strict=True):
        a = (m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, g.f_min, f_max)
        ref = optimize_forces_arrays(*a)
        assert (
            method == "clarabel" and fallback == "interior-point method: compiled method not built"
        )
        assert status == ref.status.value
        assert (value is None) == (ref.value is None)
        if value is not None:
            assert value == pytest.approx(ref.value, rel=1e-9)


def test_a_binding_f_max_is_solved_on_the_rows_as_clarabel_solves_it(monkeypatch):
    """The power grasp with f_max = 1.7 N (the relaxed optimum's largest contact force is
    1.93 N): the full program goes through ``solve_rows`` and the fast path's optimum, status
    and f_max duals are the Clarabel path's (optimum to 1e-6, duals to 1e-4 of their scale)."""
    from synergrasp.forces.batch import single
    from synergrasp.forces.optimize import optimize_forces_arrays

    calls = []
    solve_rows = single._solve_rows
    monkeypatch.setattr(single, "_solve_rows", lambda *a: calls.append(1) or solve_rows(*a))
    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    m = g.internal_forces()
    a = (m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, g.f_min, 1.7)
    fast, ref = optimize_forces_arrays(*a, method="fast"), optimize_forces_arrays(*a)
    assert calls and fast.method == "fast" and fast.status is ref.status
    assert fast.value == pytest.approx(ref.value, rel=1e-6)
    assert fast.force_excess == pytest.approx(0.0, abs=1e-6)  # the bound is active
    scale = np.abs(ref.dual_f_max).max()
    np.testing.assert_allclose(fast.dual_f_max, ref.dual_f_max, rtol=0, atol=1e-4 * scale)


def test_solve_single_is_the_three_calls_bit_for_bit(random_grasps, monkeypatch):
    """``_ipm.solve_single`` (assembly, method and certificates in one compiled call) against
    the program assembled in numpy, solved and certified apart (``single._attempt_apart``) on
    every fixed-row program (f2 reduced and full, finf; f_max or not; f0 zero or a weight's) of
    seeded random grasps of every contact mix and the power grasp: status, iterations, x, z,
    the force and every certificate quantity identical to the last bit (the dense form: the
    structured rows of large grasps are tests/test_fused_rows.py's), with the early Farkas ray
    test off (``_ipm.farkas_ray``: the three calls' method has none; tests/test_farkas_ray.py)."""
    from synergrasp.forces.batch import single

    monkeypatch.setattr(single, "FUSED_ROWS", False)
    switch = getattr(single._ipm, "farkas_ray", None)  # a build before it has no ray test
    ray_was = switch(False) if switch is not None else None
    try:
        _three_calls(single, random_grasps)
    finally:
        if switch is not None:
            switch(ray_was)


def _three_calls(single, random_grasps):
    """The comparison of :func:`test_solve_single_is_the_three_calls_bit_for_bit`."""
    power = load_grasp(builtin_grasp_path("power_six_contacts"))
    n = 0
    for g in [*random_grasps, power]:
        m = g.internal_forces()
        for w_E in (np.zeros(6), np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])):
            for f_max in (np.inf, 30.0):
                p = ForceProblem.from_arrays(
                    m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ w_E, 0.1, f_max
                )
                if p.structural_reason() is not None:
                    continue
                for cost, has_f_max, reduce in (
                    (Cost.F2, False, True), (Cost.F2, False, False), (Cost.FINF, p.has_f_max, True)
                ):  # fmt: skip
                    plan = single_plan(cost, p.cones, p.e, has_f_max, (), reduce=reduce)
                    assert plan.G_fixed is not None and plan.rows is None
                    x, z, st, it, f, out, _ = single._attempt_apart(plan, p, None)
                    xb, zb, fb, outb, stb, itb, fnorm, _ = single._solve_single(plan, p)
                    assert (int(st[0]), int(it[0])) == (stb[0], itb[0])
                    for a, b in ((x, xb), (z, zb), (f, fb), (out, outb)):
                        assert np.array_equal(a, b, equal_nan=True)
                    # the largest contact force norm, against the cones' own (another sum)
                    ref = float(np.max(p.cones.force_norms(fb)))
                    assert abs(fnorm - ref) <= 1e-14 * max(1.0, ref)
                    n += 1
    assert n >= 60


def test_solve_single_refuses_a_bad_layout():
    """A cone layout that does not add up to the program's rows is refused with the reason."""
    from synergrasp.forces.batch import single

    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    m = g.internal_forces()
    p = ForceProblem.from_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, None, 0.1)
    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
    bad = dataclasses.replace(plan, q=plan.q[:-1].copy())
    with pytest.raises(ValueError, match="l \\+ sum\\(q\\) != m"):
        single._solve_single(bad, p)
    bad = dataclasses.replace(plan, f_owner=np.full(p.c, p.c, dtype=np.int64))
    with pytest.raises(ValueError, match=r"owner not in -1 \.\. nf - 1"):
        single._solve_single(bad, p)
