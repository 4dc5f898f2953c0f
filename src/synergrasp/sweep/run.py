"""Run a sweep chunk by chunk into a Parquet dataset that survives being killed.

The output directory holds only ``chunk-NNNNNN.parquet`` files, one per finished chunk, so that
it reads as one dataset with any Parquet reader given the directory (``pandas.read_parquet``,
``pyarrow.dataset.dataset``, ``polars.read_parquet``, DuckDB's ``read_parquet``). What the sweep
is (its digest, number of problems and chunks, axes; :func:`manifest_for`) is stored in each chunk
file's key-value metadata under ``synergrasp.sweep`` (JSON), not in a file beside them (a JSON
file in the directory stops polars and DuckDB from reading it); :func:`read_manifest` returns it.
Each chunk file is written to a hidden temporary file in the same directory, flushed to disk
(fsync) and renamed into place (``os.replace``, atomic), so a chunk file either exists complete or
not at all; temporaries left by a killed run start with a dot and are removed on the next start.
``resume=True`` checks the finished chunks' manifest against the sweep (a changed sweep or grasp
file is refused) and runs only the missing chunks, so a run killed at any moment loses nothing
and duplicates nothing.

Chunks run in this process by default, on a ``dask.distributed`` LocalCluster of ``workers``
processes, or on a running Dask cluster (``scheduler`` address). Results come back to this
process, which alone writes files, so workers need no shared file system. A lost worker costs
only the chunks it was running: the sweep reaches workers as a task's result (recomputed if the
worker holding it dies), and a chunk the cluster cancels is submitted again, at most
:data:`CHUNK_TRIES` times; a chunk that raises stops the run with its error.
"""

from __future__ import annotations

import itertools
import json
import re
import sys
import time
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._dask import check_workers, dask_client
from .._version import __version__
from ..errors import InputError
from ..io.atomic import atomic_write_bytes
from ..io.dirlock import lock_directory
from ..io.sweep_file import Sweep
from .chunk import run_chunk

FORMAT = "synergrasp-sweep/1"
#: Key of the manifest (JSON) in each chunk file's Parquet key-value metadata.
MANIFEST_KEY = "synergrasp.sweep"
_CHUNK_RE = re.compile(r"^chunk-(\d{6})\.parquet$")
#: How many times a chunk the cluster cancels (not one that raises) is submitted on a cluster.
CHUNK_TRIES = 3


def chunk_name(i: int) -> str:
    """File name of chunk ``i`` in a sweep's output directory."""
    return f"chunk-{i:06d}.parquet"


def manifest_for(sweep: Sweep) -> dict:
    """What a sweep's chunk files carry in their metadata: name, digest, sizes (for resume)."""
    return {
        "format": FORMAT,
        "synergrasp": __version__,
        "name": sweep.spec.name,
        "digest": sweep.digest,
        "n_problems": int(sweep.n_problems),
        "n_chunks": int(sweep.chunk_bounds().size - 1),
        "chunk_size": int(sweep.spec.chunk_size),
        "axes": {name: len(values) for name, values in sweep.axes},
        "grasp": sweep.spec.grasp,
    }


def finished_chunks(out: Path) -> set[int]:
    """Numbers of the chunk files present in ``out``."""
    return {int(m.group(1)) for p in out.iterdir() if (m := _CHUNK_RE.match(p.name))}


def read_manifest(out) -> dict | None:
    """The manifest (:func:`manifest_for`) stored in the first finished chunk file of ``out``,
    or None if there is no chunk file; an :class:`InputError` if that file carries none."""
    import pyarrow.parquet as pq

    out = Path(out)
    done = sorted(finished_chunks(out))
    if not done:
        return None
    path = out / chunk_name(done[0])
    try:
        meta = pq.read_schema(path).metadata or {}
        return json.loads(meta[MANIFEST_KEY.encode()])
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(
            f"--out {out}: {path.name} is not a synergrasp sweep chunk (no readable manifest: "
            f"{type(exc).__name__}); choose an empty directory"
        ) from None


