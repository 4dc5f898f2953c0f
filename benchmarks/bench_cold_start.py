"""Cold start of the batched path: what a new user meets in a fresh environment.

Each figure comes from a fresh interpreter (a subprocess) with an empty numba cache
(``NUMBA_CACHE_DIR``, for comparing with a build that still compiles at run time): nothing
compiled at run time can be reused. Bytecode is as an install leaves it (pip compiles it).
Printed beside each, its baseline measured in the same run:

- import: ``import synergrasp.forces.batch, synergrasp.sweep`` (what a sweep needs); baseline:
  the same import in a second fresh process;
- first call: the batched path (closure + ||f||_2, ``benchmarks/bench_sweep.py``'s ``batched``)
  on 64 synergy subsets of the power grasp, the process's first call of the compiled
  interior-point method; baseline: the same call again in that process;
- the all-subsets example sweep (``examples/sweep_power_all_subsets.toml``, 32,767 problems,
  ``run_sweep`` to Parquet, in-process), timed from the start of solving (after the imports and
  ``load_sweep``; the issue's cold-start target is 3 s); baselines: the same in a second process
  (warm), and the reused-Clarabel path for the same work (``bench_sweep.py``'s
  ``clarabel_loop`` on a random sample of ``--clarabel-sample`` subsets, extrapolated to 32,767);
- the same sweep through the CLI (``synergrasp sweep FILE --out DIR``), wall time of the whole
  command, cold and warm.

Run: ``python benchmarks/bench_cold_start.py`` (with the package installed, so that the compiled
method is built).
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
SWEEP = BENCH.parent / "examples" / "sweep_power_all_subsets.toml"

_FIRST_CALL = """
import time
t0 = time.perf_counter()
import synergrasp.forces.batch, synergrasp.sweep
t1 = time.perf_counter()
import itertools, sys
sys.path.insert(0, {bench!r})
from bench_sweep import batched, GRASP
subsets = [c for k in range(1, 16) for c in itertools.combinations(range(15), k)][:64]
t2 = time.perf_counter()
batched(GRASP, subsets)
t3 = time.perf_counter()
batched(GRASP, subsets)
t4 = time.perf_counter()
print(t1 - t0, t3 - t2, t4 - t3)
"""

_SWEEP = """
import time, sys
from pathlib import Path
from synergrasp.sweep import load_sweep, run_sweep
sweep = load_sweep({sweep!r})
t0 = time.perf_counter()
run_sweep(sweep, Path({out!r}), progress=False)
print(time.perf_counter() - t0)
"""


def _fresh(code: str, cache: str, python: str = sys.executable) -> list[float]:
    """Run ``code`` in a fresh interpreter with ``cache`` as its numba cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    r = subprocess.run([python, "-c", code], env=env, capture_output=True, text=True, check=True)
    return [float(v) for v in r.stdout.split()]


def _cli(cache: str, out: str, python: str = sys.executable) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t = time.perf_counter()
    subprocess.run(
        [python, "-m", "synergrasp", "sweep", str(SWEEP), "--out", out, "--no-progress"],
        env=env, capture_output=True, check=True,
    )  # fmt: skip
    return time.perf_counter() - t


def _load() -> str:
    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


def _row(name: str, t: float, base: float, base_name: str) -> None:
    print(f"{name:<44} {t:8.3f} s  {base_name:<34} {base:8.3f} s  {t / base:8.3g}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clarabel-sample", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--baseline-python",
        metavar="PY",
        help="an interpreter with another install of synergrasp (e.g. a checkout from before "
        "the C method, compiling with numba at run time): its cold figures as baselines",
    )
    args = ap.parse_args()
    sys.path.insert(0, str(BENCH))
    from bench_sweep import GRASP, clarabel_loop

    from synergrasp.forces.batch.ipm import available, get_num_threads

    print(f"compiled method built: {available()}; threads: {get_num_threads()}")
    print(f"load average at start (1, 5, 15 min): {_load()}")
    with tempfile.TemporaryDirectory() as tmp:
        caches = [os.path.join(tmp, f"cache{i}") for i in range(6)]
        for c in caches:
            os.mkdir(c)
        code = _FIRST_CALL.format(bench=str(BENCH))
        imp_cold, first_cold, second_cold = _fresh(code, caches[0])
        imp_warm, first_warm, _ = _fresh(code, caches[0])
        sweep_cold = _fresh(_SWEEP.format(sweep=str(SWEEP), out=f"{tmp}/o1"), caches[1])[0]
        sweep_warm = _fresh(_SWEEP.format(sweep=str(SWEEP), out=f"{tmp}/o2"), caches[1])[0]
        cli_cold = _cli(caches[2], f"{tmp}/o3")
        cli_warm = _cli(caches[2], f"{tmp}/o4")
        base = None
        if args.baseline_python:
            py = args.baseline_python
            imp_b, first_b, _ = _fresh(code, caches[3], py)
            sweep_b = _fresh(_SWEEP.format(sweep=str(SWEEP), out=f"{tmp}/o5"), caches[4], py)[0]
            base = (imp_b, first_b, sweep_b, _cli(caches[5], f"{tmp}/o6", py))
    subsets = [c for k in range(1, 16) for c in itertools.combinations(range(15), k)]
    N = len(subsets)
    rng = np.random.default_rng(args.seed)
    idx = np.sort(rng.choice(N, min(args.clarabel_sample, N), replace=False))
    t = time.perf_counter()
    clarabel_loop(GRASP, [subsets[i] for i in idx])
    t_clar = (time.perf_counter() - t) * N / idx.size

    print(f"{'figure (fresh process, empty caches)':<44} {'time':>10}  {'baseline':<34} "
          f"{'time':>10}  {'ratio':>8}")  # fmt: skip
    _row("import synergrasp.forces.batch + .sweep", imp_cold, imp_warm, "same, second process")
    _row("first call: batched, 64 subsets", first_cold, second_cold, "second call, same process")
    _row("  first call, second process", first_warm, second_cold, "second call, same process")
    _row("all-subsets sweep, from start of solving", sweep_cold, sweep_warm, "same, second process")
    _row(
        "all-subsets sweep, from start of solving",
        sweep_cold,
        t_clar,
        f"reused Clarabel (sample {idx.size})",
    )
    _row("synergrasp sweep (whole command)", cli_cold, cli_warm, "same, second process")
    print(
        f"TARGET (issue 13: <= 3 s from the start of solving, fresh process): {sweep_cold:.3f} s; "
        f"import {imp_cold:.3f} s reported separately"
    )
    if base is not None:
        print(f"baseline interpreter {args.baseline_python} (fresh processes, empty caches):")
        name = "baseline install, cold"
        _row("import synergrasp.forces.batch + .sweep", imp_cold, base[0], name)
        _row("first call: batched, 64 subsets", first_cold, base[1], name)
        _row("all-subsets sweep, from start of solving", sweep_cold, base[2], name)
        _row("synergrasp sweep (whole command)", cli_cold, base[3], name)
    print(f"load average at end (1, 5, 15 min): {_load()}")


if __name__ == "__main__":
    main()
