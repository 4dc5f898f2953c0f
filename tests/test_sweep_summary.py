"""The streamed sweep summary equals the in-memory pandas one, and its exact median (histogram
refinement over the chunk files) equals numpy's on hard cases (issue 10: bounded memory)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from synergrasp.sweep import load_sweep, read_results, run_sweep, summary
from synergrasp.sweep.summary import group_stats, summary_table

from .test_sweep import SMALL

ROOT = Path(__file__).parents[1]


def _pandas_summary(df) -> str:
    """The summary computed in memory with pandas (the runner's former implementation)."""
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


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("summary")
    shutil.copy(ROOT / "examples" / "grasps" / "precision_sphere.toml", tmp / "precision.toml")
    (tmp / "s.toml").write_text(SMALL)
    run_sweep(load_sweep(tmp / "s.toml"), tmp / "out", progress=False)
    return tmp / "out"


@pytest.mark.parametrize(("bins", "gather"), [(1024, 1 << 16), (4, 3), (2, 1)])
def test_streamed_summary_equals_pandas(out, monkeypatch, bins, gather):
    """Over the chunk files, with the default settings and with tiny bins/gather limits that
    force several refinement passes, the text equals the in-memory pandas summary."""
    monkeypatch.setattr(summary, "BINS", bins)
    monkeypatch.setattr(summary, "GATHER", gather)
    df = read_results(out)
    want = _pandas_summary(df)
    assert summary_table(out) == want
    assert summary_table(df) == want
    assert len(want.splitlines()) == 1 + 2 * 3  # costs f2, finf x sizes 1, 2, 3


def _frame(rng) -> pd.DataFrame:
    groups = {
        "normal": rng.normal(size=1001),
        "even": rng.normal(size=1000) * 1e6,
        "ties": np.round(rng.normal(size=777), 1),
        "same": np.full(500, 3.25),
        "ulps": np.array([np.nextafter(1.0, 2.0) if i % 3 else 1.0 for i in range(300)]),
        "two": np.array([-5.0, 7.0]),
        "one": np.array([42.0]),
        "none": np.full(10, np.nan),
        "holes": np.where(rng.random(400) < 0.5, np.nan, rng.exponential(size=400)),
    }
    parts = []
    for i, (name, v) in enumerate(groups.items()):
        parts.append(
            pd.DataFrame(
                {
                    "cost": name,
                    "s": i + 1,
                    "closure": "force_closure",
                    "gfo": "optimal",
                    "value": v,
                    "gfo_solver": "batched",
                    "closure_solver": "batched",
                }
            )
        )
    return pd.concat(parts, ignore_index=True).sample(frac=1.0, random_state=1)


@pytest.mark.parametrize(("bins", "gather"), [(1024, 1 << 16), (8, 16), (2, 1), (3, 2)])
def test_exact_median_matches_numpy(monkeypatch, bins, gather):
    monkeypatch.setattr(summary, "BINS", bins)
    monkeypatch.setattr(summary, "GATHER", gather)
    df = _frame(np.random.default_rng(5))
    got = group_stats(df)
    for (cost, s), g in got.items():
        v = df.loc[(df["cost"] == cost) & (df["s"] == s), "value"].dropna().to_numpy()
        assert g.n_value == v.size
        if v.size:
            assert g.median == np.median(v), (cost, bins, gather)  # exact, not approximate
            assert (g.v_min, g.v_max) == (v.min(), v.max())
        else:
            assert np.isnan(g.median)


def test_summary_reads_one_chunk_at_a_time(out, monkeypatch):
    """Every frame the summary handles holds at most one chunk's rows."""
    import pyarrow.parquet as pq

    sizes = []
    real = pq.read_table

    def spy(path, columns=None):
        t = real(path, columns=columns)
        sizes.append(t.num_rows)
        return t

    monkeypatch.setattr(pq, "read_table", spy)
    summary_table(out)
    chunk_rows = [pq.read_metadata(p).num_rows for p in sorted(out.glob("chunk-*.parquet"))]
    assert max(sizes) == max(chunk_rows) and len(sizes) >= 2 * len(chunk_rows)
