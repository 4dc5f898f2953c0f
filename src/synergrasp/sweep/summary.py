"""A sweep's summary table, streamed over its chunk files (memory bounded by the chunk size).

Per cost and subset size s: problems, the force-closure share, the optimal share, the least,
median and largest optimal cost, and how many programs went to the Clarabel path. Counts, minima
and maxima come from one pass over the chunk files; the median is exact (pandas' rule: the mean
of the two middle order statistics for an even count) from a few more passes, each narrowing a
value interval that holds both middle ranks by a histogram of :data:`BINS` bins, until the values
left in it (at most :data:`GATHER`, or as distinct values with their counts) fit in memory.
Each pass reads only the columns it needs from one chunk at a time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Histogram bins per refinement pass of the median.
BINS = 1024
#: Values of a group gathered in memory at once to finish its median.
GATHER = 1 << 16
_COLUMNS = ["cost", "s", "closure", "gfo", "value", "gfo_solver", "closure_solver"]


@dataclass
class GroupStats:
    """Running statistics of one (cost, s) group."""

    problems: int = 0
    closure: int = 0
    optimal: int = 0
    clarabel: int = 0
    n_value: int = 0
    v_min: float = np.inf
    v_max: float = -np.inf
    median: float = np.nan


def _frames(source) -> Callable[[list[str]], Iterator]:
    """A function giving, for a list of columns, the pandas frames of ``source`` one by one:
    a sweep output directory (one frame per chunk file) or a DataFrame (itself)."""
    if hasattr(source, "columns"):
        return lambda cols: iter([source[cols]])
    import pyarrow.parquet as pq

    from .run import chunk_name, finished_chunks

    out = Path(source)
    files = [out / chunk_name(i) for i in sorted(finished_chunks(out))]
    return lambda cols: (pq.read_table(p, columns=cols).to_pandas() for p in files)


def _groups(df) -> Iterator[tuple[tuple[str, int], Any]]:
    for (cost, s), grp in df.groupby(["cost", "s"], sort=False):
        yield (str(cost), int(s)), grp


def group_stats(source) -> dict[tuple[str, int], GroupStats]:
    """Statistics per (cost, s) of a sweep directory or results DataFrame, sorted by key."""
    frames = _frames(source)
    stats: dict[tuple[str, int], GroupStats] = {}
    for df in frames(_COLUMNS):
        for key, grp in _groups(df):
            g = stats.setdefault(key, GroupStats())
            v = grp["value"].to_numpy(float)
            v = v[~np.isnan(v)]
            g.problems += len(grp)
            g.closure += int((grp["closure"] == "force_closure").sum())
            g.optimal += int(grp["gfo"].isin(["optimal", "inaccurate"]).sum())
            g.clarabel += int((grp["gfo_solver"] == "clarabel").sum())
            g.clarabel += int((grp["closure_solver"] == "clarabel").sum())
            if v.size:
                g.n_value += v.size
                g.v_min, g.v_max = min(g.v_min, v.min()), max(g.v_max, v.max())
    _medians(frames, stats)
    return dict(sorted(stats.items()))


@dataclass
class _Interval:
    """Values ``lo <= v < hi`` (``<= hi`` if ``closed``) hold the middle ranks; ``below``
    values lie under ``lo``; ``count`` lie inside."""

    lo: float
    hi: float
    closed: bool
    below: int
    count: int

    def select(self, v: np.ndarray) -> np.ndarray:
        return v[(v >= self.lo) & ((v < self.hi) | (self.closed & (v == self.hi)))]


def _medians(frames, stats: dict[tuple[str, int], GroupStats]) -> None:
    todo = {
        k: _Interval(g.v_min, g.v_max, True, 0, g.n_value) for k, g in stats.items() if g.n_value
    }
    while todo:
        edges = {k: np.linspace(iv.lo, iv.hi, BINS + 1) for k, iv in todo.items()}
        gather = {
            k
            for k, iv in todo.items()
            if iv.count <= GATHER or not np.all(np.diff(edges[k]) > 0)  # too narrow to split
        }
        edges = {k: e for k, e in edges.items() if k not in gather}
        hist = {k: np.zeros(BINS, np.int64) for k in edges}
        kept: dict = {k: {} for k in gather}  # value -> count
        for df in frames(["cost", "s", "value"]):
            for key, grp in _groups(df):
                if key not in todo:
                    continue
                v = todo[key].select(grp["value"].to_numpy(float))
                if key in gather:
                    for x, n in zip(*np.unique(v, return_counts=True), strict=True):
                        kept[key][x] = kept[key].get(x, 0) + int(n)
                else:
                    hist[key] += np.histogram(v, bins=edges[key])[0]
        for key in list(todo):
            iv, n = todo[key], stats[key].n_value
            ranks = ((n - 1) // 2 - iv.below, n // 2 - iv.below)  # within the interval
            if key in gather:
                xs = np.array(sorted(kept[key]))
                cum = np.cumsum([kept[key][x] for x in xs])
                pick = [xs[np.searchsorted(cum, r, side="right")] for r in ranks]
                stats[key].median = float((pick[0] + pick[1]) / 2)
                del todo[key]
                continue
            cum = np.cumsum(hist[key])
            b1, b2 = (int(np.searchsorted(cum, r, side="right")) for r in ranks)
            before = int(cum[b1 - 1]) if b1 else 0
            new = _Interval(
                float(edges[key][b1]),
                float(edges[key][b2 + 1]),
                iv.closed and b2 == BINS - 1,
                iv.below + before,
                int(cum[b2]) - before,
            )
            if new.count >= iv.count:  # no progress (values a few ulps apart): gather them
                new.count = 0
            todo[key] = new


def summary_table(source) -> str:
    """The summary of a sweep output directory (streamed) or a results DataFrame: per cost and
    subset size, problems, force-closure share, optimal share, cost range and median, Clarabel
    fallbacks."""
    lines = [
        f"{'cost':>5} {'s':>3} {'problems':>9} {'closure':>8} {'optimal':>8} {'min':>10} "
        f"{'median':>10} {'max':>10} {'clarabel':>8}"
    ]
    for (cost, s), g in group_stats(source).items():
        stats = (
            "".join(f" {x:10.4g}" for x in (g.v_min, g.median, g.v_max))
            if g.n_value
            else f" {'-':>10}" * 3
        )
        lines.append(
            f"{cost:>5} {s:3d} {g.problems:9d} {g.closure / g.problems:8.1%} "
            f"{g.optimal / g.problems:8.1%}{stats} {g.clarabel:8d}"
        )
    return "\n".join(lines)
