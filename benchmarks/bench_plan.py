"""Benchmark the grasp planner: evaluations per second, where the time goes, CMA-ES vs random.

    python benchmarks/bench_plan.py [--evals 40] [--budget 60] [--seeds 3] [--table-only | --speed-only]

Part 1 times ``--evals`` random candidates on the paradigmatic hand with a 35 mm sphere through
the pipeline (close, model, closure, quality), in generations of CMA-ES's population size
(``evaluate_batch``: the generation's closings side by side), and each stage on its own; the
baseline beside it is the previous pipeline measured in the same run on the first
``--old-evals`` candidates (the fixed-step closing, ``close_hand(method="steps")``, one
candidate at a time, then the same analysis), with the ratio, whether both made the same
decisions, the forward kinematics' share of the closing, and the issue's target of 1,000
evaluations per second; then ``--together`` and twice as many generations per batch
(``evaluate_generations``, as independent restarts' generations are evaluated) against the
same generations one at a time, the compiled closing against the numpy lockstep on a sphere,
a cylinder and a box (:func:`compiled_vs_lockstep`), and ``--processes`` worker processes each evaluating its
share in batches of ``--together`` generations against one such process (the machine's two
cores; the planner's in-process search uses one). Part 2 runs CMA-ES and random search at the same
budget over several seeds for a sphere, a cylinder and a box (k = 2 synergies, quality barrier)
on the paradigmatic hand and a cylinder on the Shadow hand (k = 4, quality f2; ``--hands``
picks the rows) and prints the table of docs/concepts/planning.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from synergrasp.errors import InputError
from synergrasp.forces.closure import force_closure
from synergrasp.model.hand import Hand
from synergrasp.objects import close_hand, links
from synergrasp.plan import plan_grasps
from synergrasp.plan.evaluate import close_generation, evaluate_batch, evaluate_generations
from synergrasp.plan.planner import make_problem
from synergrasp.plan.search import popsize

#: The planner's template grasp file (examples/grasps/plan_paradigmatic.toml).
TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
GRASP = TEMPLATE.read_text()
OBJECTS = {
    "sphere r 35 mm": "sphere:r=0.035",
    "cylinder r 20 mm, l 100 mm, across the palm": "cylinder:r=0.02,l=0.10,axis=1x0x0",
    "box 40 mm cube": "box:size=0.04x0.04x0.04",
}
TARGET = 1000.0


def closing_args(problem, u):
    """The closing of candidate u: (object, pre-shape)."""
    dec = problem.space.decode(u)
    return problem.placed_object(dec.dp, dec.omega), problem.pre_shape(dec.sigma)


def old_pipeline(problem, U):
    """The previous pipeline, candidate by candidate: the fixed-step closing (method="steps")
    then the analysis; returns the evaluations and the closing's share of the time (s)."""
    evs, t_close, postures = [], 0.0, []
    for u in U:
        obj, x0 = closing_args(problem, u)
        t0 = time.perf_counter()
        try:
            cl = close_hand(
                problem.template.hand,
                problem.shapes,
                obj,
                x0,
                problem.closing_direction(),
                problem.tolerance,
                problem.contact_type,
                step=problem.step,
                method="steps",
            )
            postures.append(cl.evaluations)
        except InputError as exc:
            cl = exc
        t1 = time.perf_counter()
        t_close += t1 - t0
        evs.append(problem.analyse(u, obj, cl, t1 - t0))
    return evs, t_close, float(np.mean(postures)) if postures else float("nan")


def new_closing(problem, U):
    """The batched closing of a generation U (close_many, as evaluate_batch runs it)."""
    return close_generation(problem, U)[1]


