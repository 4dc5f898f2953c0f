"""One ||f||_2 solve on the growth grasps: this tree against a baseline source tree in the same
process (load-robust A/B of the growth target of issue 13: 20 contacts <= 4x the cost of 6).

    PYTHONPATH=src python benchmarks/bench_growth_ab.py --baseline-src OTHER/src \
        [--grasps 8] [--repeat 10] [--rounds 4] [--contacts 6 20 25 30]

``OTHER/src`` is another checkout's ``src`` with its compiled extensions built (e.g. main's);
it is imported beside this tree as ``sg_baseline`` (``bench_single_ab._baseline``). Each tree
builds its own problems from the same seeded random grasps of
``bench_solve_growth.cases`` (hard fingers, mu = 1, f_min = 0.1 N, the model attached) and
solves them on the default path (``solve_gfo(problem, "f2", cache, method="fast")``). Each
round times both trees at every c (``bench_solvers._median_us``: the median µs per solve over
``--grasps`` grasps x ``--repeat`` passes, over all grasps and over the grasps with an optimum),
the trees' order alternating from round to round; each figure is the median over the rounds.
Printed: both trees' medians, their ratio, each tree's c / c = 6 ratios, and whether the two
trees' results are the same bits (status, method, value, forces; every grasp at every c).
"""

from __future__ import annotations

import argparse
import importlib
import math
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
from bench_single_ab import _baseline
from bench_solvers import _median_us


def _cases(pkg: str, c: int, n_grasps: int):
    """``bench_solve_growth.cases(c, n_grasps)``'s problems built by the package ``pkg``."""
    rnd = importlib.import_module(f"{pkg}.model.random")
    cones_mod = importlib.import_module(f"{pkg}.forces.cones")
    problem = importlib.import_module(f"{pkg}.forces.problem")
    warning = importlib.import_module(f"{pkg}.errors").SynergraspWarning
    out = []
    for k in range(n_grasps):
        rng = np.random.default_rng(7000 + 100 * c + k)
        hand = rnd.random_hand(rng, n_fingers=math.ceil(c / 2), joints=(3, 3))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", warning)
            g = rnd.random_grasp(rng, hand, c)
            m = g.internal_forces()
        cones = cones_mod.contact_cones(g.contact_types, 1.0, 0.01)
        out.append(
            problem.ForceProblem(cones, m.E_s, m.rank_G, np.zeros(m.c), 0.1, J=m.J, S=m.S, model=m)
        )
    return out


def _key(r) -> tuple:
    """A result's status, path, value and forces, as bits."""
    f = b"" if r.f is None else np.asarray(r.f).tobytes()
    return (r.status.value, r.method, repr(r.value), f)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", type=Path, required=True, help="the other tree's src")
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--contacts", type=int, nargs="+", default=[6, 20, 25, 30])
    args = ap.parse_args(argv)
    contacts = sorted(set(args.contacts) | {6})
    _baseline(args.baseline_src)  # imports sg_baseline
    trees = {}
    for name, pkg in (("this", "synergrasp"), ("baseline", "sg_baseline")):
        opt = importlib.import_module(f"{pkg}.forces.optimize")
        cache = importlib.import_module(f"{pkg}.forces.conic").SolverCache()
        ipm = importlib.import_module(f"{pkg}.forces.batch._ipm")

        def solve(p, opt=opt, cache=cache):
            return opt.solve_gfo(p, "f2", cache, method="fast")

        items = {c: _cases(pkg, c, args.grasps) for c in contacts}
        res = {c: [solve(p) for p in items[c]] for c in contacts}
        opt_items = {
            c: [p for p, r in zip(items[c], res[c], strict=True) if r.status.has_solution]
            for c in contacts
        }
        isa = getattr(ipm, "ISA", ipm.AVX2)
        trees[name] = (solve, items, opt_items, res, isa)
    same = all(
        [_key(r) for r in trees["this"][3][c]] == [_key(r) for r in trees["baseline"][3][c]]
        for c in contacts
    )
    t = {(n, c, k): [] for n in trees for c in contacts for k in ("all", "opt")}
    for rnd in range(args.rounds):
        order = list(trees) if rnd % 2 == 0 else list(trees)[::-1]
        for name in order:
            solve, items, opt_items, _, _ = trees[name]
            for c in contacts:
                t[name, c, "all"].append(_median_us(solve, items[c], args.repeat))
                if opt_items[c]:
                    t[name, c, "opt"].append(_median_us(solve, opt_items[c], args.repeat))
    med = {k: statistics.median(v) if v else math.nan for k, v in t.items()}
    print(
        f"bench_growth_ab: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; default path "
        f"(solve_gfo f2, method='fast', with the model), median us per solve over {args.grasps} "
        f"grasps x {args.repeat} passes, median of {args.rounds} alternating rounds; ISA level "
        f"this {trees['this'][4]}, baseline {trees['baseline'][4]}"
    )
    print(
        f"{'c':>3} {'opt':>4} | {'this all':>8} {'base all':>8} {'b/t':>5} | {'this opt':>8} "
        f"{'base opt':>8} {'b/t':>5} | {'this /c6':>8} {'base /c6':>8} | {'this opt/c6':>11} "
        f"{'base opt/c6':>11}"
    )
    for c in contacts:
        ta, ba, to, bo = (
            med["this", c, "all"],
            med["baseline", c, "all"],
            med["this", c, "opt"],
            med["baseline", c, "opt"],
        )
        print(
            f"{c:>3} {len(trees['this'][2][c]):>4} | {ta:8.0f} {ba:8.0f} {ba / ta:5.2f} | {to:8.0f} "
            f"{bo:8.0f} {bo / to:5.2f} | {ta / med['this', 6, 'all']:8.2f} "
            f"{ba / med['baseline', 6, 'all']:8.2f} | {to / med['this', 6, 'opt']:11.2f} "
            f"{bo / med['baseline', 6, 'opt']:11.2f}"
        )
    print(f"results of the two trees the same bits (status, path, value, forces): {same}")
    if 20 in contacts:
        r = {
            (n, k): med[n, 20, k] / med[n, 6, k]
            for n in ("this", "baseline")
            for k in ("all", "opt")
        }
        print(
            f"TARGET one f2 solve with 20 contacts <= 4x the cost of 6 (default path): this tree "
            f"{r['this', 'all']:.2f}x all grasps ({'met' if r['this', 'all'] <= 4 else 'not met'}), "
            f"{r['this', 'opt']:.2f}x optima ({'met' if r['this', 'opt'] <= 4 else 'not met'}); "
            f"baseline (same run) {r['baseline', 'all']:.2f}x / {r['baseline', 'opt']:.2f}x"
        )


if __name__ == "__main__":
    main()
