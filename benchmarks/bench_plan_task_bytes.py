"""Bytes a planner's Dask task sends back (``plan.cluster.advance``), pickled as Dask pickles a
result (protocol 5; the out-of-band buffers counted with the in-band bytes).

One task of group 0 (restarts 0, 2, 4, ... when ``--restarts`` are dealt to ``--groups``
groups), :data:`~synergrasp.plan.cluster.ROUNDS` rounds, run in this process (the bytes do not
depend on where it runs). Printed beside each other, measured on the same task:

- figure: the :class:`~synergrasp.plan.cluster.Task` as it is (the rounds' rows in one table);
- baseline: the layout before it, each generation's rows a ``Table.slice`` of its round's
  table (pyarrow pickles a slice with the whole buffers it points into);
- the data they hold: the rows' bytes (``Table.nbytes``, a slice counting its own rows only),
  and the restarts and the rounds' summaries pickled alone.

Run: ``python benchmarks/bench_plan_task_bytes.py [--restarts 8] [--groups 2] [--budget 4800]``
"""

from __future__ import annotations

import argparse
import pickle
from pathlib import Path

from synergrasp.plan import cluster
from synergrasp.plan.planner import make_problem
from synergrasp.plan.search import Restart, split_budget

ROOT = Path(__file__).resolve().parents[1]


def sent(obj) -> int:
    """Pickled bytes of ``obj`` as Dask sends a result: protocol 5, out-of-band buffers too."""
    frames: list = []
    head = pickle.dumps(obj, protocol=5, buffer_callback=frames.append)
    return len(head) + sum(memoryview(f).nbytes for f in frames)


def old_layout(task: cluster.Task) -> tuple:
    """The task's result as it was before: per round, the keys and one (losses, table slice,
    statuses, ok) per generation, each slice of the round's own table."""
    out = []
    for r in task.unpacked():
        table, start, gens = r.table.combine_chunks(), 0, []
        table = table.take(list(range(table.num_rows)))  # the round's own (fresh) table
        for e in r.generations:
            gens.append((e.losses, table.slice(start, len(e.losses)), e.statuses, e.ok))
            start += len(e.losses)
        out.append((r.keys, gens))
    return task.group, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--restarts", type=int, default=8)
    ap.add_argument("--groups", type=int, default=2)
    ap.add_argument("--budget", type=int, default=4800)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    template = ROOT / "examples" / "grasps" / "plan_paradigmatic.toml"
    problem, _, _ = make_problem(template, "sphere:r=0.035", 2, "barrier")
    budgets = split_budget(a.budget, a.restarts)
    group = [
        Restart("cma", problem.space.dim, a.seed, r, budgets[r])
        for r in range(0, a.restarts, a.groups)
    ]
    task = cluster.advance(problem, group, "cma", cluster.ROUNDS, set())
    rows, data = task.table.num_rows, task.table.nbytes
    extra = sent(task.group) + sent(task.rounds)
    new, old = sent(task), sent(old_layout(task))
    new_t = sent(task.table)
    old_t = sent([[g[1] for g in gens] for _, gens in old_layout(task)[1]])
    print(
        f"one task of group 0: {len(group)} restarts, {len(task.rounds)} rounds, {rows} "
        f"candidates; the rows {data} B (Table.nbytes), restarts and summaries {extra} B"
    )
    print(f"{'bytes sent back':<44} {'figure':>9} {'baseline':>9} {'ratio':>7}")
    print(f"{'the task, all of it':<44} {new:>9} {old:>9} {old / new:>6.2f}x")
    print(f"{'its tables':<44} {new_t:>9} {old_t:>9} {old_t / new_t:>6.2f}x")
    print(
        f"{'the task / the data it holds (target <= 1.1)':<44} {new / (data + extra):>9.3f} "
        f"{old / (data + extra):>9.3f}"
    )
    print(
        f"{'the tables / their rows (target <= 1.1)':<44} {new_t / data:>9.3f} {old_t / data:>9.3f}"
    )


if __name__ == "__main__":
    main()