def analysis_times(problem, evs):
    """Per-stage wall times (s) of model, closure and quality for the closed grasps of evs."""
    t = {"model": 0.0, "closure": 0.0, "quality": 0.0}
    grasps = [ev.grasp for ev in evs if ev.grasp is not None]
    for g in grasps:
        g = replace(g)
        t0 = time.perf_counter()
        g.internal_forces(first=problem.k)
        t1 = time.perf_counter()
        fc = force_closure(g, first=problem.k, cache=problem._cache)
        t2 = time.perf_counter()
        if fc.is_force_closure:
            problem.quality.score(g, problem.k, fc, problem._cache)
        t3 = time.perf_counter()
        t["model"] += t1 - t0
        t["closure"] += t2 - t1
        t["quality"] += t3 - t2
    return t, len(grasps)


def batched_times(problem, evs, pop):
    """Per-stage wall times (s) of the batched analysis (:mod:`synergrasp.plan.analysis`) of
    the same closed grasps, a generation (``pop`` candidates' grasps) per call: stacked model,
    batched closure, then the quality of the force-closure ones (the barrier's Newton stacked,
    :mod:`synergrasp.plan.barrier_batch`)."""
    from synergrasp.plan.analysis import generation_closures, generation_problems
    from synergrasp.plan.barrier_batch import generation_barriers
    from synergrasp.plan.quality import _barrier

    t = {"model": 0.0, "closure": 0.0, "quality": 0.0}
    grasps = [ev.grasp for ev in evs if ev.grasp is not None]
    for i in range(0, len(grasps), pop):
        gen = [replace(g) for g in grasps[i : i + pop]]
        t0 = time.perf_counter()
        fps = generation_problems(gen, problem.k)
        t1 = time.perf_counter()
        closures = generation_closures(fps, problem._cache)
        t2 = time.perf_counter()
        fc = [j for j, c in enumerate(closures) if c.is_force_closure]
        scores = [None] * len(fc)
        if problem.quality.score is _barrier:  # stacked Newton (plan.barrier_batch)
            scores = generation_barriers([fps[j] for j in fc], problem._cache)
        for j, sc in zip(fc, scores, strict=True):
            if sc is None:
                extra = {"problem": fps[j]} if problem.quality.takes_problem else {}
                problem.quality.score(gen[j], problem.k, closures[j], problem._cache, **extra)
        t3 = time.perf_counter()
        t["model"] += t1 - t0
        t["closure"] += t2 - t1
        t["quality"] += t3 - t2
    return t


class _Timed:
    """Wraps the closing's batched link poses (engineer model's Hand.link_poses_batch where
    merged, a per-posture loop here) to time the forward kinematics inside the closing."""

    def __init__(self):
        self.seconds, self.postures, self.inner = 0.0, 0, links.link_poses_batch

    def __call__(self, hand, X):
        t0 = time.perf_counter()
        out = self.inner(hand, X)
        self.seconds += time.perf_counter() - t0
        self.postures += len(X)
        return out


def load() -> str:
    """The machine's load averages (1, 5, 15 min): the benchmark shares it."""
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def batched_generations(problem, gens, per: int):
    """Wall times (s) of ``gens`` evaluated ``per`` generations together
    (:func:`evaluate_generations`, as independent restarts' generations can be) and one at a
    time (:func:`evaluate_batch`), group by group in turn (so that a change of the shared
    machine's load hits both), and of the closing alone of each group together."""
    groups = [gens[i : i + per] for i in range(0, len(gens), per)]
    evs, full, alone, close = [], 0.0, 0.0, 0.0
    for grp in groups:
        t0 = time.perf_counter()
        evs += [ev for gen in evaluate_generations(problem, grp) for ev in gen]
        t1 = time.perf_counter()
        for G in grp:
            evaluate_batch(problem, G)
        t2 = time.perf_counter()
        close_generation(problem, np.concatenate(grp))
        full, alone, close = full + t1 - t0, alone + t2 - t1, close + time.perf_counter() - t2
    return evs, full, alone, close


