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
from synergrasp.io.dirlock import BUSY
from synergrasp.plan import plan_grasps, read_candidates
from synergrasp.plan import store as store_mod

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


@pytest.fixture(scope="module")
def threads_client():
    """A Dask cluster of two single-threaded workers in this process (threads): a patched
    function of plan.cluster is the one the workers call."""
    pytest.importorskip("distributed")
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_a_failed_dask_task_keeps_every_other_tasks_finished_generations(
    threads_client, tmp_path, monkeypatch
):
    """Four restarts on two workers (groups {0, 2} and {1, 3}, four rounds per task); the
    objective fails for restart 1's generation 2, in group 1's first task, while group 0's
    second task is in flight (the two wait for each other; group 0's then goes on for 1 s). The run raises that error,
    noted with the group; every generation another task evaluated is on disk (group 0's task
    in flight is waited for and written); the failed task's own rounds are not. A resume then evaluates only what is missing and gives the uninterrupted run's table."""
    import numpy as np

    from synergrasp.plan import cluster
    from synergrasp.plan.store import stored_generations

    real, completed, waited = cluster.evaluate_round, [], []
    started, failing = threading.Event(), threading.Event()

    def flaky(problem, Us, method, keys):
        if (1, 2) in keys:  # fails once group 0's second task is running
            waited.append(started.wait(60))
            failing.set()
            raise RuntimeError("objective failed for restart 1")
        if (0, 4) in keys:  # group 0's second task goes on past the failure (by 1 s)
            started.set()
            waited.append(failing.wait(60))
            time.sleep(1.0)
        done = real(problem, Us, method, keys)
        completed.extend(keys)
        return done

    monkeypatch.setattr(cluster, "evaluate_round", flaky)
    kw = {"budget": 192, "seed": 3, "restarts": 4, "n_best": 1}
    out = tmp_path / "d"
    with pytest.raises(RuntimeError, match="objective failed for restart 1") as info:
        plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=out, client=threads_client, **kw)
    assert info.value.__notes__ == [
        "plan: the Dask task of group 1 of 2 (restarts 1, 3) failed; the generations every "
        "other task finished are written, so --resume evaluates only the rest"
    ]
    assert waited == [True, True]
    others = {(r, g) for r in (0, 2) for g in range(6)}  # 48 each: 6 generations of 8 (d = 5)
    assert set(completed) == others | {(1, 0), (1, 1), (3, 0), (3, 1)}  # the failed task's too
    assert stored_generations(out) == others
    on_disk = len(read_candidates(out))
    monkeypatch.setattr(cluster, "evaluate_round", real)
    again = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=out, resume=True, **kw)
    assert (again.evaluated, again.replayed) == (192 - on_disk, on_disk)
    ref = plan_grasps(TEMPLATE, SPHERE, 2, "barrier", out=tmp_path / "ref", **kw)
    da, dr = read_candidates(again.out), read_candidates(ref.out)
    np.testing.assert_array_equal(np.stack(da["u"]), np.stack(dr["u"]))
    np.testing.assert_allclose(da["loss"], dr["loss"], rtol=1e-9)
    assert list(da["status"]) == list(dr["status"]) and again.reasons == ref.reasons


def test_the_cli_puts_an_errors_notes_on_its_one_line(tmp_path, monkeypatch, capsys):
    """An error of purpose raised with notes (here the search's InputError, with the note that
    writing the files failed too; on a cluster the note naming the failed group) is one line
    on stderr, notes after the message, exit 2."""
    from synergrasp.plan import search

    def no_disk(table, path):
        raise OSError(28, "No space left on device")

    real, calls = search.evaluate_round, []

    def second_fails(*args, **kwargs):  # the first round's file is queued (and fails)
        calls.append(1)
        if len(calls) == 2:
            raise InputError("--resume: restart 0 generation 1 on disk is not what ...")
        return real(*args, **kwargs)

    monkeypatch.setattr(store_mod, "_write_table", no_disk)
    monkeypatch.setattr(search, "evaluate_round", second_fails)
    args = ["plan", str(TEMPLATE), "--object", SPHERE, "--synergies", "2", "--budget", "24"]
    assert main([*args, "--restarts", "1", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert capsys.readouterr().err == (
        "synergrasp: error: --resume: restart 0 generation 1 on disk is not what ...; also, "
        "writing the candidate files failed: OSError: [Errno 28] No space left on device\n"
    )


def test_the_cli_puts_the_notes_of_a_numerical_error_on_its_line_too(tmp_path, monkeypatch, capsys):
    """A ValueError (numpy's LinAlgError, from a Dask task's objective) carries the note naming
    the failed group too: the CLI's one line keeps it (it printed only the error before)."""
    import numpy as np

    import synergrasp.plan as plan_pkg

    def fails(*args, **kwargs):
        exc = np.linalg.LinAlgError("Singular matrix")
        exc.add_note("plan: the Dask task of group 1 of 2 (restarts 1, 3) failed; ...")
        raise exc

    monkeypatch.setattr(plan_pkg, "plan_grasps", fails)
    args = ["plan", str(TEMPLATE), "--object", SPHERE, "--synergies", "2", "--budget", "24"]
    assert main([*args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert capsys.readouterr().err == (
        "synergrasp: error: LinAlgError: Singular matrix; plan: the Dask task of group 1 of 2 "
        "(restarts 1, 3) failed; ...\n"
    )


def test_a_dask_tasks_result_pickles_to_the_bytes_of_what_it_holds():
    """plan.cluster.advance on group 0 of 8 restarts on 2 workers (4 restarts, 4 rounds of 4
    generations of 8): the task pickled (protocol 5, out-of-band buffers counted, as Dask
    sends it) is at most 1.1 times what it holds: its rows' bytes (Table.nbytes) and the
    restarts and the rounds' summaries pickled alone; its table at most 1.1 times its rows.
    Before, each generation's rows were a slice of its round's table and pickled the round's
    whole buffers (benchmarks/bench_plan_task_bytes.py: 4.7 times the rows). The rounds
    unpacked in the driver are the rounds' rows: their keys' restarts and generations, row
    for row, in order."""
    import pickle

    import numpy as np

    from synergrasp.plan import cluster
    from synergrasp.plan.planner import make_problem
    from synergrasp.plan.search import Restart

    def sent(obj) -> int:
        frames: list = []
        head = pickle.dumps(obj, protocol=5, buffer_callback=frames.append)
        return len(head) + sum(memoryview(f).nbytes for f in frames)

    problem, _, _ = make_problem(TEMPLATE, SPHERE, 2, "barrier")
    assert problem.space.dim == 5  # generations of 8
    group = [Restart("cma", 5, 0, r, 600) for r in range(0, 8, 2)]
    task = cluster.advance(problem, group, "cma", 4, set())
    assert len(task.rounds) == 4 and task.table.num_rows == 4 * 4 * 8
    held = task.table.nbytes + sent(task.group) + sent(task.rounds)
    assert sent(task) <= 1.1 * held
    assert sent(task.table) <= 1.1 * task.table.nbytes
    back = pickle.loads(pickle.dumps(task, protocol=5))
    for g, r in enumerate(back.unpacked()):
        assert r.keys == [(restart, g) for restart in (0, 2, 4, 6)]
        want = np.repeat(np.array(r.keys), [len(e.losses) for e in r.generations], axis=0)
        got = np.column_stack([r.table.column("restart"), r.table.column("generation")])
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(
            r.table.column("loss").to_numpy(), np.concatenate([e.losses for e in r.generations])
        )
