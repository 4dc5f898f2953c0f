"""The compiled interior-point method (C, ``synergrasp.forces.batch._ipm``), in one run.

1. Fixed cost of one call (B = 1 and B = 0, best of many): the CPython-API binding the package
   uses (``_ipm.solve_batch``, ``METH_FASTCALL`` and the buffer protocol) beside a ctypes call of
   the same C function (``sg_ipm_solve_batch``, ``argtypes`` declared, ``ndarray.ctypes.data``
   pointers), and ``solve_cone_batch`` end to end (its checks and output arrays) beside the bare
   binding: what a single solve routed through the batched method pays on top of solving.
2. The programs of all 32,767 synergy subsets of the power grasp (closure + ||f||_2, recorded
   from ``benchmarks/bench_sweep.py``'s ``batched``): the method on one thread beside all
   threads (wall time, best of ``--repeat``), iterations per instance, and on one thread the
   CPU time per iteration and the method's share of the whole batched path's CPU time (CPU
   time: robust to the load of a shared machine).
3. The synergy subsets of the six-contact power grasp (``examples/grasps/power_six_contacts.toml``)
   that are force-closure at mu = 0.5 and 0.9 — the instances a sweep hands to the compiled method
   (the others are decided by the closure certificates) — the GFO programs (34) of each cost (the
   grasp file's f_min = 1 N, f_max = 30 N), stacked by e_s as the batched path builds them, solved
   by ``solve_cone_batch`` with ``refine=1`` (the default: one refinement step per Newton solve)
   and ``refine=0`` (the method before the eta2 / mu = 0.9 fix; with it the scaling's safety net
   reports NOT_INTERIOR where the former compiled code divided by zero). Printed per case: wall
   time of each (best of ``--repeat``), their ratio, and how many instances end in each status
   (every status but ``converged`` goes to the Clarabel path in a sweep).

4. The per-program figures of issue 13's two targets: the recorded margin programs (closure)
   and GFO programs of section 2, and the power grasp's single ||f||_2 program (cost f2, the
   grasp file's f_max = 30 N, 10 object positions; built as the fast path builds it and solved
   as it calls the method: a batch of one on the calling thread, tolerance 1e-8, no
   refinement, 30 iterations at most). Per program: µs and iterations of the method (one
   thread, CPU time for the batches, median wall time of a call for the single program)
   beside Clarabel's own ``solve()`` on the same programs (solver built outside the timing; a
   seeded sample of the batches) and the ratio; with ``--baseline SO`` also beside another
   build of the extension (e.g. the main branch's ``_ipm*.so``) on the same programs, with
   the statuses and optima compared.

Run: ``python benchmarks/bench_ipm.py`` (with the package installed, so that the method is built)
[--baseline PATH_TO_OTHER_BUILD.so] [--sample N]
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import importlib.util
import itertools
import statistics
import sys
import time
import timeit
from pathlib import Path

import clarabel
import numpy as np
import scipy.sparse as sp

from synergrasp.forces.batch import certificates, ipm, solve
from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import STATUS_NAMES, solve_cone_batch
from synergrasp.forces.batch.programs import gfo_stack
from synergrasp.forces.batch.solve import batched_force_closure
from synergrasp.forces.cones import contact_cones
from synergrasp.io.grasp_file import load_grasp

GRASP = Path(__file__).parents[1] / "examples" / "grasps" / "power_six_contacts.toml"


def programs(g, model, E, subsets, cost, mu):
    """The stacked GFO programs, one per e_s group (what batched_gfo solves)."""
    cones = contact_cones(g.contact_types, mu, g.mu_t)
    # grouped by e_s and the rows of W (eta2: one per engaged synergy), as batched_gfo does
    rows = [len(subsets[i]) if cost == "eta2" else 0 for i in range(len(E))]
    key = np.array([(Eb.shape[1], r) for Eb, r in zip(E, rows, strict=True)])
    out = []
    for k in np.unique(key, axis=0):
        idx = np.nonzero(np.all(key == k, axis=1))[0]
        Es = np.stack([E[i] for i in idx])
        f0 = np.zeros((idx.size, cones.c))
        if cost == "finf":
            WE = Wf0 = None
        else:
            Ws = []
            for i in idx:
                W = {"f2": np.eye(cones.c), "tau2": model.J.T}.get(cost)
                W = g.S_full[:, list(subsets[i])].T @ model.J.T if W is None else W
                Ws.append(W / np.linalg.norm(W, 2))
            WE = np.stack([W @ Eb for W, Eb in zip(Ws, Es, strict=True)])
            Wf0 = np.zeros(WE.shape[:2])
        out.append(gfo_stack(cones, Es, f0, g.f_min, g.f_max, WE, Wf0))
    return out


def run(progs, refine):
    counts = collections.Counter()
    for p in progs:
        _, _, _, st, _ = solve_cone_batch(p.G, p.h, p.c, p.l, p.q, refine=refine)
        counts.update(STATUS_NAMES[int(s)] for s in st)
    return counts


def call_overhead():
    """Section 1: fixed cost per call of each binding, us."""
    lib = ctypes.CDLL(ipm._ipm.__file__)  # pyright: ignore[reportOptionalMemberAccess]
    f = lib.sg_ipm_solve_batch
    P, I, D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    f.argtypes = [P, P, P, ctypes.c_int64, I, I, I, P, I, D, D, I, I, P, P, P, P, P, I]
    f.restype = None
    # min x1 + x2 + x3 s.t. x <= 1 (17 iterations)
    c, q = np.ones(3), np.zeros(0, np.int64)
    print("fixed cost per call (best of 5 x 20,000):")
    for B in (0, 1):
        G, h = np.tile(np.eye(3), (B, 1, 1)), np.ones((B, 3))
        x, s, z = np.zeros((B, 3)), np.zeros((B, 3)), np.zeros((B, 3))
        st, it = np.zeros(B, np.int8), np.zeros(B, np.int32)
        args = (G, h, c, q, x, s, z, st, it)

        def capi(args=args, B=B):
            ipm._ipm.solve_batch(*args, B, 3, 3, 3, 1e-9, 1e-9, 60, 1, 1)  # pyright: ignore[reportOptionalMemberAccess]

        def cty(G=G, h=h, x=x, s=s, z=z, st=st, it=it, B=B):
            f(G.ctypes.data, h.ctypes.data, c.ctypes.data, B, 3, 3, 3, q.ctypes.data, 0,
              1e-9, 1e-9, 60, 1, x.ctypes.data, s.ctypes.data, z.ctypes.data, st.ctypes.data,
              it.ctypes.data, 1)  # fmt: skip

        def full(G=G, h=h):
            solve_cone_batch(G, h, c, 3, q)

        t = {}
        for name, fn in (("capi", capi), ("ctypes", cty), ("full", full)):
            fn()
            t[name] = min(timeit.repeat(fn, number=20000, repeat=5)) / 20000 * 1e6
        print(f"  B = {B}: CPython API {t['capi']:6.2f} us   ctypes {t['ctypes']:6.2f} us   "
              f"ratio {t['ctypes'] / t['capi']:5.1f}x")  # fmt: skip
        if B:
            print(f"  B = 1: solve_cone_batch end to end {t['full']:6.2f} us   bare CPython-API "
                  f"call {t['capi']:6.2f} us   wrapper {t['full'] - t['capi']:5.2f} us")  # fmt: skip


def all_subsets(repeat):
    """Section 2: the 32,767-subset programs on one thread and on all."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_sweep import batched

    progs = []

    def record(G, h, c, l, q, *a, **k):
        progs.append((G, h, c, l, q))
        return solve_cone_batch(G, h, c, l, q, *a, **k)

    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)]
    solve.solve_cone_batch = certificates.solve_cone_batch = record
    try:
        batched(GRASP, subsets)
    finally:
        solve.solve_cone_batch = certificates.solve_cone_batch = solve_cone_batch
    n = ipm.get_num_threads()
    wall, cpu = {}, {}
    for threads in (1, n):
        ipm.set_num_threads(threads)
        wall[threads] = cpu[threads] = np.inf
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            its = sum(int(solve_cone_batch(*p)[4].sum()) for p in progs)
            wall[threads] = min(wall[threads], time.perf_counter() - t0)
            cpu[threads] = min(cpu[threads], time.process_time() - c0)
    # the share, in CPU time on one thread (robust to the machine's load)
    ipm.set_num_threads(1)
    path = np.inf
    for _ in range(repeat):
        c0 = time.process_time()
        batched(GRASP, subsets)
        path = min(path, time.process_time() - c0)
    ipm.set_num_threads(n)
    B = sum(p[0].shape[0] for p in progs)
    print(f"all {len(subsets)} subsets (closure + f2): {len(progs)} calls, {B} programs, "
          f"{its / B:.1f} iterations per program (best of {repeat})")  # fmt: skip
    print(f"  wall: 1 thread {wall[1]:6.3f} s   {n} threads {wall[n]:6.3f} s   "
          f"ratio {wall[1] / wall[n]:5.2f}x")  # fmt: skip
    print(f"  CPU, 1 thread: the method {cpu[1]:6.3f} s ({cpu[1] / its * 1e6:4.2f} us per "
          f"iteration)   the whole batched path {path:6.3f} s   method's share "
          f"{cpu[1] / path:5.1%}")  # fmt: skip
    return progs


