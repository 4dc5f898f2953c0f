"""A sweep on a real Dask cluster survives losing a worker (issue 10).

The test starts ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (free ports,
no dashboards, each in its own process group), runs ``synergrasp sweep --scheduler`` in a
subprocess, kills one worker's whole process group (nanny and worker, SIGKILL) once some chunks
are written, and checks that the sweep finishes with a dataset identical to the in-process run.
Every process is killed at the end whatever happens; every wait has a timeout.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from synergrasp.cli.app import main
from synergrasp.sweep import load_sweep, read_results, run_sweep

from .test_sweep import BIG, _frames_equal

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
DASK = [sys.executable, "-m", "dask"]  # the `dask` command of this environment
HOST = "127.0.0.1"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT / "src"))


@contextmanager
def _processes():
    """Started processes (each in its own session); all killed, by process group, on exit."""
    procs: list[subprocess.Popen] = []
    try:
        yield procs
    finally:
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def _start(procs, args, log: Path) -> subprocess.Popen:
    fh = log.open("wb")
    p = subprocess.Popen(
        args,
        env=_env(),
        stdout=fh,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        cwd=log.parent,
    )
    procs.append(p)
    return p


def _wait_for(predicate, timeout: float, what: str, procs=()) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        dead = [p.args[:2] for p in procs if p.poll() is not None]
        assert not dead, f"exited while waiting for {what}: {dead}"
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _n_workers(address: str) -> int:
    from distributed import Client

    with Client(address, timeout="10s") as c:
        return len(c.scheduler_info()["workers"])


def _holders(address: str, prefix: str) -> set[str]:
    """Names of the workers that hold a key starting with ``prefix``."""
    from distributed import Client

    with Client(address, timeout="10s") as c:
        names = {a: w["name"] for a, w in c.scheduler_info()["workers"].items()}
        who_has = c.who_has()
    return {
        str(names[a]) for k, addrs in who_has.items() if str(k).startswith(prefix) for a in addrs
    }


def test_sweep_survives_a_killed_worker(tmp_path):
    shutil.copy(ROOT / "examples" / "grasps" / "power_six_contacts.toml", tmp_path / "power.toml")
    # more chunks than the two workers finish before the kill
    sweep_path = tmp_path / "s.toml"
    sweep_path.write_text(BIG.replace("mu = [0.5, 1.0]", "mu = [0.5, 1.0, 1.5]"))
    sw = load_sweep(sweep_path)
    n_chunks = sw.chunk_bounds().size - 1
    assert n_chunks >= 20
    run_sweep(sw, tmp_path / "ref", progress=False)
    ref = read_results(tmp_path / "ref")

    port = _free_port()
    address = f"tcp://{HOST}:{port}"
    out = tmp_path / "cluster"
    with _processes() as procs:
        sched = _start(
            procs,
            [*DASK, "scheduler", "--host", HOST, "--port", str(port), "--no-dashboard"],
            tmp_path / "scheduler.log",
        )
        worker = [
            *DASK,
            "worker",
            address,
            "--host",
            HOST,
            "--nthreads",
            "1",
            "--nworkers",
            "1",
            "--no-dashboard",
            "--death-timeout",
            "60",
        ]
        workers = [
            _start(procs, [*worker, "--name", f"w{i}"], tmp_path / f"worker{i}.log")
            for i in range(2)
        ]
        _wait_for(lambda: _n_workers(address) == 2, 120, "two workers", procs)
        run = _start(
            procs,
            [
                sys.executable,
                "-m",
                "synergrasp",
                "sweep",
                str(sweep_path),
                "--out",
                str(out),
                "--scheduler",
                address,
                "--no-progress",
            ],
            tmp_path / "sweep.log",
        )
        chunks = lambda: len(list(out.glob("chunk-*.parquet")))  # noqa: E731
        _wait_for(lambda: chunks() >= 2, 300, "the first chunks", [sched, *workers, run])
        # kill a worker that holds the sweep the chunks read: the scheduler's active memory
        # manager keeps one replica of it, and losing that replica once cancelled every chunk
        # ("already forgotten") when the sweep went out as scattered data
        prefix = f"sweep-{sw.digest[:12]}-spec"
        _wait_for(lambda: _holders(address, prefix), 60, "the sweep on a worker", procs)
        victim = 0 if "w0" in _holders(address, prefix) else 1
        os.killpg(workers[victim].pid, signal.SIGKILL)  # nanny and worker
        workers[victim].wait(timeout=30)
        killed_at = chunks()
        assert killed_at < n_chunks, "the worker must be killed part-way"
        assert run.wait(timeout=600) == 0, (tmp_path / "sweep.log").read_text()[-3000:]
        assert _n_workers(address) == 1
    assert chunks() == n_chunks
    _frames_equal(read_results(out), ref)
    sched_log = (tmp_path / "scheduler.log").read_text()
    assert any("Remove worker" in ln and f"name: w{victim}" in ln for ln in sched_log.splitlines())
    log = (tmp_path / "sweep.log").read_text()
    assert f"{sw.n_problems} problems in {n_chunks} chunks ({n_chunks} run now" in log


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path, capsys):
    shutil.copy(ROOT / "examples" / "grasps" / "power_six_contacts.toml", tmp_path / "power.toml")
    (tmp_path / "s.toml").write_text(BIG)
    address = f"tcp://{HOST}:{_free_port()}"  # nothing listens there
    code = main(
        [
            "sweep",
            str(tmp_path / "s.toml"),
            "--out",
            str(tmp_path / "out"),
            "--scheduler",
            address,
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith(
        f"synergrasp: error: --scheduler {address!r}: cannot connect to a Dask scheduler ("
    )
    assert err.rstrip().endswith(
        "give the address a running scheduler prints, e.g. tcp://10.0.0.5:8786"
    )


def test_zero_workers_is_refused_not_taken_for_in_process(tmp_path):
    """``workers=0`` (a likely slip for "no cluster") is refused where every runner reaches its
    workers (``synergrasp._dask.dask_client``) and by the planner before it touches ``--out``;
    it used to run the planner in process without a word, while a sweep refused it."""
    from synergrasp._dask import dask_client
    from synergrasp.errors import InputError

    msg = "--workers: expected a number of processes >= 1, got 0"
    with pytest.raises(InputError) as err:
        dask_client(0, None)
    assert str(err.value) == msg
    assert dask_client(None, None) == (None, None)  # no cluster asked for: in process
    pytest.importorskip("cma")
    pytest.importorskip("coal")
    from synergrasp.plan import plan_grasps

    template = (
        Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
    )
    out = tmp_path / "o"
    with pytest.raises(InputError) as err:
        plan_grasps(template, "sphere:r=0.035", 2, budget=8, out=out, workers=0, progress=False)
    assert str(err.value) == msg and not out.exists()
