"""The fused single solve on the structured rows (``_ipm.solve_single`` with ``ref``, ``alpha``,
``gstart``: the normal matrix per contact from ``E_s``'s rows) against the dense fused solve of
the same programs, and the fast path it serves against the Clarabel path, on the seeded random
grasps of ``benchmarks/bench_solve_growth.py`` (c = 3..30 hard fingers, many not force-closure)
and of every contact mix. The two forms sum the same terms in a different order, so their
iterates agree to rounding: statuses equal, ``x`` and ``z`` to 1e-6 of their scale (the
stopping tolerance is 1e-8); the radius the call returns is the numpy
``infeasibility_radius`` of its own ``z``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synergrasp.forces.batch import ipm, single
from synergrasp.forces.batch.single_program import FUSED_ROWS_FROM, _assemble, single_plan
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.optimize import solve_gfo
from synergrasp.forces.problem import ForceProblem

from .test_fast_path import _growth_models

pytestmark = pytest.mark.skipif(not ipm.available(), reason="the compiled method is not built")

CONTACTS = (3, 4, 6, 8, 10, 12, 15, 20, 25, 30)


def _growth(contacts, per_c, with_model=False):
    """``bench_solve_growth.cases``' problems (f_min = 0.1 N, f0 = 0, all synergies), with
    their models (the default path's structured solve may run) or from arrays."""
    out = []
    for m in _growth_models(contacts, per_c):
        p = ForceProblem.from_arrays(m.E_s, ["hard_finger"] * (m.c // 3), 1.0, 0.01, m.rank_G)
        if with_model:
            p = ForceProblem(p.cones, m.E_s, m.rank_G, np.zeros(m.c), 0.1, J=m.J, S=m.S, model=m)
        out.append(p)
    return out


def _loaded(random_grasps):
    """Every contact mix with a load (f0 = G_K^R w_E): the rows of soft and frictionless
    contacts and a nonzero ``(rho, E_s^T f0)``."""
    out = []
    for g in random_grasps:
        m = g.internal_forces()
        f0 = m.G_KR @ np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
        p = ForceProblem.from_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, f0, 0.1)
        if p.structural_reason() is None:
            out.append(p)
    return out


def _with_rows(plan, p):
    """``plan`` with its structured rows, whatever the number of contacts."""
    from synergrasp.forces.batch.single_program import _structured_rows

    rows = _structured_rows(plan.M, plan.col, p.cones, p.e)
    assert rows is not None
    return dataclasses.replace(plan, fused_rows=rows)


def test_the_fused_rows_are_built():
    """Wherever the compiled method is built, its fused call takes the structured rows and
    returns the radius (``SOLVE_SINGLE_VERSION`` 4, what single.py calls): a stale or partial build fails here
    instead of silently solving every program apart."""
    assert single._SOLVE_SINGLE and single.FUSED_ROWS
    (p,) = _growth((20,), 1)
    assert single_plan(Cost.F2, p.cones, p.e, False, ()).fused_rows is not None
    (p,) = _growth((6,), 1)
    assert FUSED_ROWS_FROM > 6 and single_plan(Cost.F2, p.cones, p.e, False, ()).fused_rows is None


def test_fused_rows_are_the_program(random_grasps):
    """``alpha_i`` times a row of ``[E_s, 0]`` or of ``I`` reproduces the assembled ``G``
    exactly, on every reduced f2 program without ``f_max`` of the growth grasps and the
    loaded mixes."""
    n = 0
    for p in [*_growth(CONTACTS, 2), *_loaded(random_grasps)]:
        plan = _with_rows(single_plan(Cost.F2, p.cones, p.e, False, ()), p)
        ref, alpha, gstart = plan.fused_rows
        assert gstart[0] == 0 and gstart[-1] == p.c and np.all(np.diff(gstart) >= 0)
        Bx = np.vstack([np.hstack([p.E_s, np.zeros((p.c, 1))]), np.eye(p.e + 1)])
        G_rows = np.where(ref[:, None] >= 0, alpha[:, None] * Bx[np.maximum(ref, 0)], 0.0)
        assert np.array_equal(G_rows, _assemble(plan, p, None)[0])
        n += 1
    assert n >= 30


def test_fused_rows_agree_with_the_dense_fused_solve(random_grasps):
    """Structured rows against the dense normal matrix in the same fused call: statuses and
    iteration counts equal, ``x``, ``z`` and the certified force to 1e-6 of their scale, the
    certificate quantities to 1e-6, the radius to 1e-9 relative; the radius is the numpy
    ``infeasibility_radius`` of the returned ``z`` (to 1e-12) and 0 unless INFEASIBLE."""
    n = n_conv = n_inf = 0
    for p in [*_growth(CONTACTS, 3), *_loaded(random_grasps)]:
        plan = single_plan(Cost.F2, p.cones, p.e, False, ())
        dense = dataclasses.replace(plan, fused_rows=None)
        rows = _with_rows(plan, p)
        xa, za, fa, outa, sta, ita, fna, rada = single._solve_single(dense, p)
        xb, zb, fb, outb, stb, itb, fnb, radb = single._solve_single(rows, p)
        assert (sta, ita) == (stb, itb), (p.c, sta, ita, itb)
        G, h, q, *_ = _assemble(plan, p, None)
        for z, rad, st in ((za, rada, sta[0]), (zb, radb, stb[0])):
            expect = float(ipm.infeasibility_radius(G[None], h[None], z[None], plan.l, q)[0])
            if st == ipm.INFEASIBLE:
                assert rad == pytest.approx(expect, rel=1e-12)
            else:
                assert rad == 0.0
        n += 1
        if sta[0] == ipm.CONVERGED:
            n_conv += 1
            for a, b in ((xa, xb), (za, zb), (fa, fb)):
                np.testing.assert_allclose(b, a, rtol=0, atol=1e-6 * (1.0 + np.abs(a).max()))
            np.testing.assert_allclose(outb, outa, rtol=0, atol=1e-6)
            assert fnb == pytest.approx(fna, rel=1e-6)
        if sta[0] == ipm.INFEASIBLE:
            n_inf += 1
            R = single.INFEASIBLE_RADIUS  # both proofs or neither
            assert min(rada, radb) >= R or max(rada, radb) < R
    assert n >= 40 and n_conv >= 15 and n_inf >= 5


def test_the_default_path_matches_clarabel_over_the_growth_grasps():
    """The default single solve (``method="fast"``, with the model) against the Clarabel path
    at c = 3..30: statuses identical, optima to 1e-6, the fast path's optimum certified (its
    forces in the cones, ``f_n >= f_min``); most decided by the compiled method itself."""
    cache = SolverCache()
    decided = total = 0
    for p in _growth(CONTACTS, 3, with_model=True):
        ref = solve_gfo(p, "f2", cache)
        fast = solve_gfo(p, "f2", cache, method="fast")
        assert fast.status is ref.status, (p.c, ref.status, fast.status, fast.fallback)
        total += 1
        decided += fast.method == "fast"
        if ref.value is None:
            assert fast.value is None
            continue
        assert fast.value == pytest.approx(ref.value, rel=1e-6)
        f = np.asarray(fast.f)
        assert float(np.max(p.cones.cone_residuals(f))) <= 1e-6 * max(1.0, np.abs(f).max())
        assert float(np.min(f[p.cones.normal])) >= 0.1 - 1e-6
    assert decided >= 0.75 * total, f"{decided} of {total}"


def _args(p, plan, rows):
    """The 27 arguments of ``solve_single`` for ``p`` on ``plan`` with ``rows``."""
    m, nx, m0 = plan.dims
    E = np.ascontiguousarray(p.E_s)
    x, z, f, out = np.zeros(nx), np.zeros(m), np.empty(p.c), np.empty(11)
    return (
        E, p.f0, *plan.lim_csr, plan.G_fixed, plan.cvec, plan.q, plan.spec, x, z, f,
        out, plan.zero_tail, m, nx, plan.l, m0, p.c, p.f_min, 0.0, 1e-8, 30, 0, plan.f_owner,
        *rows,
    )  # fmt: skip


def test_bad_structured_rows_are_refused_before_use():
    """Rows whose indices would read outside ``E`` or ``x``, groups that do not cover ``E``'s
    rows, a cone across two groups, and arrays of the wrong size are refused with the reason
    (a ValueError), never read."""
    (p,) = _growth((10,), 1)
    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
    ref, alpha, gstart = plan.fused_rows
    nx = p.e + 1
    bad_ref = ref.copy()
    bad_ref[3] = p.c + nx  # one past the unit rows
    cases = {
        "ref >= nf \\+ nx": (bad_ref, alpha, gstart),
        "gstart not 0": (ref, alpha, np.append(gstart[:-1], p.c - 1)),
        "increasing from 0": (ref, alpha, np.concatenate([[1], gstart[1:]])),
        "not 0 <= ": (ref, alpha, np.array([0], dtype=np.int64)),
        "mixes unit rows and rows of E, or two groups": (
            ref, alpha, np.array([0, 1, *gstart[2:]], dtype=np.int64)
        ),
        "ref has": (ref[:-1].copy(), alpha, gstart),
        "alpha has": (ref, alpha[:-1].copy(), gstart),
    }  # fmt: skip
    descending = gstart.copy()
    descending[1], descending[2] = descending[2], descending[1]
    cases["increasing"] = (ref, alpha, descending)
    cases["gstart not 0 <= "] = (ref, alpha, gstart.astype(np.float64))  # its bits as int64
    for msg, rows in cases.items():
        with pytest.raises(ValueError, match=msg):
            ipm._ipm.solve_single(*_args(p, plan, rows))
    st, it, _, _ = ipm._ipm.solve_single(*_args(p, plan, (ref, alpha, gstart)))
    assert st in (ipm.CONVERGED, ipm.INFEASIBLE) and it > 0


def test_bad_limit_nonzeros_are_refused_before_use():
    """``M_lim``'s nonzeros (``lim_ptr``, ``lim_idx``, ``lim_val``: SinglePlan.lim_csr) that
    would read outside ``E`` or ``f0``, rows out of order or arrays of the wrong size are
    refused with the reason (a ValueError), never read; the plan's own are ``M_lim``'s
    nonzeros exactly (scipy's CSR of the dense matrix)."""
    import scipy.sparse as sp

    (p,) = _growth((10,), 1)
    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
    ptr, idx, val = plan.lim_csr
    ref = sp.csr_matrix(plan.M_lim)
    ref.sort_indices()
    assert np.array_equal(ptr, ref.indptr) and np.array_equal(idx, ref.indices)
    assert np.array_equal(val, ref.data) and val.size == np.count_nonzero(plan.M_lim)
    args = list(_args(p, plan, plan.fused_rows))
    bad_idx = idx.copy()
    bad_idx[0] = p.c + 2  # one past the f_max column
    swapped = idx.copy()
    r = int(np.flatnonzero(np.diff(ptr) >= 2)[0])  # a row with two nonzeros
    swapped[ptr[r]], swapped[ptr[r] + 1] = swapped[ptr[r] + 1], swapped[ptr[r]]
    long_row = ptr.copy()
    long_row[1:] += p.c + 3  # a first row of more than nf + 2 entries
    cases = {
        "lim_idx not increasing in 0 .. nf \\+ 1": (ptr, bad_idx, val),
        "lim_idx not increasing": (ptr, swapped, val),
        "lim_ptr not from 0": (np.concatenate([[1], ptr[1:]]), idx, val),
        "increasing by at most nf \\+ 2": (long_row, idx, val),
        "lim_ptr has": (ptr[:-1].copy(), idx, val),
        "lim_idx has": (ptr, idx[:-1].copy(), val),
        "lim_val has": (ptr, idx, val[:-1].copy()),
    }
    for msg, csr in cases.items():
        with pytest.raises(ValueError, match=msg):
            ipm._ipm.solve_single(*args[:2], *csr, *args[5:])
    st, it, _, _ = ipm._ipm.solve_single(*args)
    assert st in (ipm.CONVERGED, ipm.INFEASIBLE) and it > 0


def test_more_columns_than_rows_are_refused():
    """``nx > m`` (the method needs rank G = nx; the early ray's scratch and scale_rows' column
    scratch hold m) is refused before any buffer is read, where it read past them before."""
    (p,) = _growth((10,), 1)
    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
    args = list(_args(p, plan, plan.fused_rows))
    nx = args[15]
    args[14], args[16], args[17] = nx - 1, 0, nx - 1  # m, l, m0
    with pytest.raises(ValueError, match="solve_single: sizes out of range"):
        ipm._ipm.solve_single(*args)


_FINGERPRINT = """
import dataclasses, hashlib, json, sys
sys.path.insert(0, sys.argv[1])
from tests.test_fused_rows import CONTACTS, _growth, _with_rows
from synergrasp.forces.batch import single
from synergrasp.forces.batch.single_program import single_plan
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.batch import _ipm
h = hashlib.sha256()
for p in _growth(CONTACTS, 2):
    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
    for plan in (_with_rows(plan, p), dataclasses.replace(plan, fused_rows=None)):
        x, z, f, out, st, it, fnorm, radius = single._solve_single(plan, p)
        h.update(repr((st, it, fnorm, radius)).encode())
        for a in (x, z, f, out):
            h.update(a.tobytes())
from synergrasp.forces.batch import structured_ipm
for p in _growth((20, 30), 2, with_model=True):  # the model-coordinate solve (_structured_ipm)
    r = structured_ipm.solve(p)
    h.update(type(r).__name__.encode())
    for name in ("radius", "iterations", "status", "diag"):
        h.update(repr(getattr(r, name, None)).encode())
    for name in ("x", "z"):
        a = getattr(r, name, None)
        if a is not None:
            h.update(a.tobytes())
print(_ipm.AVX2, getattr(_ipm, "AVX512", 0), getattr(_ipm, "ISA", _ipm.AVX2), h.hexdigest())
"""


def _cpu_isa() -> int | None:
    """The kernels' ISA level this CPU supports (0 SSE2, 1 AVX2, 2 AVX-512 with avx512f, dq,
    bw and vl), read from /proc/cpuinfo independently of the module; None where it cannot be
    read (not Linux on x86-64)."""
    import platform
    from pathlib import Path

    info = Path("/proc/cpuinfo")
    if platform.machine() not in ("x86_64", "AMD64") or not info.exists():
        return None
    flags = next(
        (set(ln.split(":", 1)[1].split()) for ln in info.read_text().splitlines()
         if ln.startswith("flags")),
        set(),
    )  # fmt: skip
    if "avx2" not in flags:
        return 0
    return 2 if {"avx512f", "avx512dq", "avx512bw", "avx512vl"} <= flags else 1


def test_every_isa_level_gives_the_same_bits():
    """The structured rows' kernels (``_ipm.c``: ``gram_tiles``, ``rows_T``, the products with
    ``E_s``) and the early ray test's are compiled for any x86-64 (SSE2), with AVX2 and with
    AVX-512, and chosen at import: the same operations on wider vectors, so the solves of the
    growth grasps (structured rows and dense, feasible and not) are identical to the last bit
    at every level the CPU has, lowered by ``SYNERGRASP_NO_AVX2`` (to SSE2) and
    ``SYNERGRASP_NO_AVX512`` (to AVX2). The levels the module reports are checked against the
    CPU's flags, so a build that lost a level fails here instead of comparing a level with
    itself."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    expected = _cpu_isa()
    if expected is None:
        pytest.skip("not Linux on x86-64: the CPU's level cannot be read independently")
    if expected == 0:
        pytest.skip("this CPU has no AVX2: only the SSE2 kernels run")
    root = str(Path(__file__).parents[1])
    prints = {}
    settings = {
        "sse2": {"SYNERGRASP_NO_AVX2": "1", "SYNERGRASP_NO_AVX512": ""},
        "avx2": {"SYNERGRASP_NO_AVX2": "", "SYNERGRASP_NO_AVX512": "1"},
        "best": {"SYNERGRASP_NO_AVX2": "", "SYNERGRASP_NO_AVX512": ""},
    }
    for name, env in settings.items():
        r = subprocess.run(
            [sys.executable, "-c", _FINGERPRINT, root],
            capture_output=True, text=True, timeout=300, env={**os.environ, **env},
        )  # fmt: skip
        assert r.returncode == 0, r.stderr[-3000:]
        prints[name] = r.stdout.split()
    # (AVX2, AVX512, ISA) as the module reports them: each variable lowers the level, and only it
    assert prints["sse2"][:3] == ["0", "0", "0"]
    assert prints["avx2"][:3] == ["1", "0", "1"]
    assert prints["best"][:3] == ["1", str(int(expected == 2)), str(expected)]
    digests = {name: p[3] for name, p in prints.items()}
    assert all(len(d) == 64 for d in digests.values())
    assert len(set(digests.values())) == 1, digests