def compiled_vs_lockstep(grasp_path: Path, n: int, size: int = 64) -> None:
    """The compiled closing (``objects._closing``, :mod:`synergrasp.objects.closing_compiled`)
    against the numpy lockstep it replaces (``closing_compiled.ENABLED = False``), measured in
    turn batch by batch on ``n`` random candidates per object in batches of ``size``; both
    closings' decisions compared (status, touched links, stops, sign; postures bit for bit)."""
    from synergrasp.objects import closing_compiled

    for label, spec in OBJECTS.items():
        problem, _, _ = make_problem(grasp_path, spec, 2, "barrier")
        U = np.random.default_rng(0).uniform(-1, 1, (n, problem.space.dim))
        close_generation(problem, U[:size])  # warm
        t_c = t_l = 0.0
        same = 0
        for i in range(0, n, size):
            t0 = time.perf_counter()
            a = close_generation(problem, U[i : i + size])[1]
            t1 = time.perf_counter()
            closing_compiled.ENABLED = False
            try:
                b = close_generation(problem, U[i : i + size])[1]
            finally:
                closing_compiled.ENABLED = True
            t_c, t_l = t_c + t1 - t0, t_l + time.perf_counter() - t1
            for x, y in zip(a, b, strict=True):
                if isinstance(x, InputError) or isinstance(y, InputError):
                    same += str(x) == str(y)
                    continue
                same += (x.touched, x.stopped_by, x.sign) == (y.touched, y.stopped_by, y.sign) and (
                    np.array_equal(x.posture, y.posture) and np.array_equal(x.opened, y.opened)
                )
        c_ms, l_ms = t_c / n * 1e3, t_l / n * 1e3
        print(
            f"    compiled closing, {label[:14]:<14} {c_ms:7.3f} ms/candidate  baseline (numpy "
            f"lockstep) {l_ms:7.3f} ms  ratio {l_ms / c_ms:6.2f}   same decisions and postures "
            f"(bit for bit): {same}/{n}"
        )
        t_c = t_l = 0.0
        for i in range(0, n, size):  # the full evaluation with each closing, in turn
            t0 = time.perf_counter()
            evaluate_batch(problem, U[i : i + size])
            t1 = time.perf_counter()
            closing_compiled.ENABLED = False
            try:
                evaluate_batch(problem, U[i : i + size])
            finally:
                closing_compiled.ENABLED = True
            t_c, t_l = t_c + t1 - t0, t_l + time.perf_counter() - t1
        print(
            f"      full evaluation in batches of {size} {n / t_c:8.1f} /s  baseline (the numpy "
            f"lockstep's closing) {n / t_l:8.1f} /s  ratio {t_l / t_c:5.2f}"
        )


def _worker(args):
    """One process's share of :func:`two_processes`: the wall-clock start and end (s,
    ``time.time``) of evaluating its candidates in batches (the problem built and warmed
    first, outside the timing)."""
    grasp_path, U, size, start_at = args
    problem, _, _ = make_problem(grasp_path, OBJECTS["sphere r 35 mm"], 2, "barrier")
    evaluate_batch(problem, U[:8])  # warm: imports, solver caches
    while time.time() < start_at:  # the processes start together
        time.sleep(0.001)
    t0 = time.time()
    for i in range(0, len(U), size):
        evaluate_batch(problem, U[i : i + size])
    return t0, time.time()


def two_processes(grasp_path: Path, U, size: int, processes: int):
    """Evaluations per second of ``U`` split over ``processes`` worker processes (each its
    share in batches of ``size``; wall time from the first start to the last end), and of one
    such process evaluating all of ``U`` (the baseline), in turn."""
    import multiprocessing as mp

    parts = np.array_split(U, processes)
    with mp.get_context("spawn").Pool(processes) as pool:
        pool.map(_worker, [(grasp_path, U[:16], size, 0.0)] * processes)  # imports
        go = time.time() + 2.0  # after every worker has built its problem
        spans = pool.map(_worker, [(grasp_path, P, size, go) for P in parts])
        t0, t1 = pool.apply(_worker, ((grasp_path, U, size, 0.0),))
    wall = max(b for _, b in spans) - min(a for a, _ in spans)
    return len(U) / wall, len(U) / (t1 - t0)


