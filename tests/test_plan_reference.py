"""A small seeded run's candidate table and ranking fixed against the digests the code at
main's commit c64d1b1 computed (before the bookkeeping of the candidate tables, the files
and the optimiser's calls was rewritten): the same seed asks, evaluates, stores and ranks the
same candidates, in this process and on Dask workers, and after a resume."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")
pytest.importorskip("pyarrow")

from synergrasp.plan import plan_grasps, read_candidates

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
SPHERE = "sphere:r=0.035"
KW: dict = {"budget": 96, "seed": 2, "restarts": 3, "n_best": 4}
#: Computed by the code at c64d1b1 (main before this change) with :func:`table_digest` and
#: :func:`ranking_digest` on ``plan_grasps(TEMPLATE, SPHERE, 2, "barrier", **KW)``.
TABLE_SHA = "3c898e78f8790bbdec0e7749684bfa60ca0c914309563954ef45b32d3e3a679d"
RANKING_SHA = "e24f80de61d37bed21a197b8780db8184cdc77b111c47de21f6bc56f56b081b6"


def stored_files(out: Path):
    """Each candidate file with the restarts and generations it holds."""
    import pyarrow.parquet as pq

    for p in sorted((out / "candidates").glob("*.parquet")):
        t = pq.read_table(p, columns=["restart", "generation"])
        yield p, set(t.column("restart").to_pylist()), set(t.column("generation").to_pylist())


def _num(v) -> str:
    """A float to 10 significant digits (stacked model builds sum in another order on the
    workers: losses agree to round-off, not bit for bit), None and NaN spelled out."""
    if v is None:
        return "None"
    if isinstance(v, (list, np.ndarray)):
        return "[" + ",".join(_num(x) for x in v) + "]"
    v = float(v)
    return "nan" if np.isnan(v) else f"{v:.10g}"


def table_digest(out: Path) -> str:
    """SHA-256 of every stored candidate (restart, generation, index order) and every column
    but the timing ``seconds``: strings and integers exactly, ``u`` exactly (its float64
    bits: the optimisers' arithmetic is the same everywhere), other floats to 10 digits."""
    df = read_candidates(out)
    h = hashlib.sha256()
    h.update(",".join(df.columns).encode())
    for row in df.itertuples(index=False):
        for c, v in zip(df.columns, row, strict=True):
            if c == "seconds":
                continue
            if c == "u":
                h.update(np.asarray(v, float).tobytes())
            elif c in ("method", "status", "reason", "contacts", "touched"):
                h.update(f"{c}={v};".encode())
            elif c in ("restart", "generation", "index", "n_contacts", "rank_G", "e_s"):
                h.update(f"{c}={int(v)};".encode())
            else:
                h.update(f"{c}={_num(v)};".encode())
    return h.hexdigest()


def ranking_digest(res) -> str:
    """SHA-256 of the ranked grasps (their keys, ``u`` bits and quality to 10 digits), the
    status counts in order and the accepted count."""
    h = hashlib.sha256(repr(list(res.reasons.items())).encode() + repr(res.accepted).encode())
    for b in res.best:
        h.update(f"{b.restart},{b.generation},{b.index},{_num(b.quality)};".encode())
        h.update(np.asarray(b.u, float).tobytes())
    return h.hexdigest()


def test_a_seeded_run_gives_mains_table_and_ranking_and_so_does_its_resume(tmp_path):
    res = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "a", **KW)
    assert res.evaluated == 96
    assert (table_digest(res.out), ranking_digest(res)) == (TABLE_SHA, RANKING_SHA)
    # killed: every file holding restart 1's candidates from generation 2 on, or any of
    # generation 3's (the last), is gone; the resume replays the rest and evaluates those again
    gone = [p for p, r, g in stored_files(res.out) if (1 in r and max(g) >= 2) or 3 in g]
    assert gone
    for p in gone:
        p.unlink()
    again = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=res.out, resume=True, **KW)
    assert 0 < again.evaluated < 96 and again.evaluated + again.replayed == 96
    assert (table_digest(again.out), ranking_digest(again)) == (TABLE_SHA, RANKING_SHA)


@pytest.fixture(scope="module")
def client():
    """Two single-threaded workers of the planner's own LocalCluster (plan.cluster)."""
    pytest.importorskip("distributed")
    from dask.distributed import Client

    from synergrasp.plan.cluster import local_cluster

    with local_cluster(2) as cluster, Client(cluster) as c:
        yield c


def test_the_seeded_run_on_two_dask_workers_gives_mains_table_and_ranking(client, tmp_path):
    res = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "d", client=client, **KW)
    assert (table_digest(res.out), ranking_digest(res)) == (TABLE_SHA, RANKING_SHA)


def as_generation_files(out: Path) -> None:
    """Rewrite a run directory's round files as an earlier version wrote its candidates: one
    ``gen-R-G.parquet`` per generation (:func:`~synergrasp.plan.store.write_generation`)."""
    import pyarrow.parquet as pq

    from synergrasp.plan.store import write_generation

    for p, _, _ in list(stored_files(out)):
        rows = pq.read_table(p).to_pylist()
        for key in dict.fromkeys((r["restart"], r["generation"]) for r in rows):
            write_generation(out, *key, [r for r in rows if (r["restart"], r["generation"]) == key])
        p.unlink()


def test_a_directory_of_per_generation_files_resumes_to_mains_table_and_ranking(tmp_path):
    """The earlier format, a file per generation, read and resumed: with restart 0's
    generation 1 and every restart's generation 3 gone, the resume evaluates those (4 files
    of 8) and writes its round files beside the older ones; the table and the ranking are
    main's. A generation stored twice (a round file and a generation file) is refused."""
    from synergrasp.errors import InputError
    from synergrasp.plan.store import Stored, gen_name

    res = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "a", **KW)
    as_generation_files(res.out)
    cand = res.out / "candidates"
    assert len(list(cand.glob("gen-*.parquet"))) == 12 and not list(cand.glob("round-*"))
    for key in [(0, 1), (0, 3), (1, 3), (2, 3)]:
        (cand / gen_name(*key)).unlink()
    again = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=res.out, resume=True, **KW)
    assert (again.evaluated, again.replayed) == (32, 64)
    assert sorted(p.name for p in cand.glob("round-*")) == [
        "round-000-00001.parquet",
        "round-000-00003.parquet",
    ]
    assert (table_digest(again.out), ranking_digest(again)) == (TABLE_SHA, RANKING_SHA)
    write_from = next(stored_files(res.out))[0]  # gen-000-00000: copy it as a round's
    (cand / "round-000-00000.parquet").write_bytes(write_from.read_bytes())
    with pytest.raises(InputError, match="restart 0 generation 0 is stored twice"):
        Stored(res.out)
