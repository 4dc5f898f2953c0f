"""Solver timings: the reused-Clarabel GFO path against CVXPY, and Newton on V against
Nelder–Mead.

    PYTHONPATH=src python benchmarks/bench_solvers.py [--repeat N] [--positions K]
    PYTHONPATH=src python benchmarks/bench_solvers.py --agreement   # fast vs Clarabel, 32,767

For the example precision grasp (c = 9, e_s = 3) and the six-contact power grasp (c = 18,
e_s = 12) — both reconstructions, not the paper's grasps — the script builds K problems of the
same pattern (the object centre moved by up to 2 mm; contacts by the nearest rule, so G, J, K and
E_s change) and times, per solve (median over all solves):

  (f) ``optimize_forces_arrays(..., method="fast")``: the compiled interior-point method on a
      batch of one, accepted by the batch's certificates, Clarabel behind (everything a caller
      pays, a fresh problem built and validated per solve), the same on problems built once
      (``solve_gfo``: (p), the validation less), and the bare call of the compiled routine;
  (a) ``optimize_forces_arrays``: the array-level entry point with the reused Clarabel solver
      (problem data built and updated in place; everything a caller pays), and the bare
      ``DefaultSolver.solve`` of that solver;
  (b) CVXPY building the same problem each time and solving it with Clarabel;
  (c) CVXPY with Parameters (E_s, f0) built once, values set and re-solved with Clarabel.

Then the barrier V: the phase-1 start, one Newton minimisation, and Nelder–Mead with
``fminsearch``'s default budget from the same start and from a start half-way between the
phase-1 point and the ||f||_2 optimum, with the gap in V. Times are wall-clock medians on
this machine, measured in the same run; the ratios are what to compare.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
import warnings

import numpy as np

from synergrasp.forces.barrier import (
    barrier_function,
    nelder_mead_minimize,
    newton_minimize,
    strictly_feasible_start,
)
from synergrasp.forces.closure import force_closure_arrays
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model.contacts import ContactType


def _median_us(fn, items, repeat):
    times = []
    for _ in range(repeat):
        for it in items:
            t = time.perf_counter()
            fn(it)
            times.append(time.perf_counter() - t)
    return 1e6 * statistics.median(times)


def problems(name, k_positions, **overrides):
    g = dataclasses.replace(load_grasp(builtin_grasp_path(name)), **overrides)
    rng = np.random.default_rng(0)
    out = []
    for i in range(k_positions):
        d = np.zeros(3) if i == 0 else rng.uniform(-0.002, 0.002, 3)
        gi = dataclasses.replace(g, p_PE=g.p_PE + d)
        m = gi.internal_forces()
        out.append((gi, m))
    return out


def cvxpy_problem(types, mu, mu_t, c, e, f_min, f_max, E=None, f0=None):
    """(problem, y, parameters) of min ||f0 + E y||_2 under (32)-(33), f_n >= f_min, f_max;
    with E, f0 None they are Parameters."""
    import cvxpy as cp

    params = {}
    if E is None:
        E = params["E"] = cp.Parameter((c, e))
        f0 = params["f0"] = cp.Parameter(c)
    y = cp.Variable(e)
    f = f0 + E @ y
    cons, o = [], 0
    for t in types:
        if t is ContactType.FRICTIONLESS:
            cons.append(f[o] >= f_min)
            force = f[o : o + 1]
        elif t is ContactType.HARD_FINGER:
            cons += [cp.SOC(mu * f[o + 2], f[o : o + 2]), f[o + 2] >= f_min]
            force = f[o : o + 3]
        else:
            v = cp.hstack([f[o] / mu, f[o + 1] / mu, f[o + 3] / mu_t])
            cons += [cp.SOC(f[o + 2], v), f[o + 2] >= f_min]
            force = f[o : o + 3]
        if math.isfinite(f_max):
            cons.append(cp.SOC(cp.Constant(f_max), force))
        o += t.size
    return cp.Problem(cp.Minimize(cp.norm(f, 2)), cons), y, params


def bench_gfo(name, k_positions, repeat, f_max):
    import cvxpy as cp

    items = problems(name, k_positions, f_max=f_max)
    g0, m0 = items[0]
    types, mu, mu_t, c, e = g0.contact_types, g0.mu, g0.mu_t, m0.c, m0.e_s
    cache = SolverCache()
    args = [(m.E_s, np.zeros(c), m.rank_G) for _, m in items]

    def ours(a):
        return optimize_forces_arrays(
            a[0], types, mu, mu_t, a[2], "f2", a[1], g0.f_min, f_max, cache=cache
        )

    def fast(a):
        return optimize_forces_arrays(
            a[0], types, mu, mu_t, a[2], "f2", a[1], g0.f_min, f_max, cache=cache, method="fast"
        )

    from synergrasp.forces.optimize import solve_gfo
    from synergrasp.forces.problem import ForceProblem

    # (p): the problem built and validated once, passed down unchanged (nothing is cached on it:
    # the fast path keeps per-pattern data only, so (f), which builds a fresh problem per solve,
    # is the honest figure and (p) differs from it by the validation alone)
    prebuilt = [
        ForceProblem.from_arrays(a[0], types, mu, mu_t, a[2], a[1], g0.f_min, f_max) for a in args
    ]

    def fast_prebuilt(p):
        return solve_gfo(p, "f2", cache, "fast")

    values = [ours(a).value for a in args]
    fast_res = [fast(a) for a in args]
    assert [r.value for r in fast_res] == [fast_prebuilt(p).value for p in prebuilt]
    n_fast = sum(r.method == "fast" for r in fast_res)
    dev_f = max(abs(r.value - v) / v for r, v in zip(fast_res, values, strict=True))
    t_f = _median_us(fast, args, repeat)
    t_p = _median_us(fast_prebuilt, prebuilt, repeat)
    t_a = _median_us(ours, args, repeat)
    t_ipm = _median_us(lambda a: _bare_ipm(a, types, mu, mu_t, g0.f_min, f_max), args, repeat)
    solver = next(iter(cache._solvers.values()))._solver
    t_raw = _median_us(lambda _: solver.solve(), args[:1], repeat * len(args))
    iters = solver.solve().iterations

    def rebuilt(a):
        prob, _, _ = cvxpy_problem(types, mu, mu_t, c, e, g0.f_min, f_max, a[0], a[1])
        prob.solve(solver=cp.CLARABEL)
        return prob.value

    prob, _y, par = cvxpy_problem(types, mu, mu_t, c, e, g0.f_min, f_max)

    def parametric(a):
        par["E"].value = a[0]
        par["f0"].value = a[1]
        prob.solve(solver=cp.CLARABEL)
        return prob.value

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref_b = [rebuilt(a) for a in args]
        ref_c = [parametric(a) for a in args]
        t_b = _median_us(rebuilt, args, max(1, repeat // 5))
        t_c = _median_us(parametric, args, max(1, repeat // 2))
    dev = max(
        max(abs(v - r) / r for v, r in zip(values, ref, strict=True)) for ref in (ref_b, ref_c)
    )
    return dict(
        name=name, c=c, e=e, f_max=f_max, iters=iters, a=t_a, raw=t_raw, b=t_b, c_=t_c, dev=dev,
        f=t_f, p=t_p, ipm=t_ipm, dev_f=dev_f, n_fast=n_fast, n=len(args),
        m=_PROGRAMS[id(args[0][0])][2],
    )  # fmt: skip


def _bare_ipm(a, types, mu, mu_t, f_min, f_max):
    """The program the fast path solves first for ``a`` (without the ``f_max`` cones where
    ``single.RELAX_F_MAX`` applies), built once per call site, solved by the compiled routine
    the fast path calls for it (the bare call)."""
    from synergrasp.forces.batch import single
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.problem import ForceProblem

    key = id(a[0])
    if key not in _PROGRAMS:
        p = ForceProblem.from_arrays(a[0], types, mu, mu_t, a[2], a[1], f_min, f_max)
        relax = single.RELAX_F_MAX and p.has_f_max
        plan = single.single_plan(Cost.F2, p.cones, p.e, p.has_f_max and not relax, ())
        G, h, q, *_ = single._assemble(plan, p, None)
        if single.STRUCTURED_ROWS and plan.rows is not None:
            E = np.ascontiguousarray(p.E_s)
            _PROGRAMS[key] = (single._solve_rows, (plan, E, h, q), G.shape[0])
        else:
            _PROGRAMS[key] = (single._solve_alone, (G, h, plan.cvec, plan.l, q), G.shape[0])
    fn, args, _ = _PROGRAMS[key]
    return fn(*args)  # the compiled routine on the calling thread, as (f)


_PROGRAMS: dict = {}


def bench_closure(name, k_positions, repeat):
    """Median microseconds of one margin program (force closure) with the reused solver."""
    items = problems(name, k_positions)
    g0, m0 = items[0]
    cache = SolverCache()
    args = [(m.E_s, m.rank_G) for _, m in items]

    def ours(a):
        return force_closure_arrays(a[0], g0.contact_types, g0.mu, g0.mu_t, a[1], cache)

    res = [ours(a) for a in args]
    return dict(
        name=name,
        e=m0.e_s,
        t=_median_us(ours, args, repeat),
        statuses=sorted({f"{r.status.value}/{r.solver_status}" for r in res}),
    )


def bench_barrier(name, k_positions, repeat, **overrides):
    items = problems(name, k_positions, **overrides)
    _g0, m0 = items[0]
    Bs = []
    for g, m in items:
        B = barrier_function(m.E_s, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, 1e-6)
        y0, s, _ = strictly_feasible_start(B)
        if y0 is not None and s > 0:
            Bs.append((B, y0, g, m))
    cache = SolverCache()
    t_p1 = _median_us(lambda it: strictly_feasible_start(it[0], cache), Bs, repeat)
    t_newton = _median_us(lambda it: newton_minimize(it[0], it[1]), Bs, repeat)
    newton = [newton_minimize(B, y0) for B, y0, _, _ in Bs]
    nm_reps = max(1, repeat // 20)
    t_nm = _median_us(lambda it: nelder_mead_minimize(it[0], it[1]), Bs, nm_reps)
    nm = [nelder_mead_minimize(B, y0) for B, y0, _, _ in Bs]
    mid = []
    for B, y0, g, m in Bs:
        y_f2 = optimize_forces_arrays(
            m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", None, g.f_min, g.f_max
        ).y
        mid.append((B, 0.5 * (y0 + y_f2)))
    nm_mid = [nelder_mead_minimize(B, y) for B, y in mid]
    newton_mid = [newton_minimize(B, y) for B, y in mid]
    gap = lambda a, b: max((x.value - y.value) / y.value for x, y in zip(a, b, strict=True))  # noqa: E731
    return dict(
        name=name,
        e=m0.e_s,
        n=len(Bs),
        p1=t_p1,
        newton=t_newton,
        nm=t_nm,
        newton_iters=statistics.median(r.iterations for r in newton),
        nm_evals=statistics.median(r.evaluations for r in nm),
        nm_conv=sum(r.converged for r in nm),
        gap=gap(nm, newton),
        nm_mid_conv=sum(r.converged for r in nm_mid),
        gap_mid=gap(nm_mid, newton),
        newton_mid_dev=gap(newton_mid, newton),
    )


def agreement_all_subsets() -> None:
    """The fast path against the reused-Clarabel path on all 32,767 synergy subsets of the
    power grasp (||f||_2, the grasp's f_min, f_max and w_E): statuses and optima; where the
    statuses differ, a fresh Clarabel solver is the referee."""
    import itertools

    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    subsets = [c for k in range(1, 16) for c in itertools.combinations(range(15), k)]
    cache = SolverCache()
    n_fast = n_diff = 0
    dev = 0.0
    notes = []
    for sub in subsets:
        m = g.internal_forces(S=g.S_full[:, list(sub)])
        a = (m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, "f2", m.G_KR @ g.w_E)
        a += (g.f_min, g.f_max)
        ref = optimize_forces_arrays(*a, cache=cache)
        fast = optimize_forces_arrays(*a, cache=cache, method="fast")
        n_fast += fast.method == "fast"
        if fast.status is not ref.status:
            n_diff += 1
            fresh = optimize_forces_arrays(*a, cache=SolverCache())
            notes.append(
                f"  subset {','.join(str(i + 1) for i in sub)}: reused Clarabel "
                f"{ref.status.value} ({ref.solver_status}), fast {fast.status.value} "
                f"({fast.method}), fresh Clarabel {fresh.status.value} ({fresh.solver_status}), "
                f"|fast - fresh| / fresh = {abs(fast.value - fresh.value) / fresh.value:.1e}"
                if fast.value is not None and fresh.value is not None
                else ""
            )
        elif ref.value is not None:
            dev = max(dev, abs(fast.value - ref.value) / ref.value)
    print(
        f"fast path vs reused Clarabel on all {len(subsets)} subsets of the power grasp (f2): "
        f"{n_diff} status differences, largest relative difference of the optima {dev:.1e}; "
        f"{n_fast} decided by the fast path itself, the rest by its Clarabel fallback"
    )
    print("\n".join(notes))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=40, help="passes over the problems")
    ap.add_argument("--positions", type=int, default=10, help="object positions per grasp")
    ap.add_argument("--agreement", action="store_true", help="only the all-subsets agreement check")
    args = ap.parse_args(argv)
    if args.agreement:
        agreement_all_subsets()
        return
    contact_cones([ContactType.HARD_FINGER], 1.0)  # import Clarabel before timing
    print("Grasping force optimisation, cost ||f||_2 (median microseconds per solve)")
    print(
        f"{'grasp':20s} {'c':>3s} {'e_s':>3s} {'f_max':>6s} {'it':>3s} {'(f) fast':>9s} "
        f"{'(p)':>6s} {'ipm':>6s} {'(a) ours':>9s} {'bare':>7s} {'(b) cvxpy':>10s} {'(c) param':>10s} "
        f"{'a/f':>6s} {'b/f':>6s} {'c/f':>6s} {'fast':>6s} {'dev f':>8s} {'dev a':>8s}"
    )
    target = None
    for name in ("precision_sphere", "power_six_contacts"):
        for f_max in (math.inf, 30.0):
            r = bench_gfo(name, args.positions, args.repeat, f_max)
            if name == "power_six_contacts" and f_max == 30.0:
                target = r
            print(
                f"{name:20s} {r['c']:3d} {r['e']:3d} {r['f_max']:6g} {r['iters']:3d} "
                f"{r['f']:9.0f} {r['p']:6.0f} {r['ipm']:6.0f} {r['a']:9.0f} {r['raw']:7.0f} {r['b']:10.0f} "
                f"{r['c_']:10.0f} {r['a'] / r['f']:6.1f} {r['b'] / r['f']:6.1f} "
                f"{r['c_'] / r['f']:6.1f} {r['n_fast']:3d}/{r['n']:<2d} {r['dev_f']:8.1e} "
                f"{r['dev']:8.1e}"
            )
    if target is not None:
        r = target
        print(
            f"TARGET one f2 solve of the power grasp (f_max 30 N) <= 60 us: fast path, fresh "
            f"problem per solve {r['f']:.0f} us (prebuilt problem {r['p']:.0f} us; its IPM call "
            f"{r['ipm']:.0f} us ({r['m']} rows), the rest {r['f'] - r['ipm']:.0f} us) against "
            f"reused Clarabel "
            f"{r['a']:.0f} us in the same run: ratio {r['a'] / r['f']:.2f}x; "
            f"{'met' if r['f'] <= 60.0 else 'not met'}"
        )
    print()
    print("Force closure, margin program (median microseconds per solve, reused solver)")
    for name in ("precision_sphere", "power_six_contacts"):
        r = bench_closure(name, args.positions, args.repeat)
        print(f"{name:20s} e_s {r['e']:3d} {r['t']:9.0f}  {', '.join(r['statuses'])}")
    print()
    print("Barrier V (mu = 0.5, f_min = 1 N, f_max = 30 N, eps = 1e-6 N; median microseconds)")
    print(
        f"{'grasp':20s} {'e_s':>3s} {'phase-1':>8s} {'Newton':>8s} {'it':>3s} {'N-M':>9s} "
        f"{'evals':>6s} {'N-M/Newton':>10s} {'NM conv':>7s} {'NM gap':>8s} "
        f"{'NM conv mid':>11s} {'NM gap mid':>10s} {'Newton mid dev':>14s}"
    )
    # the precision example has no f_max and f_min = 0.1 N: use the barrier's nominal values
    nominal = {"precision_sphere": dict(mu=0.5, f_min=1.0, f_max=30.0), "power_six_contacts": {}}
    for name, overrides in nominal.items():
        r = bench_barrier(name, args.positions, args.repeat, **overrides)
        print(
            f"{name:20s} {r['e']:3d} {r['p1']:8.0f} {r['newton']:8.0f} "
            f"{r['newton_iters']:3.0f} {r['nm']:9.0f} {r['nm_evals']:6.0f} "
            f"{r['nm'] / r['newton']:10.0f} {r['nm_conv']:3d}/{r['n']:<3d} {r['gap']:8.1e} "
            f"{r['nm_mid_conv']:7d}/{r['n']:<3d} {r['gap_mid']:10.1e} {r['newton_mid_dev']:14.1e}"
        )
    print()
    print(
        "(f) optimize_forces_arrays(method='fast'): compiled IPM on a batch of one, certified,"
        " Clarabel behind, a fresh ForceProblem built and validated per solve; (p) solve_gfo"
        " (method='fast') on problems built once; ipm: the bare compiled-routine call on the program"
        " the fast path solves first (without the f_max cones where it relaxes them); fast: problems the fast path"
        " decided itself; dev f: largest relative deviation of (f) from (a); dev a: of (a) from"
        " CVXPY. "
        "(a) optimize_forces_arrays with a reused, updated-in-place Clarabel solver (data build"
        " + update + solve + result); bare: DefaultSolver.solve alone; (b) CVXPY problem built"
        " per solve, Clarabel; (c) CVXPY Parameters, re-solved, Clarabel. it: Clarabel"
        " iterations. NM: Nelder-Mead, fminsearch budget 200*e_s, from the phase-1 start"
        " (conv/gap) and from half-way to the ||f||_2 optimum (mid). Grasps are reconstructions."
    )


if __name__ == "__main__":
    main()
