"""The ashtray's contact enumeration in ``synergrasp reproduce``: the shipped screen checked
(what every run does) against the full screen (``--full-enumeration``), measured in the same run.

    PYTHONPATH=src python benchmarks/bench_enumeration.py [--rows N]

(a) baseline: screening rows as the full enumeration does (``run_enumeration``), timed on the
    first ``N`` limb combinations (20 rows each) and extrapolated to all 24,300 rows;
(b) reading the shipped screen (``shipped_enumeration``, uncached) and checking it
    (``check_screen``: a seeded sample re-screened), as ``reproduce`` does.
Prints both wall times and the ratio. Wall-clock on this machine; the ratio is what to compare.
"""

from __future__ import annotations

import argparse
import time

from synergrasp.paper.layouts import (
    ALPHAS,
    CG_RULES,
    ENUM_LIMBS,
    THUMBS,
    check_screen,
    limb_combinations,
    shipped_enumeration,
)
from synergrasp.paper.layouts.enumeration import _row_screener


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", type=int, default=20, help="limb combinations screened for (a)")
    args = ap.parse_args()
    combos = limb_combinations(ENUM_LIMBS, 6)
    per_combo = len(ALPHAS) * len(THUMBS) * len(CG_RULES)
    screen = _row_screener("ashtray")
    t0 = time.perf_counter()
    for c in combos[: args.rows]:
        for a in ALPHAS:
            for t in THUMBS:
                for r in CG_RULES:
                    screen(c, a, t, r)
    per_row = (time.perf_counter() - t0) / (args.rows * per_combo)
    full = per_row * len(combos) * per_combo
    t0 = time.perf_counter()
    shipped_enumeration.cache_clear()
    df = check_screen(shipped_enumeration("ashtray"))
    checked = time.perf_counter() - t0
    print(
        f"(a) full screen, {len(combos) * per_combo} rows at {per_row * 1e3:.2f} ms/row "
        f"(measured on {args.rows * per_combo}): {full:.1f} s (extrapolated)"
    )
    print(f"(b) shipped screen read + {len(df)} rows re-screened: {checked:.2f} s")
    print(f"ratio (a)/(b): {full / checked:.0f}x")


if __name__ == "__main__":
    main()
