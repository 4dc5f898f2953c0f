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
    contact_force_picture,
    order_sweep,
    single_synergy_study,
    subset_study,
)
from .reconstruction import (
    ENUMERATION_TOP,
    contact_enumeration_table,
    enumeration_check_table,
    layout_candidate_table,
    reconstruction_sensitivity,
)

#: Synergy pool and sizes of the paper's combinatorial study (without S1..S4).
PAPER_POOL = tuple(range(5, 16))
PAPER_SIZES = tuple(range(1, 7))
#: Sizes of the all-15 subset study in the quick run (the full run takes every size).
QUICK_ALL_SIZES = (1, 2, 3, 13, 14, 15)


#: Wall seconds per unit of each task in a full run (measured at this version on the 2-core
#: machine under load; only their ratios matter: they weight the progress bar so that its share
#: and ETA follow the real work, not the count of problems).
SECONDS_PER_UNIT = {
    "cherry_order": 6.9e-3,
    "cherry_centre": 5.0e-3,
    "cherry_single": 3.6e-3,
    "cherry_subsets_paper": 2.0e-3,
    "cherry_barrier": 8.5e-3,
    "cherry_forces": 6.5e-3,
    "cherry_candidates": 1.13,
    "cherry_reconstruction": 0.62,
    "cherry_subsets_all": 3.8e-4,
    "ashtray_order": 8.1e-3,
    "ashtray_centre": 6.7e-3,
    "ashtray_single": 3.2e-3,
    "ashtray_subsets_paper": 3.3e-4,
    "ashtray_barrier": 8.5e-3,
    "ashtray_forces": 6.3e-3,
    "ashtray_candidates": 3.74,
    "ashtray_reconstruction": 4.25,
    "ashtray_subsets_all": 7.2e-4,
    "ashtray_enumeration_check": 4.6e-2,
    "ashtray_enumeration": 0.52,
    "ashtray_enumeration_screen": 2.6e-2,
}


@dataclass(frozen=True)
class Task:
    """One table: ``key`` (file name), ``layout``, ``units`` (its steps, for the progress bar),
    ``run(grasp, progress) -> DataFrame`` and ``cost`` (estimated seconds, weighting the bar;
    default ``units`` x :data:`SECONDS_PER_UNIT` of the task)."""

    key: str
    layout: str
    units: int
    run: Callable
    cost: float = 0.0

    @property
    def weight(self) -> float:
        return self.cost or self.units * SECONDS_PER_UNIT.get(self.key, 0.01)


def _enumeration_tasks(layout: str, full: bool) -> list[Task]:
    """The contact enumeration's tasks: the full screen (minutes) if ``full``, else a check of
    its shipped result (a seeded sample re-screened); then its table from that screen."""
    from ..layouts import (
        ALPHAS,
        CG_RULES,
        ENUM_LIMBS,
        SCREEN_CHECK,
        THUMBS,
        limb_combinations,
        run_enumeration,
        screen_frame,
        shipped_enumeration,
    )

    if not full:
        return [
            Task(
                f"{layout}_enumeration_check",
                layout,
                SCREEN_CHECK,
                lambda g, p: enumeration_check_table(layout, progress=p),
            ),
            Task(
                f"{layout}_enumeration",
                layout,
                ENUMERATION_TOP,
                lambda g, p: contact_enumeration_table(
                    layout,
                    enumeration=shipped_enumeration(layout),
                    progress=p,
                    screen=f"shipped (synergrasp/data/{layout}_enumeration.parquet), "
                    f"{SCREEN_CHECK} rows re-screened in this run: all agree",
                ),
            ),
        ]
    held = {}

    def screen(g, p):
        held["e"] = run_enumeration(layout, progress=p)
        return screen_frame(held["e"])

    n = len(limb_combinations(ENUM_LIMBS, ENUMERATED[layout])) * len(ALPHAS) * len(THUMBS)
    n *= len(CG_RULES)
    return [
        Task(f"{layout}_enumeration_screen", layout, n, screen),
        Task(
            f"{layout}_enumeration",
            layout,
            ENUMERATION_TOP,
            lambda g, p: contact_enumeration_table(layout, enumeration=held["e"], progress=p),
        ),
    ]