def _load_build(path):
    """Another build of the extension (``--baseline``), loaded from its file."""
    spec = importlib.util.spec_from_file_location("synergrasp.forces.batch._ipm", path)
    mod = importlib.util.module_from_spec(spec)  # pyright: ignore[reportArgumentType]
    spec.loader.exec_module(mod)  # pyright: ignore[reportOptionalMemberAccess]
    return mod


def _call(mod, G, h, c, l, q, tol=1e-9, max_iter=60, refine=1):
    """One call of a build's ``solve_batch`` on the calling thread: x, status, iterations."""
    B, m, nx = G.shape
    x, s, z = np.zeros((B, nx)), np.zeros((B, m)), np.zeros((B, m))
    st, it = np.zeros(B, np.int8), np.zeros(B, np.int32)
    q = np.ascontiguousarray(q, dtype=np.int64)
    mod.solve_batch(G, h, c, q, x, s, z, st, it, B, m, nx, l, tol, tol, max_iter, refine, 1)
    return x, st, it


def _clarabel_solvers(G, h, c, l, q):
    st = clarabel.DefaultSettings()
    st.verbose = False
    cones = [clarabel.NonnegativeConeT(int(l))] + [clarabel.SecondOrderConeT(int(k)) for k in q]
    n = G.shape[-1]
    P = sp.csc_matrix((n, n))
    return [
        clarabel.DefaultSolver(P, c, sp.csc_matrix(Gb), hb, cones, st)
        for Gb, hb in zip(G, h, strict=True)
    ]


