"""Sweep files, the chunked runner, resume after SIGKILL and Dask."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from synergrasp.cli.app import main
from synergrasp.errors import GraspFileError, InputError
from synergrasp.sweep import load_sweep, read_results, run_sweep

ROOT = Path(__file__).parents[1]
GRASPS = ROOT / "examples" / "grasps"


def _write(tmp_path, text, name="s.toml"):
    shutil.copy(GRASPS / "power_six_contacts.toml", tmp_path / "power.toml")
    shutil.copy(GRASPS / "precision_sphere.toml", tmp_path / "precision.toml")
    p = tmp_path / name
    p.write_text(text)
    return p


SMALL = """
name = "small"
grasp = "precision.toml"
chunk_size = 1000
[subsets]
mode = "size"
k = [1, 2, 3]
from = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
[axes]
mu = [0.5, 1.0, 1.5]
f_min = [0.1, 1.0]
costs = ["f2", "finf"]
"""

BIG = """
name = "big"
grasp = "power.toml"
chunk_size = 1000
[subsets]
mode = "all"
from = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
[axes]
mu = [0.5, 1.0]
costs = ["f2", "finf"]
"""


@pytest.mark.parametrize(
    "text, message",
    [
        (
            'grasp = "power.toml"\nchunk_size = 10\n',
            "s.toml: chunk_size: expected a number >= 1000, got 10",
        ),
        (
            'grasp = "power.toml"\n[subsets]\nmode = "first"\n',
            "s.toml: subsets: mode 'first' needs 'k', a non-empty list of sizes",
        ),
        (
            'grasp = "power.toml"\n[subsets]\nmode = "all"\nk = [2]\n',
            "s.toml: subsets: mode 'all' takes no 'k' (it uses every size)",
        ),
        (
            'grasp = "power.toml"\n[axes]\nmu = [-1.0]\n',
            "s.toml: axes.mu[0]: expected a number > 0.0, got -1.0",
        ),
        (
            'grasp = "power.toml"\n[axes]\ncosts = ["f3"]\n',
            "s.toml: axes.costs[0]: expected one of 'f2', 'finf', 'tau2' or 'eta2', got 'f3'",
        ),
        (
            'grasp = "power.toml"\n[axes]\nstiffness = [1.0]\n',
            "s.toml: axes.stiffness: unknown field; check its spelling against the sweep-file reference",
        ),
        (
            "chunk_size = 2000\n",
            "s.toml: grasp: required field is missing; add it (see the sweep-file reference)",
        ),
        (
            'grasp = "nowhere.toml"\n',
            "s.toml: grasp: file 'nowhere.toml' not found (paths are relative to the sweep file)",
        ),
        (
            'grasp = "power.toml"\n[subsets]\nmode = "first"\nk = [16]\n',
            "s.toml: subsets.k: expected synergy numbers 1..15 (the grasp has 15 synergies), got 16",
        ),
        (
            'grasp = "power.toml"\n[subsets]\nmode = "size"\nk = [4]\nfrom = [1, 2, 3]\n',
            "s.toml: subsets.k: expected sizes 1..3 (the number of synergies in 'from'), got 4",
        ),
        (
            'grasp = "power.toml"\n[axes]\nf_min = [2.0]\nf_max = [1.0]\n',
            "s.toml: axes.f_min, axes.f_max: expected every f_min <= every f_max, got f_min = 2.0 "
            "> f_max = 1.0",
        ),
    ],
)
def test_sweep_file_errors(tmp_path, text, message):
    with pytest.raises(GraspFileError) as err:
        load_sweep(_write(tmp_path, text))
    assert str(err.value) == message


def test_compliant_synergies_are_refused(tmp_path):
    # the batched path builds K once per grasp (rigid synergies): a finite k_z would be ignored
    p = _write(tmp_path, 'grasp = "power.toml"\n')
    text = (tmp_path / "power.toml").read_text()
    (tmp_path / "power.toml").write_text(text.replace("k_ss = 0.1", "k_ss = 0.1\nk_z = 0.5", 1))
    with pytest.raises(GraspFileError) as err:
        load_sweep(p)
    assert str(err.value) == (
        "s.toml: grasp: 'power.toml' sets stiffness.k_z = 0.5 (compliant synergies), which "
        "sweeps do not support yet; remove k_z (rigid synergies) to sweep"
    )


def test_cli_error_is_one_line(tmp_path, capsys):
    p = _write(tmp_path, 'grasp = "power.toml"\nchunk_size = 10\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == ("synergrasp: error: s.toml: chunk_size: expected a number >= 1000, got 10\n")


def test_broken_grasp_file_of_a_sweep(tmp_path, capsys):
    p = _write(tmp_path, 'grasp = "power.toml"\n')
    text = (tmp_path / "power.toml").read_text().replace("mu = 0.5", "mu = -0.5")
    (tmp_path / "power.toml").write_text(text)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == (
        "synergrasp: error: power.toml: forces.mu: expected a number > 0.0, got -0.5\n"
    )
    assert not (tmp_path / "o").exists()


def test_sweep_axes_and_chunks(tmp_path):
    sw = load_sweep(_write(tmp_path, BIG))
    assert len(sw.subsets) == 4095 and sw.n_problems == 4095 * 4
    b = sw.chunk_bounds()
    assert b[0] == 0 and b[-1] == sw.n_problems and np.all(np.diff(b) >= 1000)
    small = load_sweep(_write(tmp_path, SMALL.replace("chunk_size = 1000", "chunk_size = 5000")))
    assert small.n_problems == 175 * 12 and list(small.chunk_bounds()) == [0, 2100]


def _frames_equal(a: pd.DataFrame, b: pd.DataFrame):
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for col in a.columns:
        if col == "f":
            fa = [None if v is None else list(v) for v in a[col]]
            fb = [None if v is None else list(v) for v in b[col]]
            assert fa == fb
        else:
            pd.testing.assert_series_equal(a[col], b[col], check_exact=True)


@pytest.mark.slow
def test_sweep_results_match_single_problem_path(tmp_path):
    sw = load_sweep(_write(tmp_path, SMALL))
    run_sweep(sw, tmp_path / "out", progress=False)
    df = read_results(tmp_path / "out")
    assert list(df["problem"]) == list(range(sw.n_problems))
    from synergrasp.forces.closure import force_closure
    from synergrasp.forces.optimize import optimize_forces

    g = sw.grasp
    rng = np.random.default_rng(0)
    for i in rng.choice(len(df), 40, replace=False):
        row = df.iloc[i]
        import dataclasses

        gi = dataclasses.replace(g, mu=row.mu, f_min=row.f_min)
        sub = [int(v) for v in row.subset.split(",")]
        assert force_closure(gi, subset=sub).status.value == row.closure
        ref = optimize_forces(gi, row.cost, subset=sub)
        assert ref.status.value == row.gfo
        if ref.value is not None:
            assert row.value == pytest.approx(ref.value, rel=1e-6)


@pytest.mark.slow
def test_resume_after_sigkill_equals_uninterrupted_run(tmp_path):
    sweep_path = _write(tmp_path, BIG)
    sw = load_sweep(sweep_path)
    n_chunks = sw.chunk_bounds().size - 1
    run_sweep(sw, tmp_path / "ref", progress=False)
    ref = read_results(tmp_path / "ref")

    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "synergrasp",
            "sweep",
            str(sweep_path),
            "--out",
            str(out),
            "--no-progress",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if out.is_dir() and len(list(out.glob("chunk-*.parquet"))) >= 2:
            break
        if proc.poll() is not None:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in out.glob("chunk-*.parquet"))
    assert 2 <= len(done) < n_chunks, "the run must be killed part-way"
    # a half-written temporary, as a kill in the middle of a write leaves it
    (out / ".chunk-000099.parquet.12345.tmp").write_bytes(b"PAR1 half written")
    with pytest.raises(InputError, match="already holds a sweep; pass --resume"):
        run_sweep(sw, out, progress=False)
    rep = run_sweep(sw, out, resume=True, progress=False)
    assert rep.skipped == len(done) and rep.ran == n_chunks - len(done)
    assert not list(out.glob(".*"))  # no temporaries left (and no lock file: the directory)
    res = read_results(out)
    assert res["problem"].is_unique and sorted(res["chunk"].unique()) == list(range(n_chunks))
    _frames_equal(res, ref)
    # a changed sweep is refused
    changed = _write(tmp_path, BIG.replace("mu = [0.5, 1.0]", "mu = [0.5, 1.1]"), "s2.toml")
    with pytest.raises(InputError, match="the sweep or its grasp file changed"):
        run_sweep(load_sweep(changed), out, resume=True, progress=False)


@pytest.mark.slow
def test_dask_local_cluster_gives_identical_results(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sw = load_sweep(_write(tmp_path, SMALL))
    assert sw.chunk_bounds().size - 1 == 2
    run_sweep(sw, tmp_path / "local", progress=False)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            run_sweep(sw, tmp_path / "dask", progress=False, client=client)
    _frames_equal(read_results(tmp_path / "local"), read_results(tmp_path / "dask"))


def test_reading_a_directory_without_chunks(tmp_path):
    with pytest.raises(InputError) as exc:
        read_results(tmp_path)
    assert str(exc.value) == (
        f"{tmp_path}: expected finished chunk files (chunk-*.parquet), got none; run the sweep "
        "into this directory first (synergrasp sweep SWEEP.toml --out DIR [--resume])"
    )


def test_a_second_sweep_in_a_live_runs_directory_stops_and_touches_nothing(tmp_path):
    """A sweep started in the ``--out`` of a live run (its lock held, as ``run_sweep`` holds it),
    with or without ``--resume``, stops (a directory lock records no pid) and leaves the live run's
    temporary alone (before the lock, ``prepare_output`` deleted it before checking anything);
    once the lock is gone, a resume removes it and runs."""
    from synergrasp.io.dirlock import BUSY, lock_directory

    sw = load_sweep(_write(tmp_path, SMALL))
    out = tmp_path / "out"
    live = lock_directory(out, "sweep", BUSY, dataset=True)
    tmp = out / ".chunk-000000.parquet.4242.tmp"
    tmp.write_bytes(b"PAR1 being written")
    msg = f"sweep: {out} is in use by another run; {BUSY}"
    for resume in (False, True):
        with pytest.raises(InputError) as err:
            run_sweep(sw, out, resume=resume, progress=False)
        assert str(err.value) == msg
        assert tmp.read_bytes() == b"PAR1 being written"
        assert not list(out.glob("chunk-*.parquet"))
    live.release()
    rep = run_sweep(sw, out, resume=True, progress=False)
    assert rep.ran == sw.chunk_bounds().size - 1 and not tmp.exists()
    assert not [p for p in tmp_path.iterdir() if "lock" in p.name]  # nothing beside it either
