"""Whole planner runs of this tree against another checkout's, in turn (paired).

    python benchmarks/bench_plan_runs_paired.py OTHER_SRC [--budget 4800] [--rounds 3] [--workers 2]

``OTHER_SRC`` is the other checkout's ``src`` directory (with its compiled extensions built in
place). Each round runs one seeded ``plan_grasps`` (paradigmatic hand, 35 mm sphere, k = 2,
barrier, 8 restarts, seed 0) per tree in a fresh subprocess, the trees alternating, first in
process and then on a Dask cluster of ``--workers`` single-threaded workers (each tree's own
cluster, ``plan.search.dask_client``, started and warmed outside the timing), and prints per
pair: the search's rate (``PlanResult.seconds``), the whole call's rate and the processor time
of the process that called ``plan_grasps`` (on Dask: the driver's alone), with this tree's
ratio to the other's, and whether both found the same best quality. On the shared machine the
processor times are the steadier figure; the wall-clock rates move with the other jobs' load.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
TEMPLATE = HERE / "examples" / "grasps" / "plan_paradigmatic.toml"

CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path

if __name__ == "__main__":
    template, budget, workers = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    from synergrasp.plan import plan_grasps
    from synergrasp.plan.search import dask_client

    run = lambda b, out, client: plan_grasps(
        template, "sphere:r=0.035", 2, "barrier", b, 0, out, restarts=8, n_best=5, client=client
    )
    client = own = None
    with tempfile.TemporaryDirectory() as d:
        if workers:
            client, own = dask_client(workers, None)
            run(64, Path(d) / "warm", client)  # the workers' imports
        t0, c0 = time.perf_counter(), time.process_time()
        r = run(budget, Path(d) / "run", client)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if client is not None:
        client.close()
        own.close()
    print(json.dumps({"search": budget / r.seconds, "call": budget / wall, "cpu": cpu,
                      "best": r.best_quality}))
"""


def child(src: Path, budget: int, workers: int) -> dict:
    """One run in a fresh interpreter importing synergrasp from ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(TEMPLATE), str(budget), str(workers)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src", type=Path)
    ap.add_argument("--budget", type=int, default=4800)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    mine = HERE / "src"
    print(f"[load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}]")
    for rnd in range(args.rounds):
        for workers in (0, args.workers):
            where = f"{workers} Dask workers" if workers else "in process"
            other = child(args.other_src, args.budget, workers)
            this = child(mine, args.budget, workers)
            print(
                f"round {rnd}, {where}: search {this['search']:7.1f} /s  baseline "
                f"{other['search']:7.1f} /s  ratio {this['search'] / other['search']:5.2f};  whole "
                f"call {this['call']:7.1f} /s  baseline {other['call']:7.1f} /s  ratio "
                f"{this['call'] / other['call']:5.2f};  processor time of the caller "
                f"{this['cpu']:6.2f} s  baseline {other['cpu']:6.2f} s  ratio "
                f"{other['cpu'] / this['cpu']:5.2f};  same best quality: "
                f"{this['best'] == other['best']}",
                flush=True,
            )
    print(f"[load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}]")


if __name__ == "__main__":
    main()