def plan(quick: bool = False, full_enumeration: bool = False) -> list[Task]:
    """The tasks of a run, both layouts, in the order they run. The full run checks the
    contact enumeration's shipped screen, or runs it in full if ``full_enumeration``; the quick
    run leaves it out (tests/test_layouts.py checks the shipped screen)."""
    n = 15
    tasks = []
    all_sizes = QUICK_ALL_SIZES if quick else tuple(range(1, n + 1))
    n_all = sum(math.comb(n, k) for k in all_sizes)
    n_paper = sum(math.comb(len(PAPER_POOL), k) for k in PAPER_SIZES)
    for layout in LAYOUT_NAMES:
        settings = barrier_settings(layout, quick)
        tasks += [
            Task(
                f"{layout}_order",
                layout,
                len(STIFFNESS_VARIANTS) * 2 * n,
                lambda g, p: order_sweep(g, progress=p),
            ),
            Task(
                f"{layout}_centre",
                layout,
                len(centre_offsets()) * n,
                lambda g, p: centre_sweep(g, progress=p),
            ),
            Task(f"{layout}_single", layout, n, lambda g, p: single_synergy_study(g)),
            Task(
                f"{layout}_subsets_paper",
                layout,
                n_paper,
                lambda g, p: subset_study(g, PAPER_POOL, PAPER_SIZES, progress=p),
            ),
            Task(
                f"{layout}_barrier",
                layout,
                len(settings) * n,
                lambda g, p, st=settings: barrier_sweep(g, st, progress=p),
            ),
            Task(f"{layout}_forces", layout, 2, lambda g, p: contact_force_picture(g)),
            Task(
                f"{layout}_candidates", layout, 5, lambda g, p, L=layout: layout_candidate_table(L)
            ),
            Task(
                f"{layout}_reconstruction",
                layout,
                6,
                lambda g, p, L=layout: reconstruction_sensitivity(L),
            ),
            Task(
                f"{layout}_subsets_all",
                layout,
                n_all,
                lambda g, p, sz=all_sizes: subset_study(g, range(1, n + 1), sz, progress=p),
            ),
        ]
        if layout in ENUMERATED and not quick:  # the quick run (CI) leaves it to the tests
            tasks += _enumeration_tasks(layout, full_enumeration)
    return tasks


class WeightedProgress:
    """A tqdm-like bar advanced in estimated seconds: ``step(task)`` returns the callback a task
    reports its units to; each unit advances ``task.weight / task.units``, and never past the
    task's weight, so the bar reaches 100% only when the last task ends."""

    def __init__(self, bar):
        self.bar = bar

    def set_postfix_str(self, s: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(s)

    def advance(self, w: float) -> None:
        total = getattr(self.bar, "total", None)
        if total:  # float sums: never past the total
            w = min(w, total - self.bar.n)
        if self.bar is not None and w > 0:
            self.bar.update(w)

    def scaled(self, weight: float, units: int):
        """A callback ``update(k)`` advancing ``weight * k / units``, at most ``weight`` in all."""
        state = {"done": 0.0}

        def update(k: int = 1) -> None:
            w = min(weight * k / max(units, 1), weight - state["done"])
            state["done"] += w
            self.advance(w)

        update.remaining = lambda: weight - state["done"]  # type: ignore[attr-defined]
        return update


def total_weight(tasks: list[Task]) -> float:
    """The progress bar's total for ``tasks`` (estimated seconds)."""
    return sum(t.weight for t in tasks)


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
    memory only). ``progress``: a tqdm bar (``update(n)``, ``set_postfix_str(s)``) whose total
    is :func:`total_weight` of the tasks, or a :class:`WeightedProgress`, or None. ``timings``: a dict that receives each task's wall time (s).
    """
    tasks = plan(quick) if tasks is None else tasks
    grasps = {name: load_layout(name) for name in {t.layout for t in tasks}}
    bar = (
        progress
        if isinstance(progress, WeightedProgress) or progress is None
        else WeightedProgress(progress)
    )
    tables = {}
    for t in tasks:
        step = None
        if bar is not None:
            bar.set_postfix_str(t.key)
            step = bar.scaled(t.weight, t.units)
        t0 = time.perf_counter()
        df = t.run(grasps[t.layout], step)
        if timings is not None:
            timings[t.key] = time.perf_counter() - t0
        if step is not None and bar is not None:  # a step only with a bar
            bar.advance(step.remaining())
        tables[t.key] = df
        if out is not None:
            write_table(df, Path(out) / "tables" / f"{t.key}.parquet")
    return tables
