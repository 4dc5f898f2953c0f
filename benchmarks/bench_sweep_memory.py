"""Peak memory of a sweep: 32,767 problems vs 1,048,544 (issue 10: bounded memory).

Each sweep runs in a child process; its peak resident set size is the child's own
``ru_maxrss`` (``os.wait4``). Two ways are measured in the same run:

- new: ``synergrasp sweep SWEEP --out DIR --no-progress``, the command as it is (results written
  chunk by chunk, the summary streamed over the chunk files);
- old: the former command, ``run_sweep`` and then the whole dataset read into pandas
  (``read_results``) for an in-memory groupby summary.

Sweeps: every non-empty subset of the 15 Santello synergies (32,767) x 1 cost, and the same x 4
costs x 8 values of f_min (1,048,544 problems), chunks of 4,096. The default grasp is the
precision grasp with only its thumb contact (c = 3, rank G = 3: every problem is decided
structurally, without a cone program), so that a million problems take minutes, not an hour; the
runner, the Parquet writes and the summary, which are what memory depends on, are the same as
for any grasp. ``--grasp examples/grasps/power_six_contacts.toml`` measures the power grasp
(every program solved; about 20 times slower).

Run: ``PYTHONPATH=src python benchmarks/bench_sweep_memory.py [--grasp FILE] [--skip-old]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

OLD = """
import sys
from synergrasp.sweep import load_sweep, read_results, run_sweep

sweep = load_sweep(sys.argv[1])
rep = run_sweep(sweep, sys.argv[2], progress=False)
df = read_results(rep.out)
rows = []
for (cost, s), grp in df.groupby(["cost", "s"], sort=True):
    v = grp["value"].dropna()
    rows.append((cost, s, len(grp), (grp["closure"] == "force_closure").mean(),
                 v.min() if len(v) else None, v.median() if len(v) else None))
print(len(df), len(rows))
"""


def _one_contact_grasp(tmp: Path) -> Path:
    import tomli_w

    doc = tomllib.loads((ROOT / "examples" / "grasps" / "precision_sphere.toml").read_text())
    doc["name"] = "thumb_only"
    doc["contacts"] = doc["contacts"][:1]
    path = tmp / "grasp.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


#: The axes of the two sweeps (besides every subset of the 15 synergies).
AXES = {
    False: 'costs = ["f2"]',
    True: 'costs = ["f2", "finf", "tau2", "eta2"]\nf_min = [0.1, 0.2, 0.3, 0.5, 1.0, 1.5, 2.0, 3.0]',
}


def _sweep_file(tmp: Path, name: str, large: bool) -> Path:
    text = (
        f'name = "{name}"\ngrasp = "grasp.toml"\nchunk_size = 4096\n[subsets]\nmode = "all"\n'
        f"[axes]\n{AXES[large]}\n"
    )
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


def _peak_rss(argv: list[str], env: dict) -> tuple[float, float, str]:
    """Peak RSS (MB) and wall time (s) of the child running ``argv``, and its stdout tail."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        p = subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode(errors="replace")
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({p.returncode}):\n{text[-3000:]}")
    return usage.ru_maxrss / 1024.0, time.perf_counter() - t0, text  # Linux: ru_maxrss in KiB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grasp", help="grasp file (default: the precision grasp, thumb only)")
    ap.add_argument("--skip-old", action="store_true", help="measure the new command only")
    args = ap.parse_args()
    env = dict(
        os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")
    )
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.grasp:
            shutil.copy(args.grasp, tmp / "grasp.toml")
        else:
            _one_contact_grasp(tmp)
        for name, large in (("small", False), ("large", True)):
            path = _sweep_file(tmp, name, large)
            new_rss, new_t, text = _peak_rss(
                [
                    sys.executable,
                    "-m",
                    "synergrasp",
                    "sweep",
                    str(path),
                    "--out",
                    str(tmp / f"{name}-new"),
                    "--no-progress",
                ],
                env,
            )
            n = int(text.split(" problems in ", 1)[0].rsplit(" ", 1)[-1])
            old_rss = old_t = float("nan")
            if not args.skip_old:
                old_rss, old_t, _ = _peak_rss(
                    [sys.executable, "-c", OLD, str(path), str(tmp / f"{name}-old")], env
                )
            shutil.rmtree(tmp / f"{name}-new", ignore_errors=True)
            shutil.rmtree(tmp / f"{name}-old", ignore_errors=True)
            rows.append((n, new_rss, new_t, old_rss, old_t))
            print(
                f"  measured {n:,} problems: new {new_rss:.0f} MB ({new_t:.0f} s), "
                f"old {old_rss:.0f} MB ({old_t:.0f} s)",
                flush=True,
            )
    print(f"\ngrasp: {args.grasp or 'precision_sphere, thumb contact only'}; chunks of 4,096")
    print(f"{'problems':>10} {'new peak RSS':>13} {'old peak RSS':>13} {'old / new':>10}")
    for n, new_rss, _, old_rss, _ in rows:
        print(f"{n:>10,} {new_rss:>10.0f} MB {old_rss:>10.0f} MB {old_rss / new_rss:>10.2f}")
    (n1, a1, _, b1, _), (n2, a2, _, b2, _) = rows
    ratio = a2 / a1
    print(
        f"\n{n2:,} vs {n1:,} problems: new {ratio:.3f} (within 20%: "
        f"{'yes' if abs(ratio - 1) <= 0.2 else 'NO'}), old {b2 / b1:.3f}"
    )


if __name__ == "__main__":
    main()
