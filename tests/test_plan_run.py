"""A whole planner run's bookkeeping: the ranking kept in memory (plan.store.Tally) is the one
the candidate files give, after a resume too; the writer's queue counted in rounds; the set-up
and ranking times reported beside the search's."""

from __future__ import annotations

import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")
pytest.importorskip("pyarrow")

from synergrasp.plan import plan_grasps, read_candidates
from synergrasp.plan import store as store_mod
from synergrasp.plan.planner import make_problem
from synergrasp.plan.store import GenerationWriter, rows_of, stored_generations, table_of

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
SPHERE = "sphere:r=0.035"
KW: dict = {"budget": 96, "seed": 2, "restarts": 3, "n_best": 4}


def from_files(out: Path, n_best: int):
    """The ranking as read back from the files (pandas' stable sort of the accepted rows on
    loss, restart, generation, index; the first n_best distinct candidates) and the statuses."""
    df = read_candidates(out)
    ok = df[df["status"] == "ok"].sort_values(
        ["loss", "restart", "generation", "index"], kind="stable"
    )
    picked, seen = [], set()
    for _, row in ok.iterrows():
        key = np.asarray(row["u"], float).tobytes()
        if key in seen:
            continue
        seen.add(key)
        picked.append(row)
        if len(picked) == n_best:
            break
    return df, picked


def assert_ranked_as_the_files(res, n_best: int = KW["n_best"]) -> None:
    df, picked = from_files(res.out, n_best)
    assert list(res.reasons.items()) == list(Counter(df["status"]).items())  # order too
    assert res.accepted == int((df["status"] == "ok").sum()) > n_best
    assert len(res.best) == n_best
    for b, row in zip(res.best, picked, strict=True):
        assert (b.restart, b.generation, b.index) == (
            int(row["restart"]),
            int(row["generation"]),
            int(row["index"]),
        )
        np.testing.assert_array_equal(b.u, np.asarray(row["u"], float))
        assert b.quality == pytest.approx(row["quality"], rel=1e-9)  # re-evaluated
    qualities = [b.quality for b in res.best]
    assert qualities == sorted(qualities, reverse=True)  # barrier: larger is better


def test_the_ranking_kept_in_memory_is_the_files_ranking_after_a_resume_too(tmp_path):
    a = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "a", **KW)
    assert a.evaluated == 96 and a.replayed == 0
    assert_ranked_as_the_files(a)
    # kill: the last two rounds' files lost (generations 2 and 3 of the three restarts); the
    # resumed run tallies the replayed generations from their files and the rest as it
    # evaluates them
    cand = a.out / "candidates"
    lost = sorted(cand.glob("round-*.parquet"))[-2:]
    assert [p.name for p in lost] == ["round-000-00002.parquet", "round-000-00003.parquet"]
    for p in lost:
        p.unlink()
    c = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=a.out, resume=True, **KW)
    assert c.evaluated == 6 * 8 and c.replayed == 96 - 6 * 8
    assert_ranked_as_the_files(c)
    assert [b.u.tolist() for b in c.best] == [b.u.tolist() for b in a.best]
    assert c.reasons == a.reasons


def test_set_up_and_ranking_times_are_reported_beside_the_search():
    t0 = time.perf_counter()
    res = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", budget=16, restarts=1, n_best=1)
    wall = time.perf_counter() - t0
    parts = (res.setup_seconds, res.seconds, res.rank_seconds)
    assert all(np.isfinite(parts)) and min(parts) > 0
    assert sum(parts) <= wall


@pytest.fixture
def gated(monkeypatch):
    """Each file write waits for ``gate``; the names written, in order."""
    gate, written, real = threading.Event(), [], store_mod._write_table

    def write(table, path):
        assert gate.wait(30)
        real(table, path)
        written.append(path.name)

    monkeypatch.setattr(store_mod, "_write_table", write)
    return gate, written


