"""Per-iteration profile of the default single ||f||_2 solve over the growth grasps.

    python benchmarks/solve_profile.py [--grasps 8] [--repeat 20]
    python benchmarks/solve_profile.py --farkas-ray   # the early ray test off / on, same run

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
    c_ref = 6 if 6 in contacts else contacts[0]  # the "/ c=6" ratios: over the first c without 6
    rc = f"/ c={c_ref}"
    print(
        f"{'c':>3} {'it':>3} | {'dense':>6} {'/it':>5} | {'rows':>6} {'/it':>5} {'d/r':>5} | "
        f"{'path dense':>10} {rc:>6} | {'path rows':>9} {rc:>6} {'d/r':>5} | "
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
                # the grasps the fused call decides: not those of the model-coordinate solve
                # (from structured_ipm.FROM contacts; its proofs of infeasibility do not say so
                # in their status)
                if path(it).method == "fast" and not _by_model_coordinates(it[3]):
                    share.append(1.0 - t_core / _median_us(path, [it], repeat))
            if c == c_ref:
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
    if 20 in rows_out and ref and c_ref == 6:
        d20, r20 = rows_out[20]
        print(
            f"c = 20 / c = 6 (default path at c = 6, {ref:.0f} us): structured rows {r20 / ref:.2f}x "
            f"({r20:.0f} us), dense normal matrix (same run) {d20 / ref:.2f}x ({d20:.0f} us)"
        )


def farkas_ab(cases, contacts, n_grasps: int, repeat: int) -> None:
    """The default path (``solve_gfo(method="fast")`` on the problem with its model) with the
    compiled call's early Farkas ray test off (the baseline) and on (``_ipm.farkas_ray``,
    ``forces/batch/_farkas_ray.h``), in one process, passes alternated: median µs over all
    grasps and over those with an optimum, each / its value at c = 6, and the median
    iterations of the fused call on the not-force-closure grasps."""
    import statistics as st

    from synergrasp.forces.batch import single
    from synergrasp.forces.batch.ipm import _ipm
    from synergrasp.forces.batch.single_program import single_plan
    from synergrasp.forces.conic import SolverCache
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.optimize import solve_gfo

    cache = SolverCache()

    def path(it):
        return solve_gfo(it[3], "f2", cache, method="fast")

    print(f"early Farkas ray test off / on, default path, {n_grasps} grasps per c, {repeat} passes")
    print(
        f"{'c':>3} | {'all off':>7} {'/ c=6':>6} {'on':>5} {'/ c=6':>6} | {'opt off':>7} "
        f"{'/ c=6':>6} {'on':>5} {'/ c=6':>6} | {'it off':>6} {'it on':>5}"
    )
    was, ref = _ipm.farkas_ray(True), None  # pyright: ignore[reportOptionalMemberAccess]
    try:
        for c in contacts:
            items = cases(c, n_grasps)
            opt = [it for it in items if solve_gfo(it[3], "f2", cache).value is not None]
            t = {}
            for on in (False, True, False, True):  # the best of two alternated runs each
                _ipm.farkas_ray(on)  # pyright: ignore[reportOptionalMemberAccess]
                a, o = _median_us(path, items, repeat), _median_us(path, opt, repeat)
                b = t.get(on, (math.inf, math.inf))
                t[on] = (min(a, b[0]), min(o, b[1]))
            its = {}
            for on in (False, True):
                _ipm.farkas_ray(on)  # pyright: ignore[reportOptionalMemberAccess]
                for it in items:
                    p = it[3]
                    out = single._solve_single(single_plan(Cost.F2, p.cones, p.e, False, ()), p)
                    if int(out[4][0]) != 1:
                        its.setdefault(on, []).append(int(out[5][0]))
            if c == 6:
                ref = (t[True][0], t[True][1])
            r = ref or (math.nan, math.nan)
            i_off = st.median(its[False]) if its.get(False) else math.nan
            i_on = st.median(its[True]) if its.get(True) else math.nan
            print(
                f"{c:>3} | {t[False][0]:7.0f} {t[False][0] / r[0]:6.2f} {t[True][0]:5.0f} "
                f"{t[True][0] / r[0]:6.2f} | {t[False][1]:7.0f} {t[False][1] / r[1]:6.2f} "
                f"{t[True][1]:5.0f} {t[True][1] / r[1]:6.2f} | {i_off:6.0f} {i_on:5.0f}"
            )
    finally:
        _ipm.farkas_ray(was)  # pyright: ignore[reportOptionalMemberAccess]
    print("/ c=6: over the default path's figure at c = 6 with the test on (what a user gets)")


def _by_model_coordinates(problem) -> bool:
    """Whether the default path decides ``problem`` by the model-coordinate solve."""
    from synergrasp.forces.batch import single, structured_ipm
    from synergrasp.forces.gfo_program import Cost

    return (
        single.STRUCTURED_IPM
        and structured_ipm.applies(problem, Cost.F2)
        and structured_ipm.solve(problem) is not None
    )


def _from() -> int:
    from synergrasp.forces.batch.single_program import FUSED_ROWS_FROM

    return FUSED_ROWS_FROM


def main() -> None:
    from bench_solve_growth import CONTACTS, cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--farkas-ray", action="store_true", help="the early ray test off / on")
    args = ap.parse_args()
    if args.farkas_ray:
        farkas_ab(cases, (6, 10, 15, 20, 25, 30), args.grasps, args.repeat)
        return
    profile(cases, CONTACTS, args.grasps, args.repeat)


if __name__ == "__main__":
    main()