def part1(
    grasp_path: Path,
    n: int,
    n_old: int,
    together: int = 8,
    processes: int = 2,
    run_budget: int = 1600,
) -> None:
    print(f"[{load()}]")
    problem, _, _ = make_problem(grasp_path, OBJECTS["sphere r 35 mm"], 2, "barrier")
    pop = popsize(problem.space.dim)
    rng = np.random.default_rng(0)
    U = rng.uniform(-1, 1, (n, problem.space.dim))
    gens = [U[i : i + pop] for i in range(0, n, pop)]
    evaluate_batch(problem, gens[0])  # warm: imports, solver caches
    evs, full, per_candidate = [], 0.0, 0.0
    for G in gens:  # in turn, generation by generation: the load's changes hit both
        t0 = time.perf_counter()
        evs += evaluate_batch(problem, G)
        t1 = time.perf_counter()  # the same closings, each closed grasp analysed on its own
        objs, cls = close_generation(problem, G)
        for u, obj, cl in zip(G, objs, cls, strict=True):
            problem.analyse(u, obj, cl, 0.0)
        full, per_candidate = full + t1 - t0, per_candidate + time.perf_counter() - t1
    timed = _Timed()
    links.link_poses_batch = timed
    try:
        t0 = time.perf_counter()
        closings = [c for G in gens for c in new_closing(problem, G)]
        close = time.perf_counter() - t0
    finally:
        links.link_poses_batch = timed.inner
    old_evs, old_close, old_postures = old_pipeline(problem, U[:n_old])
    old_full = sum(ev.seconds for ev in old_evs)
    same = sum(
        (a.status, a.touched) == (b.status, b.touched)
        and (a.posture is None or np.allclose(a.posture, b.posture, rtol=0, atol=1e-12))
        for a, b in zip(old_evs, evs, strict=False)
    )
    stages, n_grasps = analysis_times(problem, evs)
    rate, old_rate = n / full, n_old / old_full
    fk = "Hand.link_poses_batch" if hasattr(Hand, "link_poses_batch") else "a loop of link_poses"
    print(
        f"pipeline on the paradigmatic hand, sphere r 35 mm, k = 2, quality barrier, {n} random"
        f" candidates in generations of {pop} (CMA-ES's population); baseline: the previous"
        f" pipeline (fixed-step closing, one candidate at a time) on the first {n_old}:"
    )
    print(
        f"  full evaluation   {rate:10.1f} /s  baseline {old_rate:8.2f} /s  ratio {rate / old_rate:7.1f}"
        f"   ({full / n * 1e3:.2f} ms each)"
    )
    print(
        f"  full evaluation   {rate:10.1f} /s  baseline {n / per_candidate:8.2f} /s  ratio "
        f"{per_candidate / full:7.2f}   (baseline: the batched closing, then each closed grasp "
        "analysed on its own, PlanProblem.analyse)"
    )
    c_ms, old_c_ms = close / n * 1e3, old_close / n_old * 1e3
    print(
        f"  closing alone     {c_ms:8.3f} ms/candidate  baseline {old_c_ms:8.2f} ms  ratio "
        f"{old_c_ms / c_ms:7.1f}   ({n / close:.0f} closings/s)"
    )
    fk_ms = timed.seconds / n * 1e3
    print(
        f"    of which forward kinematics ({fk}): {fk_ms:.3f} ms/candidate, "
        f"{timed.postures / n:.1f} postures/candidate (baseline {old_postures:.1f}), "
        f"{timed.postures / timed.seconds:,.0f} postures/s; the closing's own work "
        f"{c_ms - fk_ms:.3f} ms/candidate"
    )
    batched = batched_times(problem, evs, pop)
    per = lambda v: v / max(n_grasps, 1) * 1e3  # noqa: E731
    print(
        f"  analysis of the {n_grasps} closed grasps, batched a generation at a time "
        "(plan.analysis); baseline: one Grasp model and Clarabel closure per candidate:"
    )
    for k, v in stages.items():
        b = batched[k]
        print(
            f"    {k:<8} {per(b):8.3f} ms per closed grasp  baseline {per(v):8.3f} ms  "
            f"ratio {v / b:6.2f}"
        )
    ana, bana = sum(stages.values()), sum(batched.values())
    if n_grasps:
        print(
            f"    analysis (model + closure + quality) {n_grasps / bana:8.1f} /s  baseline "
            f"{n_grasps / ana:8.1f} /s  ratio {ana / bana:6.2f}"
        )
    big_evs, big_full, alone, big_close = batched_generations(problem, gens, together)
    big_rate, alone_rate = n / big_full, n / alone
    print(
        f"  {together} generations evaluated together (evaluate_generations, batches of {together * pop}, "
        f"as {together} independent restarts' generations); baseline: generations of {pop} alone:"
    )
    print(
        f"    full evaluation {big_rate:10.1f} /s  baseline {alone_rate:8.1f} /s  ratio "
        f"{big_rate / alone_rate:6.2f}   (baseline measured in turn with it; against the "
        f"fixed-step baseline: ratio {big_rate / old_rate:.1f})"
    )
    print(
        f"    closing alone   {big_close / n * 1e3:8.3f} ms/candidate  baseline {c_ms:8.3f} ms  "
        f"ratio {c_ms / (big_close / n * 1e3):6.2f}"
    )
    print(
        f"  the closing in batches of {together * pop}, compiled (objects._closing, its forward "
        "kinematics inside it: the forward-kinematics line above counts only the final "
        "postures) against the numpy lockstep, on each object:"
    )
    compiled_vs_lockstep(grasp_path, n, together * pop)
    same_big = sum(
        (a.status, a.reason, a.touched) == (b.status, b.reason, b.touched)
        and (not a.ok or abs(a.quality - b.quality) <= 1e-9 * abs(a.quality))
        for a, b in zip(evs, big_evs, strict=True)
    )
    print(f"    same status, reason, touched links and quality (1e-9): {same_big}/{n} candidates")
    print(f"  same decisions as the previous pipeline: {same}/{min(n_old, n)} candidates")
    big2 = 2 * together
    _, full2, alone2, close2 = batched_generations(problem, gens, big2)
    print(
        f"  {big2} generations together (batches of {big2 * pop}): full evaluation "
        f"{n / full2:8.1f} /s  baseline (generations of {pop} alone) {n / alone2:8.1f} /s  "
        f"ratio {alone2 / full2:5.2f}; closing {close2 / n * 1e3:.3f} ms/candidate"
    )
    if processes > 1:
        rate_p, rate_1 = two_processes(grasp_path, U, pop * together, processes)
        print(
            f"  {processes} processes, each evaluating batches of {pop * together} (as "
            f"{processes} workers each given {together} restarts' generations would): "
            f"{rate_p:8.1f} /s  baseline one process {rate_1:8.1f} /s  ratio "
            f"{rate_p / rate_1:5.2f}"
        )
    if run_budget:
        two = rate_p / rate_1 if processes > 1 else float("nan")
        whole_runs(problem, run_budget, together, big_rate, pop, processes, two)
    print(
        f"  TARGET {TARGET:.0f} evaluations/s: generations of {pop} {rate:.1f} /s "
        f"({rate / TARGET:.3f}), batches of {together * pop} {big_rate:.1f} /s "
        f"({big_rate / TARGET:.3f}), batches of {big2 * pop} {n / full2:.1f} /s "
        f"({n / full2 / TARGET:.3f})"
    )
    statuses = {s: sum(ev.status == s for ev in evs) for s in sorted({ev.status for ev in evs})}
    print(
        f"  statuses: {statuses}; closings that failed: {sum(isinstance(c, InputError) for c in closings)}"
    )
    print(f"[{load()}]")


