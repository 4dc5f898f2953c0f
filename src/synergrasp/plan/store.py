"""Every evaluated candidate on disk: one Parquet file per round, written atomically.

``DIR/manifest.json`` says what the run is (a digest of the grasp file, object, search space,
quality, optimiser, budget, restarts and seed); ``DIR/candidates/round-R-G.parquet`` holds the
candidates of one *round*, the generations evaluated together (in this process generation G
of every restart still searching; on Dask one group's generations), named by its first
(restart R, generation G) and holding each generation's rows in index order (method,
restart, generation, index, the candidate ``u`` and its decoded values, status, reason,
quality, loss, contacts, closure data, time). Each file is written to a hidden temporary
beside it, fsynced and renamed (as the sweep's chunks,
:func:`synergrasp.io.atomic.atomic_write_bytes`), so it exists complete or not at all.
Directories of earlier versions, one ``gen-R-G.parquet`` per generation, read and resume the
same way (:class:`Stored` indexes both; a resumed run writes round files beside them).

The search hands each round's table (:func:`.table.round_table`'s, or a Dask task's slice of
one) to a :class:`GenerationWriter`, which leaves the encoding,
the fsyncs and the rename to one background thread, in order, while the next round is
evaluated (pyarrow encodes without holding the interpreter, and an fsync waits on the disk,
not the processor); a file still appears only once it is on disk. One file per round instead
of per generation: with 8 restarts a run writes 75 files instead of 600 at budget 4800, the
writer's thread takes 0.15 s of processor time instead of 0.68 s (a file's footer, two fsyncs
and a rename each), and the run's process 3.7-4.0 s instead of 4.6-5.1 s on the 2-core
machine, whose second core the writer had been taking from the search (docs/performance.md).
The final ranking needs no file: :class:`Tally` keeps each generation's statuses and its
accepted candidates' ranking columns (:data:`RANK_COLUMNS`) in memory as the search goes
(read back from the files only for the generations a resume replays).

Resume is a deterministic replay: the optimisers are seeded per restart, so asking them again
gives the same candidates; a generation stored in a file is told its stored losses instead
of being evaluated again (its candidates are checked to be the stored ones), so a run killed
at any moment loses at most the rounds in flight (a round's file is there whole or not at
all) and never evaluates a stored one twice.
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..io.atomic import atomic_write_bytes

FORMAT = "synergrasp-plan/1"
_GEN_RE = re.compile(r"^gen-(\d{3,})-(\d{5,})\.parquet$")  # earlier versions: a generation
_ROUND_RE = re.compile(r"^round-(\d{3,})-(\d{5,})\.parquet$")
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
    """The file of one generation (the format of earlier versions, still read)."""
    return f"gen-{restart:03d}-{generation:05d}.parquet"


def round_name(restart: int, generation: int) -> str:
    """The file of a round whose first generation is ``generation`` of ``restart``."""
    return f"round-{restart:03d}-{generation:05d}.parquet"


def _is_candidates(name: str) -> bool:
    return bool(_GEN_RE.match(name) or _ROUND_RE.match(name))


def digest(manifest: dict) -> str:
    """SHA-256 of the run's defining inputs (the manifest without its digest)."""
    text = json.dumps({k: v for k, v in manifest.items() if k != "digest"}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def prepare(out, manifest: dict, resume: bool) -> Path:
    """Create or check ``out``: a new run needs a fresh directory, ``resume`` the same run.
    Call it holding ``out``'s lock (:func:`~synergrasp.io.dirlock.lock_directory`): it removes
    the temporaries a killed run left, which a live run's would be."""
    out = Path(out)
    cand = out / "candidates"
    cand.mkdir(parents=True, exist_ok=True)
    for p in [*cand.iterdir(), *out.iterdir()]:  # temporaries of a killed run
        if p.name.startswith(".") and p.name.endswith(".tmp") and p.is_file():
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
    if any(_is_candidates(p.name) for p in cand.iterdir()):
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
    """Write one generation's rows atomically as a file of its own (the format of earlier
    versions: ``gen-R-G.parquet``, still read and resumed)."""
    _write_table(table_of(rows), out / "candidates" / gen_name(restart, generation))


class GenerationWriter:
    """The rounds' files (:func:`round_name`) written on one background thread in the order
    of the submits; the tables are built by the caller (the search's
    :func:`.table.round_table`, or :func:`table_of` in :meth:`submit`: that holds the
    interpreter; the concatenation, encoding, fsyncs and rename do not).

    The search goes on while the files are written, at most :data:`BACKLOG` submits (each a
    round: the generations evaluated together, one file) behind it (a submit waits for the
    oldest beyond that: a stalled disk slows the search instead of piling finished work up in
    memory); a killed run loses only those rounds, which resume evaluates again (the replay
    asks the same candidates). An error of a write is raised by the next submit or by
    :meth:`close`, which waits for every file (use it as a context manager)."""

    #: Submits (rounds) queued at most (written or not) before the next submit waits.
    BACKLOG = 4

    def __init__(self, out: Path):
        from concurrent.futures import ThreadPoolExecutor

        import pyarrow.parquet  # noqa: F401  (imported here, before the search is timed)

        self.out = Path(out)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan-store")
        self._futures: list = []

    def submit(self, restart: int, generation: int, rows: list[dict]) -> None:
        """Queue one generation's rows (not changed afterwards) as a round of its own."""
        self.submit_tables([(restart, generation, table_of(rows))])

    def submit_tables(self, tables: list[tuple[int, int, object]]) -> None:
        """Queue one round: ``(restart, generation, table)`` each (:func:`table_of`), one
        file named by the first, the tables' rows in this order."""
        self._check()
        while len(self._futures) >= self.BACKLOG:  # the oldest first: files in order
            self._futures.pop(0).result()
        r, g, _ = tables[0]
        path = self.out / "candidates" / round_name(r, g)
        self._futures.append(self._pool.submit(_write_round, [t for _, _, t in tables], path))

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


def _write_round(tables: list, path: Path) -> None:
    """One round's tables as one file (one row group: the chunks combined)."""
    import pyarrow as pa

    _write_table(pa.concat_tables(tables).combine_chunks(), path)


#: ``pyarrow.parquet.write_table`` options of the candidate files: a round is a few dozen
#: rows, so neither compression (snappy: the file 3 % larger), dictionary pages nor column
#: statistics buy anything (nothing reads the files by predicate); without them a file of 8
#: rows encodes in 0.31 ms instead of 0.46 ms of processor time (measured).
WRITE_OPTIONS = {"compression": "none", "use_dictionary": False, "write_statistics": False}


def _write_table(table, path: Path) -> None:
    """Write ``table`` atomically to ``path`` (pyarrow releases the interpreter while it
    encodes and writes; the fsyncs wait on the disk)."""
    import pyarrow.parquet as pq

    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp, **WRITE_OPTIONS))