def prepare_output(sweep: Sweep, out, resume: bool) -> tuple[Path, set[int]]:
    """Create or check the output directory; returns it and the chunks already finished.
    Called with the directory locked (:func:`run_sweep`): the temporaries it removes are a
    killed run's, never a live one's."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for p in out.iterdir():  # temporaries of a killed run
        if p.name.startswith(".") and p.name.endswith(".tmp"):
            p.unlink()
    if not finished_chunks(out):
        return out, set()
    if not resume:
        raise InputError(
            f"--out {out}: the directory already holds a sweep; pass --resume to continue "
            "it or choose another directory"
        )
    old, manifest = read_manifest(out) or {}, manifest_for(sweep)
    if any(old.get(k) != manifest[k] for k in ("digest", "n_problems", "n_chunks")):
        raise InputError(
            f"--resume: the sweep or its grasp file changed since {out} was started "
            f"(digest {str(old.get('digest'))[:12]} != {manifest['digest'][:12]}); "
            "start a new output directory"
        )
    return out, finished_chunks(out) & set(range(manifest["n_chunks"]))


def write_chunk(out: Path, chunk: int, table, manifest: dict) -> None:
    """Write one chunk's results (a pyarrow Table of :data:`~synergrasp.sweep.COLUMNS`) with the
    sweep's ``manifest`` in its metadata, atomically as ``out / chunk_name(chunk)``."""
    import pyarrow.parquet as pq

    table = table.replace_schema_metadata({MANIFEST_KEY: json.dumps(manifest)})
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


def _same(x):
    """``x`` itself: the task whose result carries the sweep to the workers."""
    return x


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
    check_workers(workers)  # before the directory is touched
    # one run per directory (io.dirlock), locked itself: the directory is the dataset
    with lock_directory(out, "sweep", dataset=True):
        return _run_locked(sweep, out, workers, scheduler, resume, progress, client)


def _run_locked(sweep: Sweep, out, workers, scheduler, resume, progress, client) -> RunReport:
    """:func:`run_sweep` with ``out`` locked."""
    out, done = prepare_output(sweep, out, resume)
    manifest = manifest_for(sweep)
    bounds = sweep.chunk_bounds()
    n_chunks = bounds.size - 1
    todo = [i for i in range(n_chunks) if i not in done]
    sizes = np.diff(bounds)
    from tqdm import tqdm

    bar = tqdm(
        total=int(sweep.n_problems),
        initial=int(sum(sizes[i] for i in done)),
        unit="problem",
        unit_scale=True,
        disable=not progress,
        file=sys.stderr,
        desc=sweep.spec.name,
        dynamic_ncols=True,
        smoothing=0.1,
    )
    t0 = time.perf_counter()
    own = None
    try:
        if client is None:
            client, own = dask_client(workers, scheduler)
        if client is None:
            for i in todo:
                write_chunk(out, i, run_chunk(sweep, i), manifest)
                bar.update(int(sizes[i]))
        else:
            from dask.distributed import as_completed

            threads = 1 if workers or scheduler or own else None
            # The sweep reaches the workers as the result of a task, not as scattered data:
            # scattered data has no recipe, the scheduler's active memory manager keeps one
            # replica of it, and losing the worker that held that replica once cancelled the
            # chunks submitted after it ("already forgotten"). A task's result is recomputed
            # on a surviving worker instead.
            sweep_f = client.submit(_same, sweep, key=f"sweep-{sweep.digest[:12]}-spec", pure=False)
            tries: dict[int, int] = {}

            def submit(i: int):
                tries[i] = tries.get(i, 0) + 1
                key = f"sweep-{sweep.digest[:12]}-{i}-{tries[i]}"
                fut = client.submit(run_chunk, sweep_f, i, threads, key=key, pure=False)
                futures[fut] = i
                return fut

            # a bounded window of chunks in flight, so that results wait in no queue that grows
            # with the sweep: two per worker thread (one running, one ready)
            window = max(4, 2 * sum(client.nthreads().values()))  # pyright: ignore[reportAttributeAccessIssue]  # dask: sync/async union
            pending = iter(todo)
            futures: dict = {}
            running = as_completed([submit(i) for i in itertools.islice(pending, window)])
            for fut in running:
                i = futures.pop(fut)
                try:
                    table = fut.result()
                except CancelledError:
                    # cancelled by the cluster (a lost worker held what it needed), not by an
                    # error of its own, which propagates: run it again, a bounded number of times
                    if tries[i] >= CHUNK_TRIES:
                        raise
                    running.add(submit(i))
                    continue
                write_chunk(out, i, table, manifest)
                bar.update(int(sizes[i]))
                fut.release()
                if (nxt := next(pending, None)) is not None:
                    running.add(submit(nxt))
    finally:
        bar.close()
        if own is not None and client is not None:
            client.close()
            own.close()
    return RunReport(
        out,
        int(sweep.n_problems),
        int(n_chunks),
        len(todo),
        len(done),
        time.perf_counter() - t0,
        int(sum(sizes[i] for i in todo)),
    )
