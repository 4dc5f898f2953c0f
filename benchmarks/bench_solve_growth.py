"""Growth of one ||f||_2 force optimisation with the size of the grasp.

    python benchmarks/bench_solve_growth.py [--grasps 8] [--repeat 20] [--contacts 3,6,20,30]
    python benchmarks/bench_solve_growth.py --closure-orders   # where the closure test runs
    python benchmarks/bench_solve_growth.py --crossover --contacts 30,35,40,50,60 --rounds 3

``--contacts`` lists the c of every table (default c = 3..30, the issue's table); each ratio
"/ c=6" is over the first listed c when 6 is not among them (the header says which), and the
TARGET lines (20 contacts against 6) are printed only when both are listed. ``--crossover``
prints only the model-coordinate table (the structured_ipm solve against the dense compiled
method, statuses checked against Clarabel's), its two paths alternated over ``--rounds``
rounds: what sets ``structured_ipm.FROM``.

For c = 3..30 hard-finger contacts on seeded random grasps (``synergrasp.model.random``: a hand
of ceil(c/2) fingers x 3 joints, as ``benchmarks/bench_model.py``'s growth table; mu = 1,
mu_t = 0.01 m (unused by hard fingers), f_min = 0.1 N, no f_max, w_E = 0, all synergies), the script times one ||f||_2 solve (34) from
``E_s`` to the result, median over ``--grasps`` grasps x ``--repeat`` passes, on

- the reused-Clarabel path (``optimize_forces_arrays``, one :class:`SolverCache`), and
- the fast path (``method="fast"``: the compiled interior-point method on a batch of one,
  certified, Clarabel behind for what it does not decide), from arrays (no model: as before
  the structured program existed),
- the structured path (``method="structured"``, :mod:`synergrasp.forces.structured`: the
  block-sparse program in the stiffness model's coordinates, Clarabel's sparse LDL, dense
  Clarabel behind), on the problem with its model, and
- the fast path on the problem with its model (``method="fast"``: what the compiled method
  does not decide goes to the structured program before dense Clarabel),
- last, the per-iteration profile of the default path's fused compiled call
  (``benchmarks/solve_profile.py``: iterations, µs per call and per iteration with the dense
  normal matrix and on the structured rows, the default path with each, the share outside the
  compiled call),

and prints each beside its value at c = 6 (the issue's reference: 20 contacts should cost at
most 4x what 6 do) and the linear reference c / 6, with the statuses (random grasps are often
not force-closure: those solves are infeasibility detection) and ``e_s``; then the same medians
over the grasps with an optimum only, so that what the median over all grasps says about the
solve itself and what it says about the share of infeasible grasps can be told apart.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
import warnings

import numpy as np
from bench_solvers import _median_us  # the timer of the single-solve table

from synergrasp.errors import SynergraspWarning
from synergrasp.forces.closure import solve_closure
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.optimize import optimize_forces_arrays, solve_gfo
from synergrasp.forces.problem import ForceProblem
from synergrasp.forces.structured import structured_margin
from synergrasp.model.random import random_grasp, random_hand

CONTACTS = (3, 4, 6, 8, 10, 12, 15, 20, 25, 30)


def contacts_arg(text: str) -> tuple[int, ...]:
    """``--contacts``: comma-separated contact counts, each >= 3 (``random_grasp``'s grasps
    need 3), in the order given, without repeats."""
    try:
        out = tuple(dict.fromkeys(int(v) for v in text.split(",") if v.strip()))
    except ValueError:
        out = ()
    if not out or min(out) < 3:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated contact counts >= 3 such as 3,6,20,30, got {text!r}"
        )
    return out


def reference_c(contacts) -> int:
    """The c the "/ c=6" ratios divide by: 6 when listed, else the first c listed."""
    return 6 if 6 in contacts else contacts[0]


def cases(c: int, n_grasps: int, joints: int = 3, mu: float = 1.0):
    """``n_grasps`` seeded grasps of ``c`` hard-finger contacts on hands of ceil(c/2) fingers x
    ``joints`` joints, friction coefficient ``mu``: ``(E_s (3c, e_s), contact types, rank G,
    ForceProblem with its model)``. With 3 joints and mu = 1 (the defaults, the issue's table)
    a grasp beyond 30 contacts is rarely force-closure (c = 35, 40, 50, 60: 0, 1, 0 and 0 of
    seeds 0..39; c = 30: 9 of 40): the internal forces the joints control (e_s ~ 1.1-1.3 c)
    fall short of what the c cones need, so there the solves are almost all infeasibility
    detection. The same grasps with mu = 3 (wider cones; the same program sizes) have optima
    there (c = 30, 40, 60: 8, 5 and 4 of seeds 0..7)."""
    out = []
    for k in range(n_grasps):
        rng = np.random.default_rng(7000 + 100 * c + k)
        hand = random_hand(rng, n_fingers=math.ceil(c / 2), joints=(joints, joints))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SynergraspWarning)
            g = random_grasp(rng, hand, c)
            m = g.internal_forces()
        cones = contact_cones(g.contact_types, mu, 0.01)
        problem = ForceProblem(cones, m.E_s, m.rank_G, np.zeros(m.c), 0.1, J=m.J, S=m.S, model=m)
        out.append((m.E_s, g.contact_types, m.rank_G, problem))
    return out


def closure_orders(fast, n_grasps: int, repeat: int, contacts=CONTACTS) -> None:
    """The fast path's median per c with the closure test of ``forces.batch.single_closure``
    off, after a failed GFO (the default, ``single.CLOSURE_FIRST = False``) and before the GFO,
    in one process (statuses are the same in all three: the test proves only what Clarabel
    finds)."""
    from synergrasp.forces.batch import single

    decides = single.closure_decides
    modes = {"off": (lambda p: False, False), "after": (decides, False), "first": (decides, True)}
    print(f"fast path, median µs per solve, {n_grasps} grasps per c, {repeat} passes")
    print(f"{'c':>3} " + " ".join(f"{m:>8}" for m in modes) + f" {'first/after':>11}")
    try:
        for c in contacts:
            items = cases(c, n_grasps)
            times = {}
            for mode, (gate, first) in modes.items():
                single.closure_decides, single.CLOSURE_FIRST = gate, first
                times[mode] = _median_us(fast, items, repeat)
            print(
                f"{c:>3} "
                + " ".join(f"{v:8.0f}" for v in times.values())
                + f" {times['first'] / times['after']:11.2f}"
            )
    finally:
        single.closure_decides, single.CLOSURE_FIRST = decides, False


def _medians(paths, items, fc, repeat) -> list[float]:
    """Median µs of each path over all ``items``, then over ``fc`` (those with an optimum)."""
    t = [_median_us(path, items, repeat) for path in paths]
    return t + [_median_us(path, fc, repeat) if fc else math.nan for path in paths]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument(
        "--contacts",
        type=contacts_arg,
        default=CONTACTS,
        help="comma-separated contact counts of every table (default 3,4,6,8,10,12,15,20,25,30)",
    )
    ap.add_argument(
        "--closure-orders",
        action="store_true",
        help="only the fast path with its closure test off / after a failed GFO / before it",
    )
    ap.add_argument(
        "--crossover",
        action="store_true",
        help="only the model-coordinate solve against the dense compiled method (sets FROM)",
    )
    ap.add_argument(
        "--rounds", type=int, default=1, help="alternated rounds of the crossover table"
    )
    ap.add_argument(
        "--joints",
        type=int,
        default=3,
        help="joints per finger (default 3, the issue's hands)",
    )
    ap.add_argument(
        "--mu",
        type=float,
        default=1.0,
        help="friction coefficient (default 1; 3: the same grasps with optima beyond 30 contacts)",
    )
    args = ap.parse_args()
    contacts = args.contacts
    cache = SolverCache()

    def clarabel(it):
        E, types, r, _ = it
        return optimize_forces_arrays(E, types, args.mu, 0.01, r, "f2", f_min=0.1, cache=cache)

    def fast(it):
        E, types, r, _ = it
        return optimize_forces_arrays(
            E, types, args.mu, 0.01, r, "f2", f_min=0.1, cache=cache, method="fast"
        )

    def structured(it):
        return solve_gfo(it[3], "f2", cache, method="structured")

    def fast_model(it):
        return solve_gfo(it[3], "f2", cache, method="fast")

    def clarabel_model(it):
        return solve_gfo(it[3], "f2", cache)

    def closure(it):
        return solve_closure(it[3], cache)

    def margin_s(it):
        return structured_margin(it[3], cache)

    if args.closure_orders:
        closure_orders(fast, args.grasps, args.repeat, contacts)
        return
    if args.crossover:
        model_coordinates_table(
            fast_model, args.grasps, args.repeat, contacts, args.rounds, clarabel_model,
            args.joints, args.mu,
        )  # fmt: skip
        return
    rows, new_rows = [], []
    for c in contacts:
        items = cases(c, args.grasps, args.joints, args.mu)
        a = [clarabel(it) for it in items]
        b = [fast(it) for it in items]
        others = [[path(it) for it in items] for path in (structured, fast_model)]
        same = sum(x.status == y.status for x, y in zip(a, b, strict=True))
        same_new = sum(x.status == y.status == z.status for x, y, z in zip(a, *others, strict=True))
        dev = max(
            (
                abs(x.value - y.value) / max(1.0, abs(x.value))
                for res in (b, *others)
                for x, y in zip(a, res, strict=True)
                if x.status.has_solution and y.status.has_solution
            ),
            default=0.0,
        )
        by_struct = sum(y.method == "structured" for y in others[0])
        by_fast_model = (
            sum(y.method == "fast" for y in others[1]),
            sum(y.method == "structured" for y in others[1]),
        )
        n_opt = sum(x.status.has_solution for x in a)
        decided = sum(getattr(y, "method", "") == "fast" for y in b)
        fc = [it for it, x in zip(items, a, strict=True) if x.status.has_solution]
        # infeasible GFOs: what the dense closure test would cost them (see new_table)
        nfc = [
            it
            for it, x in zip(items, a, strict=True)
            if not x.status.has_solution and x.solver_status != "not called"
        ]

        e_s = items[0][0].shape[1]
        rows.append(
            (c, e_s, n_opt, decided, same, dev, *_medians((clarabel, fast), items, fc, args.repeat))
        )
        new_rows.append(
            (
                c,
                same_new,
                by_struct,
                by_fast_model,
                *_medians((structured, fast_model), items, fc, args.repeat),
                _median_us(closure, nfc, args.repeat) if nfc else math.nan,
                _median_us(margin_s, nfc, args.repeat) if nfc else math.nan,
            )
        )
    c_ref = reference_c(contacts)
    ref = {r[0]: r for r in rows}[c_ref]
    rc = f"/ c={c_ref}"
    print(
        f"bench_solve_growth: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
        f"{args.grasps} grasps per c, median of {args.repeat} passes (µs per solve); "
        f"{args.joints} joints per finger, mu = {args.mu:g}; ratios over c = {c_ref}"
    )
    print(
        f"{'c':>3} {'e_s':>4} {'opt':>4} {'fast':>4} {'same':>4} {'dev':>8} | "
        f"{'Clarabel':>9} {rc:>6} | {'fast path':>9} {rc:>6} {'C/fast':>6} | "
        f"{'opt only: Clarabel':>18} {rc:>6} {'fast':>7} {rc:>6} | {f'c/{c_ref}':>5}"
    )
    for c, e, n_opt, decided, same, dev, tc, tf, tco, tfo in rows:
        print(
            f"{c:>3} {e:>4} {n_opt:>4} {decided:>4} {same:>4} {dev:8.1e} | {tc:9.0f} "
            f"{tc / ref[6]:6.2f} | {tf:9.0f} {tf / ref[7]:6.2f} {tc / tf:6.2f} | {tco:18.0f} "
            f"{tco / ref[8]:6.2f} {tfo:7.0f} {tfo / ref[9]:6.2f} | {c / c_ref:5.2f}"
        )
    r20 = {r[0]: r for r in rows}.get(20)
    if r20 is None or c_ref != 6:
        print("TARGET (20 contacts against 6) not printed: --contacts lacks c = 6 or c = 20")
    else:
        print(
            f"TARGET one f2 solve with 20 contacts <= 4x the cost of 6: fast path "
            f"{r20[7] / ref[7]:.2f}x ({'met' if r20[7] / ref[7] <= 4.0 else 'not met'}), reused "
            f"Clarabel (same run) {r20[6] / ref[6]:.2f}x; on the grasps with an optimum only: "
            f"fast {r20[9] / ref[9]:.2f}x, Clarabel {r20[8] / ref[8]:.2f}x"
        )
    new_table(rows, new_rows, c_ref)
    model_coordinates_table(
        fast_model, args.grasps, args.repeat, contacts, args.rounds, clarabel_model, args.joints,
        args.mu,
    )  # fmt: skip
    from solve_profile import profile  # the per-iteration table (benchmarks/solve_profile.py)

    profile(lambda c, n: cases(c, n, args.joints, args.mu), contacts, args.grasps, args.repeat)
    print(
        "opt: grasps with an optimum (Clarabel); fast: decided by the fast path itself; same: "
        "statuses equal; dev: largest relative difference of the optima; C/fast: reused "
        "Clarabel's time over the fast path's; opt only: the medians over the grasps with an "
        "optimum (the others are infeasibility detection). Random grasps are seeded "
        "reconstructions of no real hand. Second table: same: statuses of Clarabel, structured "
        "and fast+structured all equal; by S: answered by the structured program itself; "
        "fast+S by: fast / structured; base fast: the fast path from arrays (first table, "
        "same run); fast/f+S: its time over the fast path's with the model; closure: the dense "
        "closure test alone (solve_closure, Clarabel) on the grasps whose GFO is infeasible, "
        "over the fast path's (with the model) median at c = 6: what telling NOT_FORCE_CLOSURE "
        "from INFEASIBLE costs where a grasp has a load or upper limits (these grasps have "
        "neither, so their infeasible GFO proves them not force-closure and no path runs it: "
        "ForceProblem.infeasible_means_not_closure); S margin: the same margin program in the "
        "block-sparse coordinates (forces.structured.structured_margin: the same t*; it "
        "decides the margin-0 grasps the dense one leaves INACCURATE, so it cannot stand in "
        "for it while the statuses must be the Clarabel path's)."
    )


def new_table(rows, new_rows, c_ref: int = 6) -> None:
    """The structured path's and the fast path's with the model, beside the fast path from
    arrays (the baseline, same run), and their TARGET lines (c = 20 against c = 6, printed
    only when both are listed); ratios over ``c_ref``."""
    base = {r[0]: r for r in rows}
    ref = {r[0]: r for r in new_rows}[c_ref]
    rc, rf = f"/ c={c_ref}", f"/ fast c={c_ref}"
    print(
        f"{'c':>3} {'same':>4} {'by S':>4} {'fast+S by':>9} | {'structured':>10} {rc:>6} | "
        f"{'fast+S':>7} {rc:>6} | {'base fast':>9} {rc:>6} {'fast/f+S':>8} | "
        f"{'opt only: S':>11} {rc:>6} {'f+S':>7} {rc:>6} | {'closure':>7} "
        f"{rf:>10} {'S margin':>8} {rf:>10}"
    )
    for c, same, by_s, (by_f, by_fs), ts, tfs, tso, tfso, tcl, tsm in new_rows:
        tf = base[c][7]
        print(
            f"{c:>3} {same:>4} {by_s:>4} {f'{by_f} / {by_fs}':>9} | {ts:10.0f} "
            f"{ts / ref[4]:6.2f} | {tfs:7.0f} {tfs / ref[5]:6.2f} | {tf:9.0f} "
            f"{tf / base[c_ref][7]:6.2f} {tf / tfs:8.2f} | {tso:11.0f} {tso / ref[6]:6.2f} "
            f"{tfso:7.0f} {tfso / ref[7]:6.2f} | {tcl:7.0f} {tcl / ref[5]:10.2f} {tsm:8.0f} "
            f"{tsm / ref[5]:10.2f}"
        )
    r20 = {r[0]: r for r in new_rows}.get(20)
    if r20 is None or c_ref != 6:
        return
    for label, i in (("structured path", 4), ("fast path with the model", 5)):
        g = r20[i] / ref[i]
        print(
            f"TARGET one f2 solve with 20 contacts <= 4x the cost of 6: {label} {g:.2f}x "
            f"({'met' if g <= 4.0 else 'not met'}; {r20[i]:.0f} us at c=20, {ref[i]:.0f} us at "
            f"c=6); on the grasps with an optimum only {r20[i + 2] / ref[i + 2]:.2f}x; baseline "
            f"fast path from arrays (same run) {base[20][7] / base[6][7]:.2f}x"
        )


def _crossover_round(fast_model, items, fc, repeat: int, order) -> dict:
    """One round of the crossover table: for each ``(label, on, start)`` of ``order``, the fast
    path's median µs over ``items`` and over ``fc`` with ``single.STRUCTURED_IPM = on`` and
    ``structured_ipm.FROM = start``, and its mean process time per solve (µs)."""
    from synergrasp.forces.batch import single, structured_ipm

    t = {}
    for label, on, start in order:
        single.STRUCTURED_IPM, structured_ipm.FROM = on, start
        med = (
            _median_us(fast_model, items, repeat),
            _median_us(fast_model, fc, repeat) if fc else math.nan,
        )
        cpu0 = time.process_time()
        for _ in range(repeat):
            for it in items:
                fast_model(it)
        t[label] = (*med, (time.process_time() - cpu0) / (repeat * len(items)) * 1e6)
    return t


def model_coordinates_table(
    fast_model, n_grasps: int, repeat: int, contacts=CONTACTS, rounds: int = 1,
    clarabel=None, joints: int = 3, mu: float = 1.0,
) -> None:  # fmt: skip
    """The fast path with the model-coordinate solve (``forces.batch.structured_ipm``) at every
    c (its ``FROM`` set to 0; by default it runs from ``FROM`` contacts), beside the fast path
    with it off (``single.STRUCTURED_IPM = False``: the dense compiled method, the baseline),
    both on the problem with its model, in one process, the two alternated over ``rounds``
    rounds (S first in even rounds, dense first in odd ones): per c the median over the rounds
    of the medians over all grasps and over the grasps with an optimum, the ratio dense / S
    (> 1: the model-coordinate solve is faster), each / the dense path's value at the reference
    c (6, else the first listed: what the default path costs there), with CPU time per solve;
    ``same``: grasps on which both paths' statuses are ``clarabel``'s (the Clarabel path's)."""
    from synergrasp.forces.batch import single, structured_ipm

    print(
        f"model-coordinate solve (structured_ipm, FROM = 0) against the dense compiled method, "
        f"fast path with the model, median us over {rounds} alternated round(s) of {repeat} "
        f"passes; {n_grasps} grasps per c, {joints} joints per finger, mu = {mu:g}; cpu: mean "
        f"process time per solve over all grasps (all threads); load average "
        f"{os.getloadavg()[0]:.2f}; "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; FROM = {structured_ipm.FROM}"
    )
    print(
        f"{'c':>3} {'e_s':>4} {'opt':>4} {'by S':>4} {'same':>4} | {'S all':>7} {'dense all':>9} "
        f"{'ratio':>6} {'range':>11} | {'S opt':>7} {'dense opt':>9} {'ratio':>6} | "
        f"{'S cpu':>7} {'dense cpu':>9}"
    )
    out = {}
    saved = structured_ipm.FROM
    s_on, dense = ("S", True, 0), ("dense", False, saved)
    try:
        for c in contacts:
            items = cases(c, n_grasps, joints, mu)
            ref_st = [clarabel(it).status for it in items] if clarabel else None
            single.STRUCTURED_IPM, structured_ipm.FROM = True, 0
            by_s = [fast_model(it) for it in items]
            single.STRUCTURED_IPM = False
            by_d = [fast_model(it) for it in items]
            fc = [it for it, r in zip(items, by_d, strict=True) if r.status.has_solution]
            # decided in model coordinates (an optimum or a proved-infeasible program; the
            # latter's status does not say which method proved it)
            n_s = sum(
                structured_ipm.applies(it[3], Cost.F2) and structured_ipm.solve(it[3]) is not None
                for it in items
            )
            same = (
                sum(a == x.status == y.status for a, x, y in zip(ref_st, by_s, by_d, strict=True))
                if ref_st is not None
                else -1
            )
            runs = [
                _crossover_round(fast_model, items, fc, repeat, (s_on, dense)[:: 1 - 2 * (r % 2)])
                for r in range(rounds)
            ]
            ratios = [x["dense"][0] / x["S"][0] for x in runs]
            t = {
                lab: tuple(statistics.median(x[lab][i] for x in runs) for i in range(3))
                for lab in ("S", "dense")
            }
            out[c] = t
            (sa, so, scpu), (da, do, dcpu) = t["S"], t["dense"]
            span = f"{min(ratios):.2f}-{max(ratios):.2f}"
            print(
                f"{c:>3} {items[0][0].shape[1]:>4} {len(fc):>4} {n_s:>4} {same:>4} | {sa:7.0f} "
                f"{da:9.0f} {da / sa:6.2f} {span:>11} | {so:7.0f} {do:9.0f} {do / so:6.2f} | "
                f"{scpu:7.0f} {dcpu:9.0f}"
            )
    finally:
        single.STRUCTURED_IPM, structured_ipm.FROM = True, saved
    c_ref = reference_c(contacts)
    ref = out[c_ref]["dense"]
    for c in (x for x in contacts if x >= 20):
        s_all, s_opt = out[c]["S"][0] / ref[0], out[c]["S"][1] / ref[1]
        d_all, d_opt = out[c]["dense"][0] / ref[0], out[c]["dense"][1] / ref[1]
        print(
            f"c = {c} / c = {c_ref} (dense at c = {c_ref}): model-coordinate solve "
            f"{s_all:.2f}x all, {s_opt:.2f}x opt; dense {d_all:.2f}x all, {d_opt:.2f}x opt"
        )
    print(
        "ratio: dense / S, median over the rounds (range: each round's, over all grasps); "
        "same: grasps whose statuses (S and dense) are the Clarabel path's; by S: decided by "
        "the model-coordinate solve itself (the others fall back to the dense method, their "
        "time included); opt: grasps with an optimum (nan where none)"
    )


if __name__ == "__main__":
    main()
