"""A planner run's finished work is never lost or corrupted by what happens beside it: a second
run in the same directory (io.dirlock), a failed Dask task (plan.cluster), and what a task
sends back (compact tables, not slices carrying the whole round's buffers)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")
pytest.importorskip("pyarrow")

from synergrasp.cli.app import main
from synergrasp.errors import InputError
from synergrasp.plan import plan_grasps, read_candidates
from synergrasp.plan import store as store_mod
from synergrasp.plan.planner import BUSY

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
SPHERE = "sphere:r=0.035"
KW: dict = {"budget": 48, "seed": 2, "restarts": 3, "n_best": 1}


def _tmps(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "candidates").iterdir() if p.name.endswith(".tmp"))


def test_a_second_run_in_a_live_runs_directory_is_refused_and_deletes_nothing(
    tmp_path, monkeypatch
):
    """A run blocked in the middle of its second file (its temporary written, not renamed);
    a second run in its directory, with --resume or without, raises at once naming the live
    run's pid, and the live run's temporary is still there; the live run then finishes with
    every candidate on disk and no temporary left."""
    out = tmp_path / "run"
    gate, entered, calls = threading.Event(), threading.Event(), []
    real = store_mod.atomic_write_bytes

    def blocking(path, write):
        calls.append(path.name)

        def slow(tmp):
            write(tmp)
            if len([c for c in calls if c.endswith(".parquet")]) == 2:
                entered.set()
                assert gate.wait(60)

        real(path, slow)

    monkeypatch.setattr(store_mod, "atomic_write_bytes", blocking)
    results: list = []
    live = threading.Thread(
        target=lambda: results.append(plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=out, **KW))
    )
    live.start()
    try:
        assert entered.wait(120)
        held = _tmps(out)
        assert held == [f".round-000-00001.parquet.{os.getpid()}.tmp"]
        msg = f"plan: {out} is in use by another run (pid {os.getpid()}); {BUSY}"
        for resume in (True, False):
            with pytest.raises(InputError) as info:
                plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=out, resume=resume, **KW)
            assert str(info.value) == msg
        assert _tmps(out) == held
    finally:
        gate.set()
        live.join(120)
    assert not live.is_alive() and len(results) == 1
    assert results[0].evaluated == 48 and len(read_candidates(out)) == 48
    assert _tmps(out) == []
    # the lock ends with the run: the directory resumes (nothing left to evaluate)
    again = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=out, resume=True, **KW)
    assert (again.evaluated, again.replayed) == (0, 48)


#: A CLI run that blocks for good in the middle of its second candidate file (its temporary
#: written, not renamed), after writing ``blocked`` beside its directory.
BLOCKED_RUN = """
import sys, time
from pathlib import Path
from synergrasp.cli.app import main
from synergrasp.plan import store

real, calls = store.atomic_write_bytes, []

def blocking(path, write):
    calls.append(path.name)
    def slow(tmp):
        write(tmp)
        if len([c for c in calls if c.endswith(".parquet")]) == 2:
            (Path(sys.argv[1]).parent / "blocked").write_text("1")
            time.sleep(600)
    real(path, slow)

store.atomic_write_bytes = blocking
sys.exit(main(sys.argv[2:]))
"""


def test_the_cli_refuses_a_live_runs_directory_and_resumes_a_killed_one(tmp_path, capsys):
    """`synergrasp plan` in a directory a live run (another process) holds: exit 2, one line
    with that process's pid, its temporary file untouched. Once that run is killed (SIGKILL:
    no clean-up of its own), its lock is gone with it: `--resume` runs, removes the killed
    run's temporary and evaluates only what is not on disk."""
    out = tmp_path / "run"
    args = ["plan", str(TEMPLATE), "--object", SPHERE, "--synergies", "2", "--budget", "48"]
    args += ["--seed", "2", "--restarts", "3", "--best", "1", "--out", str(out), "--no-progress"]
    script = tmp_path / "blocked_run.py"
    script.write_text(textwrap.dedent(BLOCKED_RUN))
    log = (tmp_path / "run.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), *args], stdout=log, stderr=subprocess.STDOUT
    )
    try:
        deadline = time.monotonic() + 180
        while not (tmp_path / "blocked").exists():
            assert proc.poll() is None, (tmp_path / "run.log").read_text()
            assert time.monotonic() < deadline, "the run did not reach its second file"
            time.sleep(0.05)
        held = _tmps(out)
        assert held == [f".round-000-00001.parquet.{proc.pid}.tmp"]
        for extra in (["--resume"], []):
            assert main([*args, *extra]) == 2
            err = capsys.readouterr().err
            assert err == (
                f"synergrasp: error: plan: {out} is in use by another run (pid {proc.pid}); "
                f"{BUSY}\n"
            )
        assert _tmps(out) == held
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait(60)
        log.close()
    assert proc.returncode == -signal.SIGKILL
    first = len(read_candidates(out))  # the first round's file, written before the block
    assert 0 < first < 48
    assert main([*args, "--resume"]) == 0
    text = capsys.readouterr().out
    assert f"plan cma: 48 candidates ({48 - first} evaluated now, {first} read back)" in text
    assert _tmps(out) == [] and len(read_candidates(out)) == 48