class Stored:
    """The candidate files of a run directory, indexed: :attr:`keys` the (restart,
    generation) of every stored generation, from round files (their ``restart`` and
    ``generation`` columns) and from the per-generation files of earlier versions (their
    names). A generation stored twice is refused (a directory assembled from two runs)."""

    def __init__(self, out):
        import pyarrow.parquet as pq

        self.out = Path(out)
        self._where: dict[tuple[int, int], Path] = {}
        self._read: dict[Path, Any] = {}  # path -> pyarrow table, each file read once
        cand = self.out / "candidates"
        for p in sorted(cand.iterdir()) if cand.is_dir() else ():
            if m := _GEN_RE.match(p.name):
                keys = [(int(m.group(1)), int(m.group(2)))]
            elif _ROUND_RE.match(p.name) and p.is_file():
                t = pq.read_table(p, columns=["restart", "generation"])
                pairs = zip(
                    t.column("restart").to_pylist(), t.column("generation").to_pylist(), strict=True
                )
                keys = list(dict.fromkeys(pairs))
            else:
                continue
            for key in keys:
                if key in self._where:
                    raise InputError(
                        f"{cand}: restart {key[0]} generation {key[1]} is stored twice "
                        f"({self._where[key].name}, {p.name}); keep the files of one run only"
                    )
                self._where[key] = p
        self.keys: set[tuple[int, int]] = set(self._where)
        #: The candidate files indexed, by name.
        self.files: list[Path] = sorted(set(self._where.values()))

    def table(self, restart: int, generation: int, columns=None):
        """The stored rows of one generation (index order) as a pyarrow table."""
        import pyarrow.parquet as pq

        path = self._where[(restart, generation)]
        if path not in self._read:  # a replay reads a round file's restarts one by one
            self._read[path] = pq.read_table(path)
        t = self._read[path]
        if _ROUND_RE.match(path.name):
            mine = (t.column("restart").to_numpy() == restart) & (
                t.column("generation").to_numpy() == generation
            )
            t = t.take(np.flatnonzero(mine))  # the generation's rows, in file (index) order
        return t if columns is None else t.select(columns)

    def generation(self, restart: int, generation: int) -> tuple[np.ndarray, np.ndarray]:
        """The stored candidates ``U`` (m, d) and losses (m,) of one generation."""
        t = self.table(restart, generation, ["u", "loss"])
        return np.array(t.column("u").to_pylist(), float), np.asarray(t.column("loss"), float)

    def summary(self, restart: int, generation: int) -> tuple[list[str], list[dict]]:
        """:func:`summary` of one stored generation (for :meth:`Tally.add`)."""
        return summary(self.table(restart, generation, ["status", *RANK_COLUMNS]).to_pylist())


def stored_generations(out: Path) -> set[tuple[int, int]]:
    """(restart, generation) of every generation stored (:class:`Stored`)."""
    return Stored(out).keys


def read_generation(out: Path, restart: int, generation: int) -> tuple[np.ndarray, np.ndarray]:
    """The stored candidates ``U`` (m, d) and losses (m,) of one generation."""
    return Stored(out).generation(restart, generation)


def read_candidates(out):
    """Every evaluated candidate so far as a pandas DataFrame (restart, generation, index
    order); the files of :class:`Stored`, so a generation stored twice is refused."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    files = Stored(out).files  # a generation stored twice refused, as a resume refuses it
    if not files:
        raise InputError(f"{out}: expected candidate files (candidates/round-*.parquet), got none")
    tables = [pq.read_table(p) for p in files]
    table = pa.concat_tables(tables, promote_options="default")  # older files: null postures
    table = table.sort_by(
        [("restart", "ascending"), ("generation", "ascending"), ("index", "ascending")]
    )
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