class _InlineWriter:
    """The baseline of :func:`whole_runs`: each round's file written, fsynced and renamed in
    the search loop instead of by the background
    :class:`~synergrasp.plan.store.GenerationWriter` (the search submits one table per round,
    so these are the same files; not the per-generation files of before the round files)."""

    def __init__(self, out):
        self.out = out

    def submit_tables(self, tables):
        from synergrasp.plan import store

        for r, g, table in tables:  # one round's table, under its round file's name
            store._write_table(table, self.out / "candidates" / store.round_name(r, g))

    def close(self):
        pass


def _run(budget: int, restarts: int, out: Path, client=None):
    """One whole seeded run (paradigmatic hand, 35 mm sphere, k = 2, barrier, seed 0)."""
    return plan_grasps(
        TEMPLATE, OBJECTS["sphere r 35 mm"], 2, "barrier", budget, 0, out,
        restarts=restarts, n_best=1, client=client,
    )  # fmt: skip


def _same_table(a, b) -> tuple[int, int]:
    """Candidates of two runs' tables with the same u, status, reason and quality (exactly:
    NaN where rejected), and the count."""
    same = (
        (np.stack(a["u"]) == np.stack(b["u"])).all(axis=1)
        & (a["status"].to_numpy() == b["status"].to_numpy())
        & (a["reason"].to_numpy() == b["reason"].to_numpy())
        & ((a["quality"] == b["quality"]) | (a["quality"].isna() & b["quality"].isna())).to_numpy()
    )
    return int(same.sum()), len(a)


