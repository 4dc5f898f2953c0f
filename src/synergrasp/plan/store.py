"""Every evaluated candidate on disk: one Parquet chunk per generation, written atomically.

``DIR/manifest.json`` says what the run is (a digest of the grasp file, object, search space,
quality, optimiser, budget, restarts and seed); ``DIR/candidates/gen-R-G.parquet`` holds the
candidates of generation G of restart R (method, restart, generation, index, the candidate ``u``
and its decoded values, status, reason, quality, loss, contacts, closure data, time). Each file
is written to a hidden temporary beside it, fsynced and renamed (as the sweep's chunks,
:func:`synergrasp.sweep.run.atomic_write_bytes`), so it exists complete or not at all.

The search hands each generation's rows to a :class:`GenerationWriter`: it builds the table
at once and leaves the encoding, the fsyncs and the rename to one background thread, in
order, while the next generations are evaluated (pyarrow encodes without holding the
interpreter, and an fsync waits on the disk, not the processor: up to several ms each on a
busy disk, two per file); a file still appears only once it is on disk.

Resume is a deterministic replay: the optimisers are seeded per restart, so asking them again
gives the same candidates; a generation whose file exists is told its stored losses instead of
being evaluated again (its candidates are checked to be the stored ones), so a run killed at
any moment loses at most the generations in flight and never evaluates a stored one twice.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..io.atomic import atomic_write_bytes

FORMAT = "synergrasp-plan/1"
_GEN_RE = re.compile(r"^gen-(\d{3})-(\d{5})\.parquet$")
COLUMNS = (
    "method",
    "restart",
    "generation",
    "index",
    "u",
    "sigma",
    "dp",
    "omega",
    "status",
    "reason",
    "quality",
    "loss",
    "n_contacts",
    "contacts",
    "touched",
    "max_penetration",
    "margin",
    "rank_G",
    "e_s",
    "posture",
    "seconds",
)


def gen_name(restart: int, generation: int) -> str:
    return f"gen-{restart:03d}-{generation:05d}.parquet"


def digest(manifest: dict) -> str:
    """SHA-256 of the run's defining inputs (the manifest without its digest)."""
    text = json.dumps({k: v for k, v in manifest.items() if k != "digest"}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def prepare(out, manifest: dict, resume: bool) -> Path:
    """Create or check ``out``: a new run needs a fresh directory, ``resume`` the same run."""
    out = Path(out)
    cand = out / "candidates"
    cand.mkdir(parents=True, exist_ok=True)
    for p in cand.iterdir():  # temporaries of a killed run
        if p.name.startswith(".") and p.name.endswith(".tmp"):
            p.unlink()
    manifest = {**manifest, "format": FORMAT, "synergrasp": __version__}
    manifest["digest"] = digest({k: v for k, v in manifest.items() if k != "synergrasp"})
    path = out / "manifest.json"
    if path.exists():
        if not resume:
            raise InputError(
                f"--out {out}: the directory already holds a plan; pass --resume to continue it "
                "or choose another directory"
            )
        try:
            old = json.loads(path.read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"--out {out}: manifest.json is unreadable ({exc})") from None
        if old.get("digest") != manifest["digest"]:
            changed = sorted(
                k
                for k in manifest
                if k not in ("digest", "synergrasp") and old.get(k) != manifest[k]
            )
            raise InputError(
                f"--resume: the plan changed since {out} was started ({', '.join(changed)}); "
                "rerun with the same arguments or start a new output directory"
            )
        return out
    if any(_GEN_RE.match(p.name) for p in cand.iterdir()):
        raise InputError(f"--out {out}: candidate files without a manifest; choose an empty one")
    text = json.dumps(manifest, indent=1)
    atomic_write_bytes(path, lambda tmp: tmp.write_text(text, "utf-8"))
    return out


def rows_of(evaluations, problem, method: str, restart: int, generation: int) -> list[dict]:
    """The Parquet rows (one per :class:`~.evaluate.Evaluation`)."""
    rows = []
    for i, ev in enumerate(evaluations):
        dec = problem.space.decode(ev.u)
        rows.append(
            {
                "method": method,
                "restart": restart,
                "generation": generation,
                "index": i,
                "u": ev.u.tolist(),
                "sigma": dec.sigma.tolist(),
                "dp": dec.dp.tolist(),
                "omega": dec.omega.tolist(),
                "status": ev.status,
                "reason": ev.reason,
                "quality": float(ev.quality),
                "loss": float(ev.loss),
                "n_contacts": len(ev.contacts),
                "contacts": " ".join(f"{c.finger}{c.link}" for c in ev.contacts),
                "touched": ", ".join(ev.touched),
                "max_penetration": float(ev.max_penetration),
                "margin": float(ev.margin),
                "rank_G": int(ev.rank_G),
                "e_s": int(ev.e_s),
                "posture": None if ev.posture is None else ev.posture.tolist(),
                "seconds": float(ev.seconds),
            }
        )
    return rows


#: List columns of the Parquet rows (:func:`rows_of`): typed list<double> even in a generation
#: where every value is None (all its closings failed: no posture), so that every generation
#: file has the same schema and they concatenate.
_LIST_COLUMNS = ("u", "sigma", "dp", "omega", "posture")


def _table(rows: list[dict]):
    import pyarrow as pa

    table = pa.Table.from_pylist(rows)
    for i, f in enumerate(table.schema):
        if f.name in _LIST_COLUMNS and pa.types.is_null(f.type):
            col = pa.array([None] * len(table), type=pa.list_(pa.float64()))
            table = table.set_column(i, f.name, col)
    return table


def write_generation(out: Path, restart: int, generation: int, rows: list[dict]) -> None:
    """Write one generation's rows atomically."""
    _write_table(_table(rows), out / "candidates" / gen_name(restart, generation))


class GenerationWriter:
    """:func:`write_generation` on one background thread in the order of :meth:`submit`
    (the table is built by :meth:`submit` itself: that holds the interpreter; the encoding,
    fsyncs and rename do not).

    The search goes on while the files are written, at most :data:`BACKLOG` generations
    behind it (:meth:`submit` waits for the oldest beyond that: a stalled disk slows the
    search instead of piling finished work up in memory); a killed run loses only those
    generations, which resume evaluates again (the replay asks the same candidates). An error
    of a write is raised by the next :meth:`submit` or by :meth:`close`, which waits for every
    file (use it as a context manager)."""

    #: Generations queued at most (written or not) before :meth:`submit` waits.
    BACKLOG = 4

    def __init__(self, out: Path):
        from concurrent.futures import ThreadPoolExecutor

        self.out = Path(out)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan-store")
        self._futures: list = []

    def submit(self, restart: int, generation: int, rows: list[dict]) -> None:
        """Queue one generation's rows (not changed afterwards)."""
        self._check()
        while len(self._futures) >= self.BACKLOG:  # the oldest first: files in order
            self._futures.pop(0).result()
        table = _table(rows)
        path = self.out / "candidates" / gen_name(restart, generation)
        self._futures.append(self._pool.submit(_write_table, table, path))

    def _check(self) -> None:
        done = [f for f in self._futures if f.done()]
        self._futures = [f for f in self._futures if not f.done()]
        for f in done:
            f.result()  # re-raises the write's error

    def close(self) -> None:
        """Wait until every queued file is written; raise the first write error."""
        self._pool.shutdown(wait=True)
        futures, self._futures = self._futures, []
        for f in futures:
            f.result()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _write_table(table, path: Path) -> None:
    """Write ``table`` atomically to ``path`` (pyarrow releases the interpreter while it
    encodes and writes; the fsyncs wait on the disk)."""
    import pyarrow.parquet as pq

    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))


def stored_generations(out: Path) -> set[tuple[int, int]]:
    """(restart, generation) of every generation file present."""
    cand = Path(out) / "candidates"
    if not cand.is_dir():
        return set()
    return {
        (int(m.group(1)), int(m.group(2))) for p in cand.iterdir() if (m := _GEN_RE.match(p.name))
    }


def read_generation(out: Path, restart: int, generation: int) -> tuple[np.ndarray, np.ndarray]:
    """The stored candidates ``U`` (m, d) and losses (m,) of one generation."""
    import pyarrow.parquet as pq

    t = pq.read_table(
        Path(out) / "candidates" / gen_name(restart, generation), columns=["u", "loss"]
    )
    return np.array(t.column("u").to_pylist(), float), np.asarray(t.column("loss"), float)


def read_candidates(out):
    """Every evaluated candidate so far as a pandas DataFrame (restart, generation, index order)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    gens = sorted(stored_generations(out))
    if not gens:
        raise InputError(f"{out}: expected candidate files (candidates/gen-*.parquet), got none")
    tables = [pq.read_table(out / "candidates" / gen_name(*g)) for g in gens]
    table = pa.concat_tables(tables, promote_options="default")  # older files: null postures
    return table.to_pandas()
