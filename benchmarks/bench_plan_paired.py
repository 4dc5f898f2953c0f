"""Candidate evaluations per second of this tree against another tree's, paired in one process.

    python benchmarks/bench_plan_paired.py OTHER_SRC [--evals 1280] [--sizes 8 64 128]

``OTHER_SRC`` is the ``src`` directory of another checkout of synergrasp (e.g. main's, its C
extensions built in place); its package is copied under another name and imported beside this
tree's, so both evaluate the same seeded random candidates (paradigmatic hand, 35 mm sphere,
k = 2, barrier) batch by batch in turn, the order alternating: a change of the shared
machine's load hits both alike. Printed per batch size: evaluations per CPU second
(``time.process_time``) of the full evaluation (``evaluate_batch``) and of the closing alone
(``close_generation``), this tree against the other (the baseline), the ratio, the wall-time
ratio, and whether both trees made the same decisions (status, reason, touched links; quality
to 1e-12).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_plan import GRASP, OBJECTS  # noqa: E402


def trees(other_src: Path, tmp: Path) -> dict:
    """``{"other": module prefix, "this": "synergrasp"}`` with the other tree importable."""
    shutil.copytree(other_src / "synergrasp", tmp / "synergrasp_other")
    sys.path.insert(0, str(tmp))
    return {"this": "synergrasp", "other": "synergrasp_other"}


def problems(pkgs: dict, grasp_path: Path) -> dict:
    out = {}
    for key, pkg in pkgs.items():
        planner = importlib.import_module(pkg + ".plan.planner")
        ev = importlib.import_module(pkg + ".plan.evaluate")
        problem, _, _ = planner.make_problem(grasp_path, OBJECTS["sphere r 35 mm"], 2, "barrier")
        out[key] = (problem, ev.evaluate_batch, ev.close_generation)
    return out


def paired(runs: dict, U: np.ndarray, size: int, stage: int) -> dict:
    """CPU and wall seconds of each tree over ``U`` in batches of ``size`` (two passes, the
    order of the trees alternating batch by batch), and the last pass's evaluations."""
    cpu, wall, evs = dict.fromkeys(runs, 0.0), dict.fromkeys(runs, 0.0), {k: [] for k in runs}
    for rep in range(2):
        for i in range(0, len(U), size):
            keys = list(runs) if (i // size + rep) % 2 == 0 else list(runs)[::-1]
            for key in keys:
                problem, *fns = runs[key]
                t0, w0 = time.process_time(), time.perf_counter()
                out = fns[stage](problem, U[i : i + size])
                cpu[key] += time.process_time() - t0
                wall[key] += time.perf_counter() - w0
                if rep == 1 and stage == 0:
                    evs[key] += out
    return {"cpu": cpu, "wall": wall, "evs": evs}


def same(a, b) -> bool:
    return (a.status, a.reason, a.touched) == (b.status, b.reason, b.touched) and (
        not a.ok or abs(a.quality - b.quality) <= 1e-12 * abs(b.quality)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src", type=Path, help="the other checkout's src directory")
    ap.add_argument("--evals", type=int, default=1280)
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 64, 128])
    args = ap.parse_args()
    print(f"[load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}]")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        grasp_path = tmp / "hand.toml"
        grasp_path.write_text(GRASP)
        runs = problems(trees(args.other_src.resolve(), tmp), grasp_path)
        dim = runs["this"][0].space.dim
        U = np.random.default_rng(0).uniform(-1, 1, (args.evals, dim))
        for problem, evaluate, _ in runs.values():
            evaluate(problem, U[:64])  # warm: imports, solver caches
        n = 2 * args.evals
        print("| figure | this tree | other tree (baseline) | ratio | wall ratio |")
        print("|---|---|---|---|---|")
        for size in args.sizes:
            for stage, label in ((0, "full evaluations"), (1, "closings alone")):
                r = paired(runs, U, size, stage)
                a, b = n / r["cpu"]["this"], n / r["cpu"]["other"]
                wr = r["wall"]["other"] / r["wall"]["this"]
                print(
                    f"| {label} per CPU second, batches of {size} | {a:.1f} | {b:.1f} | "
                    f"{a / b:.3f} | {wr:.3f} |"
                )
                if stage == 0:
                    ok = sum(map(same, r["evs"]["this"], r["evs"]["other"]))
                    print(
                        f"|   same decisions and qualities, batches of {size} | {ok}/{args.evals} | | | |"
                    )
    print(f"[load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}]")


if __name__ == "__main__":
    main()