def replayed_evaluation(problem, df) -> tuple[float, float, int]:
    """Evaluations per second and per CPU second of a run's own candidates (its table ``df``)
    evaluated alone, in the run's batches (generation g of every restart together, as the
    in-process search evaluates them: :func:`evaluate_generations`), and how many got the
    table's status and quality exactly."""
    same, t, cpu = 0, 0.0, 0.0
    for _, gen in df.groupby("generation", sort=True):
        parts = [part for _, part in gen.groupby("restart", sort=True)]
        Us = [np.stack(part["u"]) for part in parts]
        t0, c0 = time.perf_counter(), time.process_time()
        evs = evaluate_generations(problem, Us)
        t, cpu = t + time.perf_counter() - t0, cpu + time.process_time() - c0
        for part, gen_evs in zip(parts, evs, strict=True):
            for (_, row), ev in zip(part.iterrows(), gen_evs, strict=True):
                q = row["quality"]
                same += ev.status == row["status"] and (
                    ev.quality == q or (np.isnan(q) and np.isnan(ev.quality))
                )
    return len(df) / t, len(df) / cpu, same


def _timed_run(budget: int, restarts: int, out: Path, client=None):
    """:func:`_run` and the processor time of this process over the whole call (s)."""
    c0 = time.process_time()
    r = _run(budget, restarts, out, client)
    return r, time.process_time() - c0


