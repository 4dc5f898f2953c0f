"""Every evaluated candidate on disk: one Parquet chunk per generation, written atomically.

``DIR/manifest.json`` says what the run is (a digest of the grasp file, object, search space,
quality, optimiser, budget, restarts and seed); ``DIR/candidates/gen-R-G.parquet`` holds the
candidates of generation G of restart R (method, restart, generation, index, the candidate ``u``
and its decoded values, status, reason, quality, loss, contacts, closure data, time). Each file
is written to a hidden temporary beside it, fsynced and renamed (as the sweep's chunks,
:func:`synergrasp.sweep.run.atomic_write_bytes`), so it exists complete or not at all.

The search hands each round's tables (the generations of the restarts evaluated together,
:func:`table_of` their rows) to a :class:`GenerationWriter`, which leaves the encoding, the
fsyncs and the renames to one background thread, in order, while the next round is evaluated
(pyarrow encodes without holding the interpreter, and an fsync waits on the disk, not the
processor: up to several ms each on a busy disk, two per file); a file still appears only
once it is on disk. The final ranking needs no file: :class:`Tally` keeps each generation's
statuses and its accepted candidates' ranking columns (:data:`RANK_COLUMNS`) in memory as the
search goes (read back from the files only for the generations a resume replays).

Resume is a deterministic replay: the optimisers are seeded per restart, so asking them again
gives the same candidates; a generation whose file exists is told its stored losses instead of
being evaluated again (its candidates are checked to be the stored ones), so a run killed at
any moment loses at most the generations in flight and never evaluates a stored one twice.
"""

from __future__ import annotations

import functools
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
#: The Parquet columns (:func:`rows_of`) and their types (pyarrow aliases; ``"list"``:
#: list<double>), given rather than inferred from each generation's rows: every generation
#: file has the same schema, so they concatenate (a list column where every value is None, a
#: generation whose closings all failed: no posture, is still list<double>), and the table is
#: built without pyarrow inferring each column (a third less time than inferring them).
COLUMNS = {
    "method": "string",
    "restart": "int64",
    "generation": "int64",
    "index": "int64",
    "u": "list",
    "sigma": "list",
    "dp": "list",
    "omega": "list",
    "status": "string",
    "reason": "string",
    "quality": "float64",
    "loss": "float64",
    "n_contacts": "int64",
    "contacts": "string",
    "touched": "string",
    "max_penetration": "float64",
    "margin": "float64",
    "rank_G": "int64",
    "e_s": "int64",
    "posture": "list",
    "seconds": "float64",
}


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


@functools.cache
def _schema():
    """The pyarrow schema of :data:`COLUMNS`."""
    import pyarrow as pa

    made = {"list": pa.list_(pa.float64())}
    return pa.schema([(c, made.get(t) or pa.type_for_alias(t)) for c, t in COLUMNS.items()])


def table_of(rows: list[dict]):
    """The pyarrow table of one generation's rows (:func:`rows_of`), typed by :data:`COLUMNS`."""
    import pyarrow as pa

    return pa.Table.from_pylist(rows, schema=_schema())


def write_generation(out: Path, restart: int, generation: int, rows: list[dict]) -> None:
    """Write one generation's rows atomically."""
    _write_table(table_of(rows), out / "candidates" / gen_name(restart, generation))


