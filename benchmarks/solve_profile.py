"""Per-iteration profile of the default single ||f||_2 solve over the growth grasps.

    python benchmarks/solve_profile.py [--grasps 8] [--repeat 20]
    python benchmarks/solve_profile.py --farkas-ray   # the early ray test off / on, same run
    python benchmarks/solve_profile.py --farkas-ray --against OLD/_ipm.so  # and a previous build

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


def _previous_ipm(path: str):
    """A previous build of the compiled module (``_ipm*.so``, e.g. main's, copied aside before
    rebuilding) loaded beside the current one, for the same-run A/B of ``--against``."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("previous_build._ipm", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"--against: expected a built _ipm module, got {path!r}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def farkas_ab(cases, contacts, n_grasps: int, repeat: int, against: str | None = None) -> None:
    """The default path (``solve_gfo(method="fast")`` on the problem with its model) with the
    compiled call's early Farkas ray test (``forces/batch/_farkas_ray.h``) off (the
    baseline), with one projection per try (``_ipm.farkas_ray_rounds(0)``), as built (the
    blocks a projection takes out of the cone dropped and projected again) and, with
    ``against``, the previous build of the module as built (its ``solve_single``), in one
    process, passes alternated (the best of two each): median µs over all grasps and over the
    not-force-closure ones (infeasible GFO), each / its value at c = 6 as built; then per
    infeasible program the fused call's median iterations and, as built, its tries and
    projections (``_ipm.farkas_ray_stats``)."""
    from synergrasp.forces.batch import single
    from synergrasp.forces.batch.single_program import single_plan
    from synergrasp.forces.conic import SolverCache
    from synergrasp.forces.gfo_program import Cost
    from synergrasp.forces.optimize import solve_gfo

    cache = SolverCache()
    ext = single._ipm
    assert ext is not None and hasattr(ext, "farkas_ray_rounds"), "a build with the ray rounds"
    rounds = ext.farkas_ray_rounds(0)
    ext.farkas_ray_rounds(rounds)
    variants = {"off": (ext, False, rounds), "1 proj": (ext, True, 0), "built": (ext, True, rounds)}
    if against is not None:
        variants["prev"] = (_previous_ipm(against), True, None)

    def use(name):
        mod, on, n = variants[name]
        single._ipm = mod
        mod.farkas_ray(on)
        if n is not None:
            mod.farkas_ray_rounds(n)

    def path(it):
        return solve_gfo(it[3], "f2", cache, method="fast")

    names = list(variants)
    print(
        f"early Farkas ray test, default path, {n_grasps} grasps per c, {repeat} passes, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; rounds as built: {rounds}"
        + (f"; prev: {against}" if against else "")
    )
    head = " ".join(f"{n:>6}" for n in names)
    print(
        f"{'c':>3} {'inf':>3} | all: {head} {'/ c=6':>6} | infeasible: {head} {'/ c=6':>6} | "
        f"it: {head} | tries {'proj':>4}"
    )
    ref, out = None, {}
    try:
        for c in contacts:
            items = cases(c, n_grasps)
            inf = [it for it in items if solve_gfo(it[3], "f2", cache).value is None]
            t = {n: (math.inf, math.inf) for n in names}
            for _ in range(2):
                for n in names:
                    use(n)
                    a = _median_us(path, items, repeat)
                    b = _median_us(path, inf, repeat) if inf else math.nan
                    t[n] = (min(a, t[n][0]), min(b, t[n][1]))
            its, tries, proj = {n: [] for n in names}, [], []
            for n in names:
                use(n)
                for it in inf:
                    p = it[3]
                    plan = single_plan(Cost.F2, p.cones, p.e, False, ())
                    ext.farkas_ray_stats(True)
                    its[n].append(int(single._solve_single(plan, p)[5][0]))
                    if n == "built":
                        st = ext.farkas_ray_stats(True)
                        tries.append(st[0])
                        proj.append(st[7])
            if c == 6:
                ref = t["built"]
            r = ref or (math.nan, math.nan)
            out[c] = t
            med = {n: statistics.median(v) if v else math.nan for n, v in its.items()}
            print(
                f"{c:>3} {len(inf):>3} | all: "
                + " ".join(f"{t[n][0]:6.0f}" for n in names)
                + f" {t['built'][0] / r[0]:6.2f} | infeasible: "
                + " ".join(f"{t[n][1]:6.0f}" for n in names)
                + f" {t['built'][1] / r[1]:6.2f} | it: "
                + " ".join(f"{med[n]:6.0f}" for n in names)
                + f" | {sum(tries) / max(1, len(inf)):5.1f} {sum(proj) / max(1, len(inf)):4.1f}"
            )
    finally:
        use("built")
        single._ipm = ext
    if 6 in out and 20 in out:
        for n in names:
            a6, a20 = out[6][n][0], out[20][n][0]
            print(f"c = 20 / c = 6 over all grasps, {n}: {a20 / a6:.2f}x ({a20:.0f} / {a6:.0f} us)")
    print(
        "inf: not-force-closure grasps (Clarabel: no optimum); / c=6: as built over its figure "
        "at c = 6; it: median iterations of the fused call on the infeasible ones; tries, "
        "proj: per infeasible program as built. From structured_ipm.FROM contacts the default "
        "path solves these grasps in the model's coordinates first (no ray test there)."
    )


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
    ap.add_argument("--against", help="with --farkas-ray: a previous build of _ipm to A/B")
    args = ap.parse_args()
    if args.farkas_ray:
        farkas_ab(cases, (6, 10, 15, 20, 25, 30), args.grasps, args.repeat, args.against)
        return
    profile(cases, CONTACTS, args.grasps, args.repeat)


if __name__ == "__main__":
    main()
