"""Run a sweep chunk by chunk into a Parquet dataset that survives being killed.

The output directory holds ``manifest.json`` (what the sweep is: its digest, the number of
problems and the chunk boundaries) and one ``chunk-NNNNNN.parquet`` per finished chunk. Each chunk
file is written to a hidden temporary file in the same directory, flushed to disk (fsync) and
renamed into place (``os.replace``, atomic), so a chunk file either exists complete or not at
all; temporaries left by a killed run start with a dot (Parquet readers skip them) and are
removed on the next start. ``resume=True`` checks the manifest's digest against the sweep (a
changed sweep or grasp file is refused) and runs only the missing chunks, so a run killed at any
moment loses nothing and duplicates nothing.

Chunks run in this process by default, on a ``dask.distributed`` LocalCluster of ``workers``
processes, or on a running Dask cluster (``scheduler`` address). Results come back to this
process, which alone writes files, so workers need no shared file system.
"""

from __future__ import annotations

import json
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..io.atomic import atomic_write_bytes
from ..io.sweep_file import Sweep
from .chunk import run_chunk

FORMAT = "synergrasp-sweep/1"
_CHUNK_RE = re.compile(r"^chunk-(\d{6})\.parquet$")


def chunk_name(i: int) -> str:
    """File name of chunk ``i`` in a sweep's output directory."""
    return f"chunk-{i:06d}.parquet"


def manifest_for(sweep: Sweep) -> dict:
    """What ``manifest.json`` holds: the sweep's name, digest and chunk boundaries (for resume)."""
    bounds = sweep.chunk_bounds()
    return {
        "format": FORMAT,
        "synergrasp": __version__,
        "name": sweep.spec.name,
        "digest": sweep.digest,
        "n_problems": int(sweep.n_problems),
        "n_chunks": int(bounds.size - 1),
        "chunk_bounds": [int(b) for b in bounds],
        "axes": {name: len(values) for name, values in sweep.axes},
        "grasp": sweep.spec.grasp,
    }


def finished_chunks(out: Path) -> set[int]:
    """Numbers of the chunk files present in ``out``."""
    return {int(m.group(1)) for p in out.iterdir() if (m := _CHUNK_RE.match(p.name))}


def prepare_output(sweep: Sweep, out, resume: bool) -> tuple[Path, set[int]]:
    """Create or check the output directory; returns it and the chunks already finished."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for p in out.iterdir():  # temporaries of a killed run
        if p.name.startswith(".") and p.name.endswith(".tmp"):
            p.unlink()
    man_path = out / "manifest.json"
    manifest = manifest_for(sweep)
    if man_path.exists():
        if not resume:
            raise InputError(
                f"--out {out}: the directory already holds a sweep; pass --resume to continue "
                "it or choose another directory"
            )
        try:
            old = json.loads(man_path.read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"--out {out}: manifest.json is unreadable ({exc})") from None
        if (
            old.get("digest") != manifest["digest"]
            or old.get("chunk_bounds") != manifest["chunk_bounds"]
        ):
            raise InputError(
                f"--resume: the sweep or its grasp file changed since {out} was started "
                f"(digest {str(old.get('digest'))[:12]} != {manifest['digest'][:12]}); "
                "start a new output directory"
            )
        return out, finished_chunks(out) & set(range(manifest["n_chunks"]))
    if any(_CHUNK_RE.match(p.name) for p in out.iterdir()):
        raise InputError(f"--out {out}: chunk files without a manifest; choose an empty directory")
    text = json.dumps(manifest, indent=1)
    atomic_write_bytes(man_path, lambda tmp: tmp.write_text(text, "utf-8"))
    return out, set()


def write_chunk(out: Path, chunk: int, table) -> None:
    """Write one chunk's results (a pyarrow Table of :data:`~synergrasp.sweep.COLUMNS`)
    atomically as ``out / chunk_name(chunk)``."""
    import pyarrow.parquet as pq

    atomic_write_bytes(out / chunk_name(chunk), lambda tmp: pq.write_table(table, tmp))


def read_results(out):
    """The sweep's results so far as a pandas DataFrame, sorted by problem number."""
    import pyarrow.parquet as pq

    out = Path(out)
    files = [out / chunk_name(i) for i in sorted(finished_chunks(out))]
    if not files:
        raise InputError(
            f"{out}: expected finished chunk files (chunk-*.parquet), got none; run the sweep "
            "into this directory first (synergrasp sweep SWEEP.toml --out DIR [--resume])"
        )
    import pyarrow as pa

    table = pa.concat_tables([pq.read_table(p) for p in files])
    return table.to_pandas().sort_values("problem", kind="stable").reset_index(drop=True)