def _single_programs():
    """The power grasp's ||f||_2 program at 10 object positions, as the fast path builds it."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_solvers import problems

    from synergrasp.forces.batch.single import _assemble, single_plan
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.problem import ForceProblem

    out = []
    for g, m in problems("power_six_contacts", 10, f_max=30.0):
        p = ForceProblem.from_arrays(
            m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, np.zeros(m.c), g.f_min, g.f_max
        )
        plan = single_plan(Cost.F2, p.cones, p.e, p.has_f_max, ())
        G, h, q, *_ = _assemble(plan, p, None)
        out.append((G[None], h[None], plan.cvec, plan.l, q))
    return out


def per_program(progs, repeat, sample, baseline):
    """Section 4: µs and iterations per program, the method beside Clarabel (and --baseline)."""
    from synergrasp.forces.batch.single import MAX_ITER, REFINE, TOL

    builds = {"this build": ipm._ipm}
    if baseline:
        builds["baseline build"] = _load_build(baseline)
    rng = np.random.default_rng(0)
    kinds = {
        "margin programs (closure)": [p for p in progs if p[3] == 0],
        "GFO programs (f2, f_max certificates)": [p for p in progs if p[3] != 0],
    }
    print(f"per program (the method on one thread; Clarabel's solve() on a sample of {sample})")
    print(f"{'programs':<40} {'build':<15} {'us':>8} {'iters':>6} {'Clarabel us':>12} "
          f"{'iters':>6} {'ratio':>6}")  # fmt: skip
    for name, group in kinds.items():
        group = [tuple(np.ascontiguousarray(a, dtype=float) for a in p[:3]) + p[3:5] for p in group]
        B = sum(p[0].shape[0] for p in group)
        # Clarabel on a seeded sample of the same programs
        flat = [(p, b) for p in group for b in range(p[0].shape[0])]
        pick = rng.choice(len(flat), min(sample, len(flat)), replace=False)
        t_cl, it_cl = 0.0, 0
        for i in pick:
            (G, h, c, l, q), b = flat[i]
            (solver,) = _clarabel_solvers(G[b : b + 1], h[b : b + 1], c, l, q)
            t0 = time.process_time()
            sol = solver.solve()
            t_cl += time.process_time() - t0
            it_cl += sol.iterations
        us_cl = t_cl / len(pick) * 1e6
        res = {}
        for bname, mod in builds.items():
            best = np.inf
            for _ in range(repeat):
                c0 = time.process_time()
                res[bname] = [_call(mod, *p) for p in group]
                best = min(best, time.process_time() - c0)
            its = sum(int(r[2].sum()) for r in res[bname])
            us = best / B * 1e6
            print(f"{name:<40} {bname:<15} {us:8.2f} {its / B:6.2f} {us_cl:12.2f} "
                  f"{it_cl / len(pick):6.2f} {us_cl / us:5.1f}x")  # fmt: skip
        if baseline:
            _compare(group, res["this build"], res["baseline build"])
    single = _single_programs()
    t_cl, it_cl = [], []
    for G, h, c, l, q in single:
        (solver,) = _clarabel_solvers(G, h, c, l, q)
        for _ in range(5 * repeat):
            t0 = time.perf_counter()
            sol = solver.solve()
            t_cl.append(time.perf_counter() - t0)
        it_cl.append(sol.iterations)
    us_cl = statistics.median(t_cl) * 1e6
    m, nx = single[0][0].shape[1:]
    res = {}
    for bname, mod in builds.items():
        times = []
        for _ in range(20 * repeat):
            for p in single:
                t0 = time.perf_counter()
                _call(mod, *p, tol=TOL, max_iter=MAX_ITER, refine=REFINE)
                times.append(time.perf_counter() - t0)
        res[bname] = [_call(mod, *p, tol=TOL, max_iter=MAX_ITER, refine=REFINE) for p in single]
        us = statistics.median(times) * 1e6
        its = np.mean([int(r[2][0]) for r in res[bname]])
        print(f"{'power grasp single f2 (' + str(m) + ' x ' + str(nx) + ', B = 1)':<40} "
              f"{bname:<15} {us:8.2f} {its:6.2f} {us_cl:12.2f} {np.mean(it_cl):6.2f} "
              f"{us_cl / us:5.1f}x   <- target of the call: 30-40 us")  # fmt: skip
    if baseline:
        _compare(single, res["this build"], res["baseline build"])


def _compare(group, new, old):
    """Statuses and optima of two builds on the same programs (both converged: optima)."""
    n_diff, worst, conv = 0, 0.0, [0, 0]
    for p, (x1, s1, _), (x0, s0, _) in zip(group, new, old, strict=True):
        c = p[2]
        n_diff += int(np.sum(s1 != s0))
        conv[0] += int(np.sum(s0 == ipm.CONVERGED))
        conv[1] += int(np.sum(s1 == ipm.CONVERGED))
        ok = (s1 == ipm.CONVERGED) & (s0 == ipm.CONVERGED)
        if ok.any():
            o1, o0 = x1[ok] @ c, x0[ok] @ c
            worst = max(worst, float(np.max(np.abs(o1 - o0) / np.maximum(1.0, np.abs(o0)))))
    print(f"  this build vs baseline: converged {conv[1]} vs {conv[0]}, {n_diff} statuses "
          f"differ, optima (both converged) within {worst:.1e} relative")  # fmt: skip


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--sample", type=int, default=300, help="programs per kind for Clarabel")
    ap.add_argument("--baseline", help="another build of the extension (a _ipm*.so file)")
    args = ap.parse_args()
    if not ipm.available():
        raise SystemExit(ipm.MISSING_MESSAGE)
    call_overhead()
    progs = all_subsets(args.repeat)
    per_program(progs, args.repeat, args.sample, args.baseline)
    g = load_grasp(GRASP)
    model = shared_model(g.G, g.J, g.K)
    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)]
    E_all, _ = subset_bases(model, g.S_full, subsets)
    fc = {}
    for mu in (0.5, 0.9):
        cl = batched_force_closure(E_all, g.contact_types, mu, g.mu_t, model.rank_G)
        fc[mu] = [i for i in range(len(subsets)) if cl.status[i] == "force_closure"]
        print(f"mu = {mu}: {len(fc[mu])} force-closure subsets of {len(subsets)}")
    warm = programs(g, model, [E_all[i] for i in fc[0.5][:50]], subsets, "f2", 0.5)
    run(warm, 1), run(warm, 0)  # warm up
    print(f"best of {args.repeat}")
    print(f"{'cost':>5} {'mu':>4} {'refine=1 s':>10} {'refine=0 s':>10} {'ratio':>6}  statuses")
    for cost, mu in itertools.product(("f2", "finf", "tau2", "eta2"), (0.5, 0.9)):
        E = [E_all[i] for i in fc[mu]]
        progs = programs(g, model, E, [subsets[i] for i in fc[mu]], cost, mu)
        t, counts = {}, {}
        for refine in (1, 0):
            best = np.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                counts[refine] = run(progs, refine)
                best = min(best, time.perf_counter() - t0)
            t[refine] = best
        print(
            f"{cost:>5} {mu:4.1f} {t[1]:10.2f} {t[0]:10.2f} {t[1] / t[0]:6.2f}  "
            f"refine=1 {dict(counts[1])}  refine=0 {dict(counts[0])}"
        )


if __name__ == "__main__":
    main()
