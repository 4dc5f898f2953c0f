"""One ||f||_2 solve of the power grasp on the fast path: this tree against a baseline source
tree in the same process (load-robust A/B of the single-solve target of issue 13).

    PYTHONPATH=src python benchmarks/bench_single_ab.py --baseline-src OTHER/src [--f-max 30]

``OTHER/src`` is another checkout's ``src`` with its compiled extensions built (e.g. main's,
after ``pip install -e .`` there). Its ``synergrasp`` package is copied to a temporary
directory under another name (``sg_baseline``; the package imports itself relatively) and
imported beside this one, so both run in one process on the same problems: 10 object
positions of the power grasp (as ``bench_solvers.py``), a fresh problem per solve
(``optimize_forces_arrays(method="fast")``) and problems built once (``solve_gfo``). Each
figure is the least thread CPU time per solve over 5 x 100 passes, the two trees alternating
three times: CPU time, not wall time, because the machine is shared (wall-clock medians move
by 1.5x between runs there). Statuses and optima of the two trees are compared too.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_solvers import problems

import synergrasp.forces.optimize as this_opt
import synergrasp.forces.problem as this_prob


def _baseline(src: Path):
    """``(optimize, problem)`` modules of the tree at ``src``, imported as ``sg_baseline``."""
    tmp = Path(tempfile.mkdtemp(prefix="sg_baseline_"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    shutil.copytree(src / "synergrasp", tmp / "sg_baseline")
    sys.path.insert(0, str(tmp))
    opt = importlib.import_module("sg_baseline.forces.optimize")
    return opt, importlib.import_module("sg_baseline.forces.problem")


def _best_cpu_us(fn, items, passes=100, rounds=5):
    best = float("inf")
    for _ in range(rounds):
        t = time.thread_time()
        for _ in range(passes):
            for it in items:
                fn(it)
        best = min(best, (time.thread_time() - t) / (passes * len(items)))
    return 1e6 * best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", type=Path, required=True, help="the other tree's src")
    ap.add_argument("--f-max", type=float, default=30.0, help="f_max (N); inf for none")
    args = ap.parse_args(argv)
    f_max = args.f_max
    items = problems("power_six_contacts", 10, f_max=f_max)
    g0, m0 = items[0]
    types = tuple(t.value for t in g0.contact_types)  # the two trees' enums differ
    data = [(m.E_s, np.zeros(m0.c), m.rank_G) for _, m in items]
    trees = {"this": (this_opt, this_prob), "baseline": _baseline(args.baseline_src)}
    runs = {}
    for name, (opt, prob) in trees.items():

        def fresh(a, opt=opt):
            return opt.optimize_forces_arrays(
                a[0], types, g0.mu, g0.mu_t, a[2], "f2", a[1], g0.f_min, f_max, method="fast"
            )

        built = [
            prob.ForceProblem.from_arrays(a[0], types, g0.mu, g0.mu_t, a[2], a[1], g0.f_min, f_max)
            for a in data
        ]
        runs[name] = (fresh, lambda p, opt=opt: opt.solve_gfo(p, "f2", None, "fast"), built)
    res = {name: [fresh(a) for a in data] for name, (fresh, _, _) in runs.items()}
    same = [a.status.value for a in res["this"]] == [b.status.value for b in res["baseline"]]
    dev = max(abs(a.value - b.value) / b.value for a, b in zip(*res.values(), strict=True))
    t = {(n, k): [] for n in runs for k in ("fresh", "built")}
    for _ in range(3):
        for name, (fresh, solve, built) in runs.items():
            t[name, "fresh"].append(_best_cpu_us(fresh, data))
            t[name, "built"].append(_best_cpu_us(solve, built))
    best = {key: min(v) for key, v in t.items()}
    print(f"power grasp, f2, f_max {f_max:g} N, thread CPU us per solve (best of 5 x 100 x 10):")
    for k, label in (("fresh", "fresh problem per solve"), ("built", "problem built once")):
        a, b = best["this", k], best["baseline", k]
        print(f"  {label:24s} this tree {a:6.1f}  baseline {b:6.1f}  ratio {b / a:.2f}x")
    print(f"  statuses identical: {same}; optima within {dev:.1e} relative")
    print(
        f"TARGET one f2 solve <= 60 us (CPU, fresh problem): {best['this', 'fresh']:.1f} us, "
        f"{'met' if best['this', 'fresh'] <= 60.0 else 'not met'}"
    )


if __name__ == "__main__":
    main()