@dataclass(frozen=True)
class RunReport:
    """What :func:`run_sweep` did: chunks total / run now / found finished, time (s)."""

    out: Path
    n_problems: int
    n_chunks: int
    ran: int
    skipped: int
    seconds: float
    problems_run: int


def _executor(workers: int | None, scheduler: str | None):
    """A dask Client (and the cluster it started), or None to run in-process."""
    if scheduler is None and not workers:
        return None, None
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, ValueError, TimeoutError) as exc:
            raise InputError(
                f"--scheduler {scheduler!r}: cannot connect to a Dask scheduler ({exc}); give the "
                "address a running scheduler prints, e.g. tcp://10.0.0.5:8786"
            ) from None
    cluster = LocalCluster(
        n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None
    )
    return Client(cluster), cluster


def run_sweep(
    sweep: Sweep,
    out,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    client=None,
) -> RunReport:
    """Run (or resume) ``sweep`` into the directory ``out``; see the module docstring.

    ``client``: an existing ``dask.distributed.Client`` to use instead of ``workers`` /
    ``scheduler``.
    """
    if workers is not None and workers < 1:
        raise InputError(f"--workers: expected a number of processes >= 1, got {workers}")
    out, done = prepare_output(sweep, out, resume)
    bounds = sweep.chunk_bounds()
    n_chunks = bounds.size - 1
    todo = [i for i in range(n_chunks) if i not in done]
    sizes = np.diff(bounds)
    from tqdm import tqdm

    bar = tqdm(
        total=int(sweep.n_problems), initial=int(sum(sizes[i] for i in done)), unit="problem",
        unit_scale=True, disable=not progress, file=sys.stderr, desc=sweep.spec.name,
        dynamic_ncols=True, smoothing=0.1,
    )  # fmt: skip
    t0 = time.perf_counter()
    own = None
    try:
        if client is None:
            client, own = _executor(workers, scheduler)
        if client is None:
            for i in todo:
                write_chunk(out, i, run_chunk(sweep, i))
                bar.update(int(sizes[i]))
        else:
            from dask.distributed import as_completed

            threads = 1 if workers or scheduler or own else None
            sweep_f = client.scatter(sweep, broadcast=True)
            futures = {
                client.submit(run_chunk, sweep_f, i, threads, key=f"sweep-{sweep.digest[:12]}-{i}",
                              pure=False): i
                for i in todo
            }  # fmt: skip
            for fut in as_completed(futures):
                i = futures[fut]
                write_chunk(out, i, fut.result())
                bar.update(int(sizes[i]))
                fut.release()
    finally:
        bar.close()
        if own is not None:
            client.close()
            own.close()
    return RunReport(
        out, int(sweep.n_problems), int(n_chunks), len(todo), len(done),
        time.perf_counter() - t0, int(sum(sizes[i] for i in todo)),
    )  # fmt: skip


def summary_table(df) -> str:
    """A text table: per cost and subset size, problems, force-closure share, cost range."""
    lines = [
        f"{'cost':>5} {'s':>3} {'problems':>9} {'closure':>8} {'optimal':>8} {'min':>10} "
        f"{'median':>10} {'max':>10} {'clarabel':>8}"
    ]
    for (cost, s), grp in df.groupby(["cost", "s"], sort=True):
        v = grp["value"].dropna()
        fb = int(
            (grp["gfo_solver"] == "clarabel").sum() + (grp["closure_solver"] == "clarabel").sum()
        )
        stats = (
            "".join(f" {x:10.4g}" for x in (v.min(), v.median(), v.max()))
            if len(v)
            else f" {'-':>10}" * 3
        )
        lines.append(
            f"{cost:>5} {s:3d} {len(grp):9d} {(grp['closure'] == 'force_closure').mean():8.1%} "
            f"{grp['gfo'].isin(['optimal', 'inaccurate']).mean():8.1%}{stats} {fb:8d}"
        )
    return "\n".join(lines)
