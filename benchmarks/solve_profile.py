"""Per-iteration profile of the default single ||f||_2 solve over the growth grasps.

    python benchmarks/solve_profile.py [--grasps 8] [--repeat 20]

Printed by ``benchmarks/bench_solve_growth.py`` after its tables (and alone by this script).
For each c of ``bench_solve_growth.CONTACTS``, on the same seeded grasps, in one process:

- ``it``: median interior-point iterations of the fused compiled call (``_ipm.solve_single``);
- ``dense`` / ``rows``: median µs of that call alone with the dense normal matrix
  (``single.FUSED_ROWS = False``, the baseline) and on the structured rows (the default from
  ``single_program.FUSED_ROWS_FROM`` contacts), and each per iteration;
- ``path dense`` / ``path rows``: the whole default path (``solve_gfo(method="fast")`` on the
  problem with its model) with the dense / the structured rows, each / its value at c = 6 (the
  default path's figure at c = 6 for both: what a user gets there);
- ``outside``: the share of the default path's median spent outside the compiled call (Python,
  argument checks, result building: the fixed overhead), over the grasps the call decides.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

from bench_solvers import _median_us


def _core(plan, problem, repeat: int) -> float:
    from synergrasp.forces.batch import single

    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        single._solve_single(plan, problem)
        times.append(time.perf_counter() - t)
    return 1e6 * statistics.median(times)


def profile(cases, contacts, n_grasps: int, repeat: int) -> None:
    """Print the profile table (see the module doc) for ``cases(c, n_grasps)`` of each c."""
    from synergrasp.forces.batch import single
    from synergrasp.forces.batch.single_program import _structured_rows, single_plan
    from synergrasp.forces.conic import SolverCache
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.optimize import solve_gfo

    cache = SolverCache()

    def path(it):
        return solve_gfo(it[3], "f2", cache, method="fast")

    print(
        f"per-iteration profile of the default path's fused compiled call, {n_grasps} grasps "
        f"per c, medians of {repeat} passes (µs); rows from FUSED_ROWS_FROM contacts"
    )
    print(
        f"{'c':>3} {'it':>3} | {'dense':>6} {'/it':>5} | {'rows':>6} {'/it':>5} {'d/r':>5} | "
        f"{'path dense':>10} {'/ c=6':>6} | {'path rows':>9} {'/ c=6':>6} {'d/r':>5} | "
        f"{'outside':>7}"
    )
    rows_out, ref = {}, None
    saved = single.FUSED_ROWS
    try:
        for c in contacts:
            items = cases(c, n_grasps)
            its, dense, rows, share = [], [], [], []
            for it in items:
                p = it[3]
                plan = single_plan(Cost.F2, p.cones, p.e, False, ())
                d_plan = dataclasses.replace(plan, fused_rows=None)
                r_plan = dataclasses.replace(
                    plan, fused_rows=_structured_rows(plan.M, plan.col, p.cones, p.e)
                )
                its.append(int(single._solve_single(d_plan, p)[5][0]))
                dense.append(_core(d_plan, p, repeat))
                rows.append(_core(r_plan, p, repeat))
            single.FUSED_ROWS = False
            t_dense = _median_us(path, items, repeat)
            single.FUSED_ROWS = True
            t_rows = _median_us(path, items, repeat)
            for it, t_core in zip(items, rows if c >= _from() else dense, strict=True):
                r = path(it)
                if r.method == "fast" and "model coordinates" not in str(r.solver_status):
                    share.append(1.0 - t_core / _median_us(path, [it], repeat))
            if c == 6:
                ref = t_rows
            rows_out[c] = (t_dense, t_rows)
            it_med = statistics.median(its)
            dm, rm = statistics.median(dense), statistics.median(rows)
            outside = statistics.median(share) if share else math.nan
            r6 = ref if ref is not None else math.nan
            print(
                f"{c:>3} {it_med:3.0f} | {dm:6.0f} {dm / it_med:5.1f} | {rm:6.0f} "
                f"{rm / it_med:5.1f} {dm / rm:5.2f} | {t_dense:10.0f} {t_dense / r6:6.2f} | "
                f"{t_rows:9.0f} {t_rows / r6:6.2f} {t_dense / t_rows:5.2f} | {outside:7.0%}"
            )
    finally:
        single.FUSED_ROWS = saved
    if 20 in rows_out and ref:
        d20, r20 = rows_out[20]
        print(
            f"c = 20 / c = 6 (default path at c = 6, {ref:.0f} us): structured rows {r20 / ref:.2f}x "
            f"({r20:.0f} us), dense normal matrix (same run) {d20 / ref:.2f}x ({d20:.0f} us)"
        )


def _from() -> int:
    from synergrasp.forces.batch.single_program import FUSED_ROWS_FROM

    return FUSED_ROWS_FROM


def main() -> None:
    from bench_solve_growth import CONTACTS, cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    profile(cases, CONTACTS, args.grasps, args.repeat)


if __name__ == "__main__":
    main()