def whole_runs(
    problem, budget, together, batch_rate, pop, workers, two_processes_ratio, reps: int = 2
):
    """Whole ``plan_grasps`` runs (paradigmatic hand, 35 mm sphere, k = 2, barrier, seed 0,
    ``together`` restarts; the search's time, ``PlanResult.seconds``: asks, evaluations, tells
    and the candidate files; the set-up and the ranking beside it), ``reps`` times in turn: in
    this process, the same run's candidates evaluated alone in its own batches right after
    it (the pair's ratio: the run's bookkeeping, at the load of the moment), and on a
    LocalCluster of ``workers`` single-threaded workers (started outside the timing); then
    once with the files written in the search loop. Also against the evaluation alone in
    batches of ``together`` generations measured earlier (``batch_rate``)."""
    from dask.distributed import Client

    from synergrasp.plan import search
    from synergrasp.plan.cluster import local_cluster

    runs, pairs, cpu, dask_runs = [], [], [], []
    with contextlib.ExitStack() as stack:
        d = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        client = None
        if workers > 1:
            cluster = stack.enter_context(local_cluster(workers))
            client = stack.enter_context(Client(cluster))
            _run(8 * together, together, d / "warm", client)  # the workers' imports
        for i in range(reps):
            r, c = _timed_run(budget, together, d / f"a{i}")
            table = r.candidates()
            replay, replay_cpu, same = replayed_evaluation(problem, table)
            runs.append(r)
            pairs.append((budget / r.seconds, replay, same))
            cpu.append((budget / c, replay_cpu))
            if client is not None:
                dask_runs.append(_run(budget, together, d / f"d{i}", client))
        store_writer = search.GenerationWriter
        search.GenerationWriter = _InlineWriter
        try:
            inline = _run(budget, together, d / "inline")
        finally:
            search.GenerationWriter = store_writer
        tables = {"in process": table}
        if dask_runs:
            tables["dask"] = dask_runs[-1].candidates()
            more = 2 * together  # restarts: batches of `pop * together` on each of 2 workers
            wide = (
                _run(budget, more, d / "wide-a"),
                _run(budget, more, d / "wide-d", client),
            )
    rates = [p[0] for p in pairs]
    b = max(rates)
    qualities = {r.best_quality for r in [*runs, *dask_runs, inline]}
    print(
        f"  whole plan_grasps runs (budget {budget}, {together} restarts, seed 0; the search's "
        f"time, PlanResult.seconds; set-up {runs[-1].setup_seconds:.2f} s and ranking "
        f"{runs[-1].rank_seconds:.2f} s beside it; best quality "
        f"{', '.join(map(repr, qualities))}):"
    )
    for (rate, replay, same), (c_run, c_replay) in zip(pairs, cpu, strict=True):
        print(
            f"    in process       {rate:8.1f} /s  baseline: the run's own candidates evaluated "
            f"alone in its batches right after it {replay:8.1f} /s  ratio {rate / replay:5.2f}"
            f"   (per CPU second, the whole call: {c_run:.1f} against {c_replay:.1f}, "
            f"{c_run / c_replay:.2f}; same status and quality exactly: {same}/{budget})"
        )
    print(
        f"    in process       {b:8.1f} /s  baseline: the evaluation alone in batches of "
        f"{together * pop} (random candidates, above) {batch_rate:8.1f} /s  ratio "
        f"{b / batch_rate:5.2f}   (best of {', '.join(f'{v:.1f}' for v in rates)})"
    )
    slow = budget / inline.seconds
    print(
        f"    in process       {b:8.1f} /s  baseline: the round files written in the search loop "
        f"{slow:8.1f} /s  ratio {b / slow:5.2f}"
    )
    if dask_runs:
        drates = [budget / r.seconds for r in dask_runs]
        dk = max(drates)
        same, n = _same_table(tables["dask"], tables["in process"])
        groups = min(together, workers)
        print(
            f"    {workers} Dask workers   {dk:8.1f} /s  baseline: in process {b:8.1f} /s  ratio "
            f"{dk / b:5.2f}   (best of {', '.join(f'{v:.1f}' for v in drates)}; {groups} groups "
            f"of {together // groups} restarts: batches of {together // groups * pop}; the "
            f"evaluation alone in {workers} processes against one, above: "
            f"{two_processes_ratio:.2f}; the in-process table's u, status, reason and quality "
            f"exactly: {same}/{n})"
        )
        wa, wd = (budget / r.seconds for r in wide)
        print(
            f"    {workers} Dask workers   {wd:8.1f} /s  baseline: in process {wa:8.1f} /s  ratio "
            f"{wd / wa:5.2f}   (both with {2 * together} restarts: batches of "
            f"{2 * together * pop} in process, {together * pop} on each worker; one run each)"
        )
    print(
        f"  TARGET {TARGET:.0f} evaluations/s, whole runs: in process {b:.1f} /s "
        f"({b / TARGET:.3f})"
        + (f", {workers} Dask workers {dk:.1f} /s ({dk / TARGET:.3f})" if dask_runs else "")
    )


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


