"""Benchmark the grasp planner: evaluations per second, where the time goes, CMA-ES vs random.

    python benchmarks/bench_plan.py [--evals 40] [--budget 60] [--seeds 3] [--table-only | --speed-only]

Part 1 times ``--evals`` random candidates on the paradigmatic hand with a 35 mm sphere through
the pipeline (close, model, closure, quality) and each stage on its own; the baseline beside it
is the analysis alone (model, closure, quality of the same closed grasps, no closing) and the
issue's target of 1,000 evaluations per second. Part 2 runs CMA-ES and random search at the same
budget over several seeds for a sphere, a cylinder and a box (k = 2 synergies, quality barrier)
on the paradigmatic hand and a cylinder on the Shadow hand (k = 4, quality f2; ``--hands``
picks the rows) and prints the table of docs/concepts/planning.md.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from synergrasp.forces.closure import force_closure
from synergrasp.objects import close_hand
from synergrasp.plan import plan_grasps
from synergrasp.plan.planner import make_problem

#: The planner's template grasp file (examples/grasps/plan_paradigmatic.toml).
TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
GRASP = TEMPLATE.read_text()
OBJECTS = {
    "sphere r 35 mm": "sphere:r=0.035",
    "cylinder r 20 mm, l 100 mm, across the palm": "cylinder:r=0.02,l=0.10,axis=1x0x0",
    "box 40 mm cube": "box:size=0.04x0.04x0.04",
}
TARGET = 1000.0


def stage_times(problem, U):
    """Per-stage wall times (s) of the pipeline for the candidates U (m, d), and the closed grasps."""
    t = {"close": 0.0, "model": 0.0, "closure": 0.0, "quality": 0.0}
    grasps = []
    S = problem.template.S_full
    for u in U:
        dec = problem.space.decode(u)
        obj = problem.placed_object(dec.dp, dec.omega)
        t0 = time.perf_counter()
        try:
            cl = close_hand(
                problem.template.hand,
                problem.shapes,
                obj,
                problem.pre_shape(dec.sigma),
                S[:, 0],
                problem.tolerance,
                problem.contact_type,
                step=problem.step,
            )
        except Exception:
            t["close"] += time.perf_counter() - t0
            continue
        t1 = time.perf_counter()
        t["close"] += t1 - t0
        if not cl.contacts.contacts or cl.contacts.penetrating:
            continue
        g = replace(
            problem.template,
            posture=cl.posture,
            p_PE=obj.centre,
            contacts=cl.contacts.contacts,
            C_s=None,
        )
        g.internal_forces(first=problem.k)
        t2 = time.perf_counter()
        fc = force_closure(g, first=problem.k, cache=problem._cache)
        t3 = time.perf_counter()
        if fc.is_force_closure:
            problem.quality.score(g, problem.k, fc, problem._cache)
        t4 = time.perf_counter()
        t["model"] += t2 - t1
        t["closure"] += t3 - t2
        t["quality"] += t4 - t3
        grasps.append(g)
    return t, grasps


def analysis_rate(problem, grasps) -> float:
    """Evaluations per second of model + closure + quality alone (fresh Grasp values)."""
    t0 = time.perf_counter()
    for g in grasps:
        g = replace(g)
        fc = force_closure(g, first=problem.k, cache=problem._cache)
        if fc.is_force_closure:
            problem.quality.score(g, problem.k, fc, problem._cache)
    return len(grasps) / (time.perf_counter() - t0)


def part1(grasp_path: Path, n: int) -> None:
    problem, _, _ = make_problem(grasp_path, OBJECTS["sphere r 35 mm"], 2, "barrier")
    rng = np.random.default_rng(0)
    U = rng.uniform(-1, 1, (n, problem.space.dim))
    t0 = time.perf_counter()
    evs = [problem.evaluate(u) for u in U]
    full = time.perf_counter() - t0
    stages, grasps = stage_times(problem, U)
    total = sum(stages.values())
    rate = n / full
    print(
        f"pipeline on the paradigmatic hand, sphere r 35 mm, k = 2, quality barrier, {n} random"
        " candidates:"
    )
    print(f"  full evaluation        {rate:10.2f} /s   ({full / n * 1e3:.1f} ms each)")
    for k, v in stages.items():
        print(f"    {k:<8} {v / n * 1e3:8.2f} ms per candidate  ({v / total:5.1%})")
    if grasps:
        base = analysis_rate(problem, grasps)
        print(
            f"  baseline: model + closure + quality alone {base:10.1f} /s  "
            f"(ratio full / baseline {rate / base:.3f})"
        )
    print(f"  target {TARGET:.0f} /s: ratio full / target {rate / TARGET:.4f}")
    statuses = {s: sum(ev.status == s for ev in evs) for s in {ev.status for ev in evs}}
    print(f"  statuses: {statuses}")


#: The comparison's rows: (hand, template, object label, object spec, k, quality).
SHADOW = TEMPLATE.parent / "plan_shadow.toml"
ROWS = (
    *(("paradigmatic", TEMPLATE, label, spec, 2, "barrier") for label, spec in OBJECTS.items()),
    (
        "Shadow",
        SHADOW,
        "cylinder r 20 mm, l 80 mm, 0.1 kg, across the palm",
        "cylinder:r=0.02,l=0.08,axis=1x0x0,mass=0.1",
        4,
        "f2",
    ),
)


def best_per_seed(template, spec, k, quality, budget, seeds, restarts, method):
    """The best quality of one run per seed (NaN where the run found no force-closure grasp)
    and the number of force-closure candidates of each run."""
    out, accepted = [], []
    for seed in range(seeds):
        with tempfile.TemporaryDirectory() as d:
            r = plan_grasps(template, spec, k, quality, budget, seed, d, method, restarts, n_best=1)
            out.append(r.best_quality)
            accepted.append(r.accepted)
            print(f"    {method:<6} seed {seed}: {r.best_quality:.6g}  {r.reasons}", flush=True)
    return out, accepted


def compare(c: list[float], r: list[float], sense: int) -> tuple[int, list[float]]:
    """CMA-ES's wins over random search (a seed where only one found a grasp is won by it; both
    none: nobody wins) and the margins: CMA-ES's best over random's in the better-is-larger
    sense (``c / r`` if larger is better, ``r / c`` if smaller), > 1 where CMA-ES is better."""
    wins, margins = 0, []
    for a, b in zip(c, r, strict=True):
        if np.isnan(a) or np.isnan(b):
            wins += int(not np.isnan(a))
            continue
        wins += int(sense * (a - b) > 0)
        margins.append(a / b if sense > 0 else b / a)
    return wins, margins


def part2(budget: int, seeds: int, restarts: int, hands: tuple[str, ...]) -> None:
    """The table of docs/concepts/planning.md: best quality per seed, CMA-ES against random."""
    from synergrasp.plan.quality import get_quality

    lines = []
    for hand, template, label, spec, k, quality in ROWS:
        if hand.lower() not in hands:
            continue
        print(f"  {hand}, {label}, k = {k}, {quality}, budget {budget}:", flush=True)
        runs, accepted = {}, {}
        for m in ("cma", "random"):
            runs[m], accepted[m] = best_per_seed(
                template, spec, k, quality, budget, seeds, restarts, m
            )
        q = get_quality(quality)
        wins, margins = compare(runs["cma"], runs["random"], q.sense)
        fmt = lambda v: ", ".join("none" if np.isnan(x) else f"{x:.4g}" for x in v)  # noqa: E731
        med = f"{statistics.median(margins):.2f}" if margins else "-"
        found = lambda v: sum(not np.isnan(x) for x in v)  # noqa: E731
        better = "larger" if q.sense > 0 else "smaller"
        lines.append(
            f"| {hand} | {label} | {k} | {q.name} ({q.unit}, {better} is better) | {budget} | "
            f"{fmt(runs['cma'])} | {fmt(runs['random'])} | {found(runs['cma'])}/"
            f"{found(runs['random'])} | {statistics.median(accepted['cma']):g}/"
            f"{statistics.median(accepted['random']):g} | {med} | {wins}/{seeds} |"
        )
    print(
        f"\n| hand | object | k | quality | budget | CMA-ES best per seed (seeds 0..{seeds - 1}) "
        "| random best per seed | seeds with a grasp, CMA-ES/random | force-closure candidates "
        "per run, median, CMA-ES/random | median margin | CMA-ES wins |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(lines), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=40)
    ap.add_argument("--budget", type=int, default=60)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--restarts", type=int, default=1)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument(
        "--hands", nargs="+", default=["paradigmatic", "shadow"], help="rows of the table"
    )
    ap.add_argument("--speed-only", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        grasp_path = Path(d) / "hand.toml"
        grasp_path.write_text(GRASP)
        if not args.table_only:
            part1(grasp_path, args.evals)
        if not args.speed_only:
            part2(args.budget, args.seeds, args.restarts, tuple(args.hands))


if __name__ == "__main__":
    main()
