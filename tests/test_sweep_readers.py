"""A sweep's output directory reads as one dataset with pandas, pyarrow, polars and DuckDB, and
the manifest in the chunk files' metadata keeps resume working (issue 10)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from synergrasp.errors import InputError
from synergrasp.sweep import COLUMNS, load_sweep, read_manifest, read_results, run_sweep

from .test_sweep import SMALL  # 2,100 problems in two chunks

ROOT = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("readers")
    shutil.copy(ROOT / "examples" / "grasps" / "precision_sphere.toml", tmp / "precision.toml")
    (tmp / "s.toml").write_text(SMALL)
    sw = load_sweep(tmp / "s.toml")
    run_sweep(sw, tmp / "out", progress=False)
    return sw, tmp / "out", read_results(tmp / "out")


def test_directory_holds_only_chunk_files(swept):
    sw, out, _ = swept
    n_chunks = sw.chunk_bounds().size - 1
    assert n_chunks == 2
    assert sorted(p.name for p in out.iterdir()) == [f"chunk-{i:06d}.parquet" for i in range(2)]


def _check_same(df, ref):
    """``df`` (pandas) equals the runner's own reading ``ref``, column by column, exactly."""
    df = df.sort_values("problem", kind="stable").reset_index(drop=True)
    assert list(df.columns) == list(COLUMNS) == list(ref.columns)
    assert len(df) == len(ref) == 3 * 2 * 2 * (10 + 45 + 120)
    for col in COLUMNS:
        if col == "f":
            a = [None if v is None else list(v) for v in df[col]]
            b = [None if v is None else list(v) for v in ref[col]]
            assert a == b
        elif df[col].to_numpy().dtype == object:  # strings with nulls (None or NaN for null)
            a = [None if not isinstance(v, str) else v for v in df[col]]
            b = [None if not isinstance(v, str) else v for v in ref[col]]
            assert a == b, col
        else:
            np.testing.assert_array_equal(df[col].to_numpy(), ref[col].to_numpy(), err_msg=col)


def test_pandas_reads_the_directory(swept):
    import pandas as pd

    _, out, ref = swept
    _check_same(pd.read_parquet(out), ref)


def test_pyarrow_dataset_reads_the_directory(swept):
    import pyarrow.dataset as ds

    _, out, ref = swept
    dset = ds.dataset(out, format="parquet")
    assert len(dset.files) == 2
    _check_same(dset.to_table().to_pandas(), ref)


def test_polars_reads_the_directory(swept):
    pl = pytest.importorskip("polars")
    _, out, ref = swept
    df = pl.read_parquet(out)
    assert df.height == len(ref) and df.columns == list(COLUMNS)
    assert df["f"].dtype == pl.Array(pl.Float64, 9)
    # an aggregate computed by polars equals the same computed by pandas on the runner's reading
    got = df.group_by("cost", "mu").agg(pl.col("value").sum()).sort("cost", "mu")
    want = ref.groupby(["cost", "mu"])["value"].sum().reset_index()
    np.testing.assert_allclose(got["value"].to_numpy(), want["value"].to_numpy(), rtol=1e-12)
    _check_same(df.to_pandas(), ref)


def test_duckdb_reads_the_directory(swept):
    duckdb = pytest.importorskip("duckdb")
    _, out, ref = swept
    con = duckdb.connect()
    rows = con.execute(
        "SELECT cost, closure, count(*), sum(value) FROM read_parquet(?) "
        "GROUP BY cost, closure ORDER BY cost, closure",
        [str(out)],
    ).fetchall()
    want = ref.groupby(["cost", "closure"]).agg(n=("problem", "size"), v=("value", "sum"))
    assert [(c, k, n) for c, k, n, _ in rows] == [(c, k, int(r.n)) for (c, k), r in want.iterrows()]
    np.testing.assert_allclose([v or 0.0 for *_, v in rows], want["v"].to_numpy(), rtol=1e-12)
    table = con.sql(f"SELECT * FROM read_parquet('{out}')").to_arrow_table()
    _check_same(table.to_pandas(), ref)


def test_manifest_is_in_every_chunk(swept):
    sw, out, _ = swept
    man = read_manifest(out)
    assert man["digest"] == sw.digest and man["n_problems"] == sw.n_problems == 2100
    assert man["n_chunks"] == 2 and man["chunk_size"] == 1000 and man["name"] == "small"
    for p in sorted(out.glob("chunk-*.parquet")):
        assert json.loads(pq.read_schema(p).metadata[b"synergrasp.sweep"]) == man


def test_foreign_parquet_file_is_refused(tmp_path, swept):
    sw, out, _ = swept
    other = tmp_path / "other"
    other.mkdir()
    table = pq.read_table(out / "chunk-000000.parquet").replace_schema_metadata({})
    pq.write_table(table, other / "chunk-000000.parquet")
    with pytest.raises(InputError) as exc:
        run_sweep(sw, other, resume=True, progress=False)
    assert str(exc.value) == (
        f"--out {other}: chunk-000000.parquet is not a synergrasp sweep chunk (no readable "
        "manifest: KeyError); choose an empty directory"
    )


def test_resume_on_an_empty_directory_runs_everything(tmp_path, swept):
    sw, _, ref = swept
    rep = run_sweep(sw, tmp_path / "fresh", resume=True, progress=False)
    assert (rep.ran, rep.skipped) == (2, 0)
    _check_same(read_results(tmp_path / "fresh"), ref)