def part2(budget: int, seeds: int, restarts: int, hands: tuple[str, ...], shadow_k: int) -> None:
    """The table of docs/concepts/planning.md: best quality per seed, CMA-ES against random."""
    import datetime
    import os
    import sys

    from synergrasp.plan.quality import get_quality

    started = datetime.datetime.now(datetime.UTC)
    load0 = os.getloadavg()
    lines = []
    for hand, template, label, spec, k, quality in ROWS:
        if hand.lower() not in hands:
            continue
        k = shadow_k if hand == "Shadow" else k
        print(f"  {hand}, {label}, k = {k}, {quality}, budget {budget}:", flush=True)
        runs, accepted = {}, {}
        for m in ("cma", "random"):
            runs[m], accepted[m] = best_per_seed(
                template, spec, k, quality, budget, seeds, restarts, m
            )
        q = get_quality(quality)
        wins, margins = compare(runs["cma"], runs["random"], q.sense)
        fmt = lambda v: ", ".join("none" if np.isnan(x) else f"{x:.4g}" for x in v)  # noqa: E731
        med = (
            f"{statistics.median(margins):.2f} ({min(margins):.2f} to {max(margins):.2f})"
            if margins
            else "-"
        )
        found = lambda v: sum(not np.isnan(x) for x in v)  # noqa: E731
        better = "larger" if q.sense > 0 else "smaller"
        lines.append(
            f"| {hand} | {label} | {k} | {q.name} ({q.unit}, {better} is better) | {budget} | "
            f"{fmt(runs['cma'])} | {fmt(runs['random'])} | {found(runs['cma'])}/"
            f"{found(runs['random'])} | {statistics.median(accepted['cma']):g}/"
            f"{statistics.median(accepted['random']):g} | {med} | {wins}/{seeds} |"
        )
    load1 = os.getloadavg()
    print(
        f"\n{' '.join(['python', *sys.argv])}\nstarted {started:%Y-%m-%d %H:%M} UTC, "
        f"{(datetime.datetime.now(datetime.UTC) - started).total_seconds() / 60:.1f} min; "
        f"load average (1, 5, 15 min) {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} at the start, "
        f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} at the end"
    )
    print(
        f"\n| hand | object | k | quality | budget | CMA-ES best per seed (seeds 0..{seeds - 1}) "
        "| random best per seed | seeds with a grasp, CMA-ES/random | force-closure candidates "
        "per run, median, CMA-ES/random | margin, median (range) | CMA-ES wins |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(lines), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=200)
    ap.add_argument("--old-evals", type=int, default=30)
    ap.add_argument("--budget", type=int, default=60)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--restarts", type=int, default=1)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument(
        "--hands", nargs="+", default=["paradigmatic", "shadow"], help="rows of the table"
    )
    ap.add_argument("--speed-only", action="store_true")
    ap.add_argument(
        "--together", type=int, default=8, help="generations per batch (evaluate_generations)"
    )
    ap.add_argument(
        "--processes", type=int, default=2, help="worker processes for the machine's figure"
    )
    ap.add_argument(
        "--run-budget",
        type=int,
        default=4800,
        help="budget of the whole plan_grasps runs timed (0: none)",
    )
    ap.add_argument(
        "--shadow-k", type=int, default=4, help="synergies k of the Shadow row (default 4)"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        grasp_path = Path(d) / "hand.toml"
        grasp_path.write_text(GRASP)
        if not args.table_only:
            part1(
                grasp_path,
                args.evals,
                args.old_evals,
                args.together,
                args.processes,
                args.run_budget,
            )
        if not args.speed_only:
            part2(args.budget, args.seeds, args.restarts, tuple(args.hands), args.shadow_k)


if __name__ == "__main__":
    main()
