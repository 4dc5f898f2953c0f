"""Every synergy subset of the power grasp: batched path vs reused Clarabel vs a CVXPY loop.

All 32,767 non-empty subsets of the 15 Santello synergies on the six-contact power grasp
(``examples/grasps/power_six_contacts.toml``, a reconstruction: c = 18, rank G = 6, h = e = 12,
hard fingers, the grasp file's mu = 0.5, f_min = 1 N, f_max = 30 N), force closure (margin
program) and the ||f||_2 force optimisation (34), end to end from the grasp to the results:

- batched: stacked subset bases + the compiled (C) interior-point method (synergrasp.forces.batch),
  Clarabel for the instances it cannot certify; the first call in a fresh process (imports and
  the first batched call; nothing is compiled at run time) is reported separately;
- Clarabel: per subset the core's internal_forces and the reused-solver Clarabel path
  (force_closure_arrays, optimize_forces_arrays);
- CVXPY: per subset the core's internal_forces and both programs built with CVXPY and solved
  (ECOS), the "plain loop".

The two per-subset loops are timed on random samples (``--clarabel-sample``, ``--cvxpy-sample``;
0 = every subset) and extrapolated to 32,767; the table says so. Agreement of the batched results
with the Clarabel path on its sample is checked and printed.

The batched path is also timed through the sweep runner (``examples/sweep_power_all_subsets.toml``
to Parquet chunk files, in-process).

Second part, a sweep of another shape: ``examples/sweep_offsets_grid.toml``, the power grasp with
all synergies at 21 x 21 object-centre offsets (441 problems, each its own G, J, K, E_s),
through the sweep runner (force closure + ||f||_2, Parquet output, models built afresh) against
a plain Python loop over ``optimize_forces`` (||f||_2 only) on the same grasps; the model build
(``synergrasp.sweep.models.sweep_models``, the same for both) is timed on its own, and the
optima are compared. Run: ``PYTHONPATH=src python benchmarks/bench_sweep.py [--grid-only]``
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from pathlib import Path

import numpy as np

from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.solve import batched_force_closure, batched_gfo
from synergrasp.forces.closure import force_closure_arrays
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp

GRASP = Path(__file__).parents[1] / "examples" / "grasps" / "power_six_contacts.toml"


def batched(path, subsets):
    g = load_grasp(path)
    model = shared_model(g.G, g.J, g.K)
    E, _ = subset_bases(model, g.S_full, subsets)
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    res = batched_gfo(
        E,
        g.contact_types,
        g.mu,
        g.mu_t,
        model.rank_G,
        "f2",
        model.G_KR @ g.w_E,
        g.f_min,
        g.f_max,
        closure=cl,
    )
    return cl, res


def former_path(path, subsets):
    """:func:`batched` as it was before this session's changes on this side of the compiled
    method: subset bases by stacked SVDs only, each subset its own basis and programs, margin
    programs with one refinement step, no phase-one infeasibility certificate."""
    from synergrasp.forces.batch import bases, solve

    flags = (bases, "PREFIX_BASES"), (bases, "SHARE_FULL_RANGE"), (solve, "CERTIFY_INFEASIBLE")
    saved = [getattr(m, a) for m, a in flags], solve.MARGIN_REFINE
    for m, a in flags:
        setattr(m, a, False)
    solve.MARGIN_REFINE = 1
    try:
        return batched(path, subsets)
    finally:
        for (m, a), v in zip(flags, saved[0], strict=True):
            setattr(m, a, v)
        solve.MARGIN_REFINE = saved[1]


def parts(path, subsets, repeat=3):
    """Best-of-``repeat`` times (s) of the batched path's parts: bases (Gram-Schmidt + SVDs, and
    SVDs only), closure (margin refinement 0 and 1), GFO; alternating, same process."""
    from synergrasp.forces.batch import bases, solve

    g = load_grasp(path)
    model = shared_model(g.G, g.J, g.K)
    out: dict[str, list[float]] = {}

    def timed(name, f, *a, **k):
        t = time.perf_counter()
        r = f(*a, **k)
        out.setdefault(name, []).append(time.perf_counter() - t)
        return r

    args = (g.contact_types, g.mu, g.mu_t, model.rank_G)
    f0 = model.G_KR @ g.w_E
    for _ in range(repeat):
        E, _ = timed("bases", subset_bases, model, g.S_full, subsets)
        bases.PREFIX_BASES = False
        timed("bases, SVDs only", subset_bases, model, g.S_full, subsets)
        bases.PREFIX_BASES = True
        cl = timed("closure", batched_force_closure, E, *args)
        solve.MARGIN_REFINE = 1
        timed("closure, refine 1", batched_force_closure, E, *args)
        solve.MARGIN_REFINE = 0
        timed("gfo", batched_gfo, E, *args, "f2", f0, g.f_min, g.f_max, closure=cl)
    return {k: min(v) for k, v in out.items()}


def cpu_one_thread(subsets, repeat=3):
    """CPU time (s) of the batched path and the former one with the compiled method on one
    thread, best of ``repeat`` alternating: a figure the machine's load moves far less than
    wall time (BLAS held at one thread as well)."""
    from synergrasp.forces.batch.ipm import get_num_threads, set_num_threads
    from synergrasp.model._threads import blas_single_thread

    n = get_num_threads()
    set_num_threads(1)
    out: dict[str, list[float]] = {"new": [], "former": []}
    try:
        with blas_single_thread():
            for _ in range(repeat):
                for name, f in (("new", batched), ("former", former_path)):
                    t = time.process_time()
                    f(GRASP, subsets)
                    out[name].append(time.process_time() - t)
    finally:
        set_num_threads(n)
    return {k: min(v) for k, v in out.items()}


def clarabel_loop(path, subsets):
    g = load_grasp(path)
    cache = SolverCache()
    out = []
    for sub in subsets:
        m = g.internal_forces(S=g.S_full[:, list(sub)])
        fc = force_closure_arrays(m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, cache)
        opt = optimize_forces_arrays(
            m.E_s,
            g.contact_types,
            g.mu,
            g.mu_t,
            m.rank_G,
            "f2",
            m.G_KR @ g.w_E,
            g.f_min,
            g.f_max,
            cache=cache,
        )
        out.append((fc, opt))
    return out


def cvxpy_loop(path, subsets):
    import cvxpy as cp

    g = load_grasp(path)
    out = []
    for sub in subsets:
        m = g.internal_forces(S=g.S_full[:, list(sub)])
        e = m.e_s
        if m.rank_G < 6 or e == 0:
            out.append(None)
            continue
        y, t = cp.Variable(e), cp.Variable()
        f = m.E_s @ y
        cons = [cp.sum(f[2::3]) == 1]
        cons += [
            cp.norm(f[3 * i : 3 * i + 2]) <= g.mu * (f[3 * i + 2] - t) for i in range(g.c // 3)
        ]
        p1 = cp.Problem(cp.Maximize(t), cons)
        p1.solve(solver=cp.ECOS)
        y2 = cp.Variable(e)
        f2 = m.G_KR @ g.w_E + m.E_s @ y2
        cons2 = [cp.norm(f2[3 * i : 3 * i + 2]) <= g.mu * f2[3 * i + 2] for i in range(g.c // 3)]
        cons2 += [f2[2::3] >= g.f_min]
        if np.isfinite(g.f_max):
            cons2 += [cp.norm(f2[3 * i : 3 * i + 3]) <= g.f_max for i in range(g.c // 3)]
        p2 = cp.Problem(cp.Minimize(cp.norm(f2)), cons2)
        p2.solve(solver=cp.ECOS)
        out.append((t.value, p2.status, p2.value))
    return out


_COLD = """
import time, itertools, sys
sys.path.insert(0, {bench!r})
t = time.perf_counter()
from bench_sweep import batched, GRASP
subsets = [c for k in range(1, 16) for c in itertools.combinations(range(15), k)][:64]
batched(GRASP, subsets)
print(time.perf_counter() - t)
"""


def cold_compile_time() -> float:
    """First call in a fresh process (imports + the first batched call on 64 subsets), s.

    The interior-point method is C compiled at install time, so this is import and first-call
    cost only (it was numba's compilation, 8-12 s, before)."""
    import subprocess
    import sys

    code = _COLD.format(bench=str(Path(__file__).parent))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def offsets_grid(repeat: int = 3) -> None:
    """The 441-offset sweep against a plain loop over optimize_forces (best of ``repeat``)."""
    import tempfile

    from synergrasp.forces.optimize import optimize_forces
    from synergrasp.sweep import load_sweep, read_results, run_sweep
    from synergrasp.sweep import models as sweep_models_mod

    sw = load_sweep(GRASP.parents[1] / "sweep_offsets_grid.toml")
    keys = np.array([(i, 0, 0) for i in range(len(sw.offsets))])
    t_sweep, t_loop, t_build, t_warm, t_loop_warm = [], [], [], [], []
    for _ in range(repeat):
        sweep_models_mod._CACHE.clear()
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            run_sweep(sw, Path(tmp) / "out", progress=False)
            t_sweep.append(time.perf_counter() - t)
            df = read_results(Path(tmp) / "out")
        with tempfile.TemporaryDirectory() as tmp:  # the models are cached now
            t = time.perf_counter()
            run_sweep(sw, Path(tmp) / "out", progress=False)
            t_warm.append(time.perf_counter() - t)
        sweep_models_mod._CACHE.clear()
        t = time.perf_counter()
        sweep_models_mod.sweep_models(sw, keys)
        t_build.append(time.perf_counter() - t)
        grasps = [sweep_models_mod.sweep_grasp(sw, i, 0, 0) for i in range(len(sw.offsets))]
        t = time.perf_counter()
        ref = [optimize_forces(g, "f2") for g in grasps]
        t_loop.append(time.perf_counter() - t)
        t = time.perf_counter()  # again on the same grasps: their G, J, K are cached
        ref = [optimize_forces(g, "f2") for g in grasps]
        t_loop_warm.append(time.perf_counter() - t)
    ts, tl, tb, tw, tlw = map(min, (t_sweep, t_loop, t_build, t_warm, t_loop_warm))
    bad = sum(r.status.value != s_ for r, s_ in zip(ref, df["gfo"], strict=True))
    dev = max(abs(r.value - v) / r.value for r, v in zip(ref, df["value"], strict=True) if r.value)
    N = len(ref)
    print(f"\n{N} object-centre offsets of {GRASP.name} (21 x 21 grid, all synergies)")
    print(f"{'path':<46} {'time (s)':>9} {'per problem':>12} {'loop / this':>12}")
    print("(loop / this: the first row's time over this row's; 'built' rows against each other)")
    rows = [
        ("plain loop over optimize_forces (f2)", tl),
        ("sweep runner (closure + f2, Parquet)", ts),
        ("the models alone (sweep_models)", tb),
        ("sweep runner, models already built", tw),
        ("plain loop, grasps' G, J, K already built", tlw),
    ]
    for name, tt in rows:
        base = tlw if "already built" in name else tl
        print(f"{name:<46} {tt:9.2f} {tt / N * 1e6:9.0f} us {base / tt:11.1f}x")
    print(
        f"agreement with the loop: {bad} status differences, largest relative difference of "
        f"the optima {dev:.1e}; solved by the batch: {np.mean(df['gfo_solver'] == 'batched'):.0%}"
        f" (GFO), {np.mean(df['closure_solver'] == 'batched'):.0%} (closure); best of {repeat}"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clarabel-sample", type=int, default=3000)
    ap.add_argument("--cvxpy-sample", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grid-only", action="store_true", help="only the 441-offset grid part")
    args = ap.parse_args()
    if args.grid_only:
        batched(GRASP, [(0,)])  # load the compiled method first
        offsets_grid()
        return
    n = 15
    subsets = [c for k in range(1, n + 1) for c in itertools.combinations(range(n), k)]
    N = len(subsets)
    rng = np.random.default_rng(args.seed)

    t = time.perf_counter()
    batched(GRASP, subsets[:64])
    t_first = time.perf_counter() - t
    runs, former = [], []
    for _ in range(3):  # alternating with the former path (the same-run baseline)
        t = time.perf_counter()
        cl, res = batched(GRASP, subsets)
        runs.append(time.perf_counter() - t)
        t = time.perf_counter()
        cl0, res0 = former_path(GRASP, subsets)
        former.append(time.perf_counter() - t)
    t_batch, t_former = min(runs), min(former)
    same0 = np.array_equal(cl.status, cl0.status) and np.array_equal(res.status, res0.status)
    cpu = cpu_one_thread(subsets)
    part = parts(GRASP, subsets)
    # the same through the sweep runner: sweep file -> Parquet chunk files
    import tempfile

    from synergrasp.sweep import load_sweep, run_sweep

    sweep_file = GRASP.parents[1] / "sweep_power_all_subsets.toml"
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run_sweep(load_sweep(sweep_file), Path(tmp) / "out", progress=False)
        t_sweep = time.perf_counter() - t

    def sample(k):
        if k <= 0 or k >= N:
            return np.arange(N)
        return np.sort(rng.choice(N, k, replace=False))

    idx_c = sample(args.clarabel_sample)
    t = time.perf_counter()
    ref = clarabel_loop(GRASP, [subsets[i] for i in idx_c])
    t_clar = (time.perf_counter() - t) * N / idx_c.size
    idx_x = sample(args.cvxpy_sample)
    t = time.perf_counter()
    cvxpy_loop(GRASP, [subsets[i] for i in idx_x])
    t_cvx = (time.perf_counter() - t) * N / idx_x.size

    bad_status = bad_value = 0
    diffs = []
    for i, (fc, opt) in zip(idx_c, ref, strict=True):
        if fc.status.value != cl.status[i] or opt.status.value != res.status[i]:
            bad_status += 1
            diffs.append(
                f"  subset {','.join(str(j + 1) for j in subsets[i])}: Clarabel path "
                f"{fc.status.value} ({fc.solver_status}) / {opt.status.value}; batched "
                f"{cl.status[i]} (margin {cl.margin[i]:.4g}, certified lower bound "
                f"{cl.t_lo[i]:.4g}) / {res.status[i]}"
            )
        elif opt.value is not None and abs(opt.value - res.value[i]) > 1e-6 * opt.value:
            bad_value += 1
    n_fb = int(np.sum(cl.solver == "clarabel") + np.sum(res.solver == "clarabel"))

    def note(idx):
        return "all" if idx.size == N else f"sample of {idx.size}, extrapolated"

    print(f"load average (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"all {N} synergy subsets of {GRASP.name} (reconstructed grasp): force closure + ||f||_2")
    print(
        f"TARGET (issue 13: <= 1 s warm): batched path {t_batch:.3f} s; the former path "
        f"(SVD bases, own programs, margin refinement 1) {t_former:.3f} s, same run: "
        f"{t_former / t_batch:.2f}x; statuses identical to it: {same0}"
    )
    print(
        f"CPU time, compiled method on one thread: {cpu['new']:.3f} s; former path "
        f"{cpu['former']:.3f} s; ratio {cpu['former'] / cpu['new']:.2f}x"
    )
    print(
        f"{'part (best of 3, alternating)':<34} {'time (s)':>10} {'baseline':<22} {'time (s)':>9} ratio"
    )
    for name, base in (("bases", "bases, SVDs only"), ("closure", "closure, refine 1")):
        print(
            f"{name:<34} {part[name]:10.3f} {base:<22} {part[base]:9.3f} "
            f"{part[base] / part[name]:.2f}x"
        )
    print(f"{'gfo':<34} {part['gfo']:10.3f}")
    print(f"{'path':<34} {'time (s)':>10} {'per subset':>12} {'vs batched':>11}  how timed")
    rows = [
        ("batched (C IPM + fallback)", t_batch, "all, best of 3"),
        ("  same via sweep runner + Parquet", t_sweep, "all, once"),
        ("reused-Clarabel loop", t_clar, note(idx_c)),
        ("CVXPY loop (ECOS)", t_cvx, note(idx_x)),
    ]
    for name, tt, how in rows:
        print(f"{name:<34} {tt:10.2f} {tt / N * 1e6:9.0f} us {tt / t_batch:10.1f}x  {how}")
    print(f"batched first call in this process (64 subsets): {t_first:.2f} s")
    print(
        f"batched first call in a fresh process (imports + first call, 64 subsets; nothing "
        f"compiled at run time): {cold_compile_time():.2f} s"
    )
    print(
        f"batched: {n_fb} of {2 * N} programs fell back to Clarabel; "
        f"force-closure {np.mean(cl.status == 'force_closure'):.1%}"
    )
    print(
        f"agreement with the Clarabel path on its {idx_c.size} subsets: {bad_status} status "
        f"differences, {bad_value} optima differing by more than 1e-6 relative"
    )
    print("\n".join(diffs))
    offsets_grid()


if __name__ == "__main__":
    main()