def test_the_writers_queue_holds_rounds_in_order(gated, tmp_path):
    """BACKLOG rounds of 8 generations queue without waiting while no file can be written;
    the next round waits until the disk goes on; every file lands in submit order."""
    gate, written = gated
    (tmp_path / "candidates").mkdir()
    problem, _, _ = make_problem(TEMPLATE, SPHERE, 2, "f2")
    U = np.random.default_rng(4).uniform(-1, 1, (4, problem.space.dim))
    evs = [problem.evaluate(u) for u in U]
    rounds = [
        [(r, g, table_of(rows_of(evs, problem, "cma", r, g))) for r in range(8)]
        for g in range(GenerationWriter.BACKLOG + 1)
    ]
    writer = GenerationWriter(tmp_path)
    first = threading.Thread(target=lambda: [writer.submit_tables(t) for t in rounds[:-1]])
    first.start()
    first.join(30)
    assert not first.is_alive() and written == []  # queued, nothing written, no wait
    last = threading.Thread(target=writer.submit_tables, args=(rounds[-1],))
    last.start()
    last.join(0.2)
    assert last.is_alive()  # BACKLOG rounds queued: the next one waits for the oldest
    gate.set()
    last.join(30)
    writer.close()
    order = [store_mod.round_name(t[0][0], t[0][1]) for t in rounds]  # a file per round
    assert written == order
    assert stored_generations(tmp_path) == {(r, g) for t in rounds for r, g, _ in t}


@pytest.fixture(scope="module")
def client():
    """Two single-threaded workers of the planner's own LocalCluster (plan.cluster)."""
    pytest.importorskip("distributed")
    from dask.distributed import Client

    from synergrasp.plan.cluster import local_cluster

    with local_cluster(2) as cluster, Client(cluster) as c:
        yield c


def test_the_planners_workers_keep_glibcs_heap_trimming(client):
    """Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in the workers it spawns (a default
    LocalCluster's workers have it); the planner's cluster leaves the process's own value."""
    import os

    from dask.distributed import Client, LocalCluster

    here = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    got = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert len(got) == 2 and set(got.values()) == {here}
    if here is None:
        with (
            LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as plain,
            Client(plain) as c,
        ):
            assert set(c.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_")).values()) == {
                "65536"
            }


def test_restarts_advanced_on_workers_ask_the_in_process_candidates(client, tmp_path, monkeypatch):
    """Two restarts of 48 (d = 5: six generations of 8, the last one elitist) on two workers,
    ROUNDS = 3 rounds per task (not the default 4: generations 0-2 and 3-5): a restart is
    pickled to a worker between tasks and its elitist recombines a genotype found in an
    earlier task. The candidates are the
    in-process run's exactly (a generation asked in this process and told on a worker is
    told without its genotypes, pycma's archive being keyed by a per-process hash, and asks
    others from generation 1 on); then a resume on the workers with a gap in the files
    (restart 0's generation 2, restart 1's last two) evaluates exactly those."""
    from synergrasp.plan import cluster

    monkeypatch.setattr(cluster, "ROUNDS", 3)
    kw = {"budget": 96, "seed": 1, "restarts": 2, "n_best": 2}
    a = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "a", **kw)
    d = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "d", client=client, **kw)
    da, dd = read_candidates(a.out), read_candidates(d.out)
    assert len(da) == len(dd) == 96 and d.evaluated == 96
    np.testing.assert_array_equal(np.stack(dd["u"]), np.stack(da["u"]))
    np.testing.assert_allclose(dd["loss"], da["loss"], rtol=1e-12)
    assert list(dd["status"]) == list(da["status"]) and d.reasons == a.reasons
    assert [b.u.tolist() for b in d.best] == [b.u.tolist() for b in a.best]
    cand = d.out / "candidates"
    # a group of one restart per worker: a round's file is one generation
    gone = [cand / "round-000-00002.parquet", *sorted(cand.glob("round-001-*"))[-2:]]
    assert all(p.exists() for p in gone)
    for p in gone:
        p.unlink()
    c = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=d.out, resume=True, client=client, **kw)
    assert c.evaluated == 3 * 8 and c.replayed == 96 - 3 * 8
    dc = read_candidates(c.out)
    np.testing.assert_array_equal(np.stack(dc["u"]), np.stack(da["u"]))
    np.testing.assert_allclose(dc["loss"], da["loss"], rtol=1e-9)
    assert_ranked_as_the_files(c, 2)


