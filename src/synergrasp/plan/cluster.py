"""The search's restarts on a Dask cluster: groups of restarts advanced a few rounds per task.

The restarts are dealt into one group per worker thread (restart ``r`` into group
``r mod n_groups``). A task (:func:`advance`) takes a group's restarts (their optimisers,
pickled: about 12 kB each) and runs :data:`ROUNDS` rounds on the worker: ask each restart's
next generation, evaluate them as one batch (:func:`evaluate_round`), tell each restart its
losses; it sends back the advanced restarts and each round's losses and rows (one Parquet
table for the task: :class:`Task`), never the grasp models. This process writes the files, tallies the
candidates and sends the group its next task, so the workers need no shared disk and wait on
this process once per :data:`ROUNDS` rounds instead of once per round. Measured on the
2-core machine (paradigmatic sphere, budget 4800, 8 restarts on 2 workers, under the other
sessions' load): with one round per task a worker computed 72 to 77 % of the search's time,
idle while this process told and asked its group's restarts and the scheduler passed the
next task on; with four, 82 to 86 %.

The optimisers' arithmetic is the same wherever it runs (the same NumPy, one thread), so a
run asks the same candidates on a cluster as in this process (``tests/test_plan_run.py``); losses
agree to round-off (:mod:`.search`). A killed run loses the rounds in flight (at most
:data:`ROUNDS` per group) and those queued for the disk
(:attr:`~.store.GenerationWriter.BACKLOG`); ``--resume`` evaluates them again. When a task
raises (an evaluation's error, a worker lost for good), no task is sent any more, the tasks in
flight are waited for and their rounds written, and then the error is raised with a note
naming the group: only the failed task's own rounds are evaluated again on ``--resume``. A generation
already on disk is never evaluated twice: a task stops advancing a restart whose next
generation is stored (this process replays it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._dask import dask_client, local_cluster  # noqa: F401 (plan.search and the tests import them here)
from .evaluate import PlanProblem, evaluate_generations
from .table import round_table, summary

#: Rounds (a group's generations evaluated together, told and asked again) per task.
ROUNDS = 4


@dataclass(frozen=True)
class Evaluated:
    """One generation of a round: the losses (m,), the statuses and the accepted rows
    (:func:`~.table.summary`)."""

    losses: np.ndarray
    statuses: list
    ok: list


@dataclass(frozen=True)
class Round:
    """A round as :func:`evaluate_round` returns it: the (restart, generation) ``keys``, their
    :class:`Evaluated` in the same order, and one Parquet table of all their rows, generation
    after generation (:func:`~.table.round_table`; None in a :class:`Task`, which holds its
    rounds' rows as one table)."""

    keys: list
    generations: list
    table: Any = None


@dataclass(frozen=True)
class Task:
    """What a task (:func:`advance`) sends back: the advanced restarts, its rounds (without
    their tables) and every round's rows as one table, round after round.

    One table for the task, not one per round or per generation: a pyarrow slice pickles
    the whole buffers it points into (each generation's slice of a round's table carried the
    round's columns: 4.8 times the bytes of its rows with four restarts per group), and each
    table pickles its schema and column types (about 3 kB for the 21 columns, 19 % on a
    round of 32 rows). ``benchmarks/bench_plan_task_bytes.py`` prints the bytes."""

    group: list
    rounds: list
    table: Any = None

    def unpacked(self) -> list[Round]:
        """The rounds with their tables: zero-copy slices of :attr:`table` (in this process,
        not pickled again)."""
        out, start = [], 0
        for r in self.rounds:
            n = sum(len(e.losses) for e in r.generations)
            out.append(Round(r.keys, r.generations, self.table.slice(start, n)))
            start += n
        return out


def evaluate_round(problem: PlanProblem, Us, method: str, keys) -> Round:
    """The generations ``Us`` of the (restart, generation) ``keys`` evaluated as one batch
    (:func:`~.evaluate.evaluate_generations`), their table (:func:`~.table.round_table`) and
    each one's summary, where it was evaluated."""
    gens = evaluate_generations(problem, Us)
    table = round_table(gens, problem, method, keys)
    done = [
        Evaluated(np.array([ev.loss for ev in evs]), *summary(evs, r, g))
        for (r, g), evs in zip(keys, gens, strict=True)
    ]
    return Round(keys, done, table)


def pack(group: list, rounds: list[Round]) -> Task:
    """A :class:`Task` of ``rounds``: their tables concatenated into one of fresh buffers."""
    import pyarrow as pa

    table = pa.concat_tables([r.table for r in rounds]).combine_chunks() if rounds else None
    return Task(group, [Round(r.keys, r.generations) for r in rounds], table)


def advance(problem: PlanProblem, group: list, method: str, rounds: int, stored) -> Task:
    """Up to ``rounds`` rounds of a group of restarts (:class:`~.search.Restart`, each told
    every generation asked so far): ask each restart's next generation, evaluate them as one
    batch, tell. A restart goes on while its budget lasts and its next generation is not in
    ``stored`` (the (restart, generation) on disk: this process replays those). Returns the
    advanced restarts and the rounds (:class:`Task`).

    A generation is asked and told in one process: pycma keys its archive of the asked
    solutions (from which ``tell`` takes each one's genotype, and the elitist its own) by
    Python's hash of their bytes, which differs from process to process (``PYTHONHASHSEED``);
    a generation asked in one and told in another is told without its genotypes (pycma
    warns "genotype for elitist not found" and recombines other points)."""
    results = []
    for _ in range(rounds):
        asks = [
            (st, st.ask())
            for st in group
            if not st.done and (st.restart, st.generation) not in stored
        ]
        if not asks:
            break
        keys = [(st.restart, st.generation) for st, _ in asks]
        done = evaluate_round(problem, [U for _, U in asks], method, keys)
        for (st, U), e in zip(asks, done.generations, strict=True):
            st.tell(U, e.losses)
        results.append(done)
    return pack(group, results)


def run_groups(
    client, problem, states: list, method: str, stored: set, replay: Callable, record: Callable
) -> None:
    """Run the restarts ``states`` on ``client``'s cluster (module docstring):
    ``replay(st, ask=False)`` tells a restart the stored generations it has next;
    ``record(done)`` queues a :class:`Round`'s file and tallies it. ``states`` is updated in
    place with the advanced restarts."""
    from dask.distributed import as_completed

    prob_f = client.scatter(problem, broadcast=True)
    threads = cast(dict, client.nthreads())  # a dict from a synchronous client
    n_groups = max(1, min(len(states), sum(threads.values())))
    groups = [list(range(g, len(states), n_groups)) for g in range(n_groups)]
    futures: dict = {}
    ac = as_completed()

    def submit(g: int) -> None:
        group = [states[i] for i in groups[g]]
        for st in group:
            replay(st, ask=False)
        if not all(st.done for st in group):
            mine = {k for k in stored if k[0] in {st.restart for st in group}}
            fut = client.submit(advance, prob_f, group, method, ROUNDS, mine, pure=False)
            futures[fut] = g
            ac.add(fut)

    for g in range(n_groups):
        submit(g)
    failed: list = []  # (group, error) of the tasks that raised
    for fut in ac:
        g = futures.pop(fut)
        try:
            task = fut.result()
        except Exception as exc:  # the others in flight still finish and are kept
            failed.append((g, exc))
            continue
        finally:
            fut.release()
        for i, st in zip(groups[g], task.group, strict=True):
            states[i] = st
        if not failed:
            submit(g)  # the group's next task goes out before this one's files
        try:
            for done in task.unpacked():
                record(done)
        except Exception as exc:  # a write error after a task failed: a note, not its stand-in
            if not failed:
                raise
            failed[0][1].add_note(f"plan: writing the finished generations failed too ({exc})")
    if failed:
        raise _failure(failed, groups, states)


def _failure(failed: list, groups: list, states: list) -> Exception:
    """The first failed task's error, with a note naming its group (0-based, as restart ``r``
    is in group ``r mod n``) and its restarts, and any other group that failed."""
    g, exc = failed[0]
    restarts = ", ".join(str(states[i].restart) for i in groups[g])
    others = "".join(f"; group {h} failed too ({type(e).__name__}: {e})" for h, e in failed[1:])
    exc.add_note(
        f"plan: the Dask task of group {g} of {len(groups)} (restarts {restarts}) failed{others}; "
        "the generations every other task finished are written, so --resume evaluates only "
        "the rest"
    )
    return exc