class GenerationWriter:
    """:func:`write_generation` on one background thread in the order of the submits; the
    tables are built by the caller (:func:`table_of`: that holds the interpreter; the
    encoding, fsyncs and renames do not).

    The search goes on while the files are written, at most :data:`BACKLOG` submits (each a
    round: the generations evaluated together) behind it (a submit waits for the oldest beyond
    that: a stalled disk slows the search instead of piling finished work up in memory); a
    killed run loses only those generations, which resume evaluates again (the replay asks
    the same candidates). A round is one unit of the thread's queue so that the search does
    not wait on the files of the round it has just finished: with 8 restarts a round is 8
    files, and a bound counted in files (4) made every round wait for half its own writes.
    An error of a write is raised by the next submit or by :meth:`close`, which waits for
    every file (use it as a context manager)."""

    #: Submits (rounds) queued at most (written or not) before the next submit waits.
    BACKLOG = 4

    def __init__(self, out: Path):
        from concurrent.futures import ThreadPoolExecutor

        import pyarrow.parquet  # noqa: F401  (imported here, before the search is timed)

        self.out = Path(out)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan-store")
        self._futures: list = []

    def submit(self, restart: int, generation: int, rows: list[dict]) -> None:
        """Queue one generation's rows (not changed afterwards)."""
        self.submit_tables([(restart, generation, table_of(rows))])

    def submit_tables(self, tables: list[tuple[int, int, object]]) -> None:
        """Queue one round: ``(restart, generation, table)`` each (:func:`table_of`), written
        in this order."""
        self._check()
        while len(self._futures) >= self.BACKLOG:  # the oldest first: files in order
            self._futures.pop(0).result()
        cand = self.out / "candidates"
        items = [(t, cand / gen_name(r, g)) for r, g, t in tables]
        self._futures.append(self._pool.submit(_write_tables, items))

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


def _write_tables(items) -> None:
    for table, path in items:
        _write_table(table, path)


#: ``pyarrow.parquet.write_table`` options of the candidate files: a generation is a few
#: rows, so neither compression (snappy: the file 3 % larger), dictionary pages nor column
#: statistics buy anything (nothing reads the files by predicate); without them a file
#: encodes in 0.31 ms instead of 0.46 ms of processor time (8 rows, measured), and a run
#: writes one per generation (600 at budget 4800, 8 restarts).
WRITE_OPTIONS = {"compression": "none", "use_dictionary": False, "write_statistics": False}


def _write_table(table, path: Path) -> None:
    """Write ``table`` atomically to ``path`` (pyarrow releases the interpreter while it
    encodes and writes; the fsyncs wait on the disk)."""
    import pyarrow.parquet as pq

    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp, **WRITE_OPTIONS))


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


#: The columns the final ranking reads (``planner._rank_and_write``), kept in memory by
#: :class:`Tally` for the accepted candidates.
RANK_COLUMNS = ("restart", "generation", "index", "u", "quality", "loss", "contacts")


def summary(rows: list[dict]) -> tuple[list[str], list[dict]]:
    """One generation's statuses and its accepted (``"ok"``) rows cut to :data:`RANK_COLUMNS`."""
    ok = [{c: r[c] for c in RANK_COLUMNS} for r in rows if r["status"] == "ok"]
    return [r["status"] for r in rows], ok


class Tally:
    """What the final ranking needs of every evaluated candidate, gathered during the search
    instead of reread from the files after it: per generation the candidates' statuses and
    the accepted ones' :data:`RANK_COLUMNS` (a few hundred bytes per accepted candidate)."""

    def __init__(self):
        self._gens: dict[tuple[int, int], tuple[list[str], list[dict]]] = {}

    def add(self, restart: int, generation: int, statuses: list[str], ok: list[dict]) -> None:
        self._gens[(restart, generation)] = (statuses, ok)

    def add_stored(self, out: Path, restart: int, generation: int) -> None:
        """The same from a stored generation's file (a replayed one)."""
        import pyarrow.parquet as pq

        path = Path(out) / "candidates" / gen_name(restart, generation)
        rows = pq.read_table(path, columns=["status", *RANK_COLUMNS]).to_pylist()
        self.add(restart, generation, *summary(rows))

    def reasons(self) -> dict:
        """Candidates per status, in the order of first appearance by (restart, generation,
        index), as ``Counter(read_candidates(out)["status"])``."""
        from collections import Counter

        return dict(Counter(s for key in sorted(self._gens) for s in self._gens[key][0]))

    def accepted(self) -> list[dict]:
        """The accepted candidates' rows, best first: by loss, then restart, generation and
        index (as the stable sort of :func:`read_candidates`' accepted rows on those keys)."""
        rows = [r for key in sorted(self._gens) for r in self._gens[key][1]]
        return sorted(rows, key=lambda r: (r["loss"], r["restart"], r["generation"], r["index"]))