def test_files_of_the_default_parquet_options_read_with_the_new_ones(tmp_path):
    """A run directory started by an earlier version (files with pyarrow's default options:
    snappy, dictionary pages, statistics) reads back beside files of store.WRITE_OPTIONS: the
    same schema, the same values, the stored losses a resume tells."""
    import pyarrow.parquet as pq

    from synergrasp.plan.store import WRITE_OPTIONS, read_generation, write_generation

    assert WRITE_OPTIONS == {
        "compression": "none",
        "use_dictionary": False,
        "write_statistics": False,
    }
    problem, _, _ = make_problem(TEMPLATE, SPHERE, 2, "barrier")
    U = np.random.default_rng(7).uniform(-1, 1, (8, problem.space.dim))
    rows = rows_of([problem.evaluate(u) for u in U], problem, "cma", 0, 0)
    (tmp_path / "candidates").mkdir()
    pq.write_table(table_of(rows), tmp_path / "candidates" / "gen-000-00000.parquet")
    write_generation(tmp_path, 0, 1, [{**r, "generation": 1} for r in rows])
    old = pq.ParquetFile(tmp_path / "candidates" / "gen-000-00000.parquet").metadata
    new = pq.ParquetFile(tmp_path / "candidates" / "gen-000-00001.parquet").metadata
    assert old.row_group(0).column(0).compression == "SNAPPY"
    assert new.row_group(0).column(0).compression == "UNCOMPRESSED"
    assert not new.row_group(0).column(0).is_stats_set
    df = read_candidates(tmp_path)
    assert list(df["generation"]) == [0] * 8 + [1] * 8
    a, b = df[df["generation"] == 0], df[df["generation"] == 1]
    for col in ("status", "reason", "contacts", "touched", "n_contacts", "rank_G"):
        assert list(a[col]) == list(b[col]) == [r[col] for r in rows]
    np.testing.assert_array_equal(np.stack(a["u"]), np.stack(b["u"]))
    np.testing.assert_array_equal(a["quality"].to_numpy(), b["quality"].to_numpy())
    U0, l0 = read_generation(tmp_path, 0, 0)
    U1, l1 = read_generation(tmp_path, 0, 1)
    np.testing.assert_array_equal(U1, U0)
    np.testing.assert_array_equal(l1, [r["loss"] for r in rows])
    np.testing.assert_array_equal(l0, l1)


def test_a_write_error_at_close_does_not_replace_the_searchs_error(tmp_path, monkeypatch):
    """Every candidate file fails to write (OSError on the writer's thread). When the search
    raises (here an InputError in its second round) the InputError is what propagates, the
    write error attached as a note; when the search itself succeeds the write error is raised."""
    from synergrasp.errors import InputError
    from synergrasp.plan import search

    def no_disk(table, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store_mod, "_write_table", no_disk)
    kw = {"budget": 24, "seed": 2, "restarts": 1, "n_best": 1}
    with pytest.raises(OSError, match="No space left on device"):
        plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "a", **kw)
    real, calls = search.evaluate_round, []

    def second_fails(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise InputError("--resume: restart 0 generation 1 on disk is not what ...")
        return real(*args, **kwargs)

    monkeypatch.setattr(search, "evaluate_round", second_fails)
    with pytest.raises(InputError, match="restart 0 generation 1 on disk") as info:
        plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "b", **kw)
    assert info.value.__notes__ == [
        "also, writing the candidate files failed: OSError: [Errno 28] No space left on device"
    ]
    assert len(calls) == 2
