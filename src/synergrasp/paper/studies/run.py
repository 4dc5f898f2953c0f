"""Run every study for both layouts, writing each table as soon as it is finished.

:func:`plan` lists the tasks (one table each); :func:`run_studies` runs them in order and writes
``<out>/tables/<key>.parquet`` atomically after each, so a long run interrupted part-way keeps
every finished table. ``quick=True`` is the reduced run of CI: the all-15-synergies subset study
is cut to the subsets of sizes 1-3 and 13-15 and fewer eps values are tried.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..layouts import ENUMERATED, LAYOUT_NAMES, load_layout
from .catalogue import (
    STIFFNESS_VARIANTS,
    barrier_settings,
    barrier_sweep,
    centre_offsets,
    centre_sweep,
    contact_enumeration_table,
    contact_force_picture,
    layout_candidate_table,
    order_sweep,
    reconstruction_sensitivity,
    single_synergy_study,
    subset_study,
)

#: Synergy pool and sizes of the paper's combinatorial study (without S1..S4).
PAPER_POOL = tuple(range(5, 16))
PAPER_SIZES = tuple(range(1, 7))
#: Sizes of the all-15 subset study in the quick run (the full run takes every size).
QUICK_ALL_SIZES = (1, 2, 3, 13, 14, 15)


@dataclass(frozen=True)
class Task:
    """One table: ``key`` (file name), ``layout``, ``units`` (problems, for the progress bar)
    and ``run(grasp, progress) -> DataFrame``."""

    key: str
    layout: str
    units: int
    run: Callable


def plan(quick: bool = False) -> list[Task]:
    """The tasks of a run, both layouts, in the order they run."""
    n = 15
    tasks = []
    all_sizes = QUICK_ALL_SIZES if quick else tuple(range(1, n + 1))
    n_all = sum(math.comb(n, k) for k in all_sizes)
    n_paper = sum(math.comb(len(PAPER_POOL), k) for k in PAPER_SIZES)
    for layout in LAYOUT_NAMES:
        settings = barrier_settings(layout, quick)
        tasks += [
            Task(f"{layout}_order", layout, len(STIFFNESS_VARIANTS) * 2 * n,
                 lambda g, p: order_sweep(g, progress=p)),
            Task(f"{layout}_centre", layout, len(centre_offsets()) * n,
                 lambda g, p: centre_sweep(g, progress=p)),
            Task(f"{layout}_single", layout, n, lambda g, p: single_synergy_study(g)),
            Task(f"{layout}_subsets_paper", layout, n_paper,
                 lambda g, p: subset_study(g, PAPER_POOL, PAPER_SIZES, progress=p)),
            Task(f"{layout}_barrier", layout, len(settings) * n,
                 lambda g, p, st=settings: barrier_sweep(g, st, progress=p)),
            Task(f"{layout}_forces", layout, 2, lambda g, p: contact_force_picture(g)),
            Task(f"{layout}_candidates", layout, 5,
                 lambda g, p, L=layout: layout_candidate_table(L)),
            Task(f"{layout}_reconstruction", layout, 6,
                 lambda g, p, L=layout: reconstruction_sensitivity(L)),
            Task(f"{layout}_subsets_all", layout, n_all,
                 lambda g, p, sz=all_sizes: subset_study(g, range(1, n + 1), sz, progress=p)),
        ]  # fmt: skip
        if layout in ENUMERATED and not quick:  # the full screen takes minutes
            tasks.append(Task(f"{layout}_enumeration", layout, 20,
                              lambda g, p, L=layout: contact_enumeration_table(L)))  # fmt: skip
    return tasks


def write_table(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` to ``path`` (Parquet) atomically: a temporary file, then a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def run_studies(
    out: Path | str | None,
    quick: bool = False,
    progress=None,
    tasks: list[Task] | None = None,
    timings: dict[str, float] | None = None,
) -> dict[str, pd.DataFrame]:
    """Run the tasks of :func:`plan` (or ``tasks``); returns ``{key: DataFrame}``.

    ``out``: directory whose ``tables/`` receives each table as it completes (None: keep in
    memory only). ``progress``: an object with ``update(n)`` and ``set_postfix_str(s)`` (a tqdm
    bar), or None. ``timings``: a dict that receives each task's wall time (s).
    """
    tasks = plan(quick) if tasks is None else tasks
    grasps = {name: load_layout(name) for name in {t.layout for t in tasks}}
    tables = {}
    for t in tasks:
        if progress is not None:
            progress.set_postfix_str(t.key)
        done = 0
        t0 = time.perf_counter()

        def step(k: int, _bar=progress) -> None:
            nonlocal done
            done += k
            if _bar is not None:
                _bar.update(k)

        df = t.run(grasps[t.layout], step)
        if timings is not None:
            timings[t.key] = time.perf_counter() - t0
        if progress is not None and done < t.units:
            progress.update(t.units - done)
        tables[t.key] = df
        if out is not None:
            write_table(df, Path(out) / "tables" / f"{t.key}.parquet")
    return tables
