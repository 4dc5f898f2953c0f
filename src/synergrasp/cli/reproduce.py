"""``synergrasp reproduce``: the paper's Section 5 case studies, rebuilt, in one report."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from types import SimpleNamespace

from ._common import require_extra

#: Estimated seconds per report figure (weights the progress bar; see SECONDS_PER_UNIT).
FIGURE_SECONDS = 2.1


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="rebuild the paper's case studies (cherry, ashtray) and write a report",
        description=(
            "Run every Section 5 study on the reconstructed cherry and ashtray layouts; write "
            "DIR/report.html (self-contained), DIR/figures/*.png, DIR/results.json and the raw "
            "tables as DIR/tables/*.parquet (each written as soon as it is finished)."
        ),
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--quick", action="store_true", help="reduced run (CI): fewer subsets and eps values"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--full-enumeration",
        action="store_true",
        help="run the ashtray's full contact enumeration (minutes) instead of checking its "
        "shipped screen on a sample; writes DIR/tables/ashtray_enumeration_screen.parquet",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    # up front: matplotlib is first imported for the figures, after the studies have run
    require_extra("reproduce", "report", ("pandas", "pyarrow", "matplotlib"))
    from tqdm import tqdm

    from ..errors import InputError
    from ..paper.report import build_report
    from ..paper.report.claims import summary_line
    from ..paper.report.figures import FIGURES
    from ..paper.studies import WeightedProgress, plan, run_studies, total_weight

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: expected a directory, got the file {out}; give a directory")
    out.mkdir(parents=True, exist_ok=True)
    tasks = plan(args.quick, full_enumeration=args.full_enumeration)
    # the bar counts estimated seconds of work (each study weighted by what it really takes)
    figures_weight = FIGURE_SECONDS * len(FIGURES)
    total = total_weight(tasks) + figures_weight
    t0 = time.perf_counter()
    with tqdm(
        total=total,
        desc="reproduce",
        unit="s",
        disable=args.no_progress,
        file=sys.stderr,
        bar_format="{l_bar}{bar}| {elapsed}<{remaining}{postfix}",
    ) as bar:
        weighted = WeightedProgress(bar)
        timings: dict[str, float] = {}
        tables = run_studies(out, args.quick, weighted, tasks, timings)
        t1 = time.perf_counter()
        weighted.set_postfix_str("report")
        timings["studies (total)"] = t1 - t0
        figures = SimpleNamespace(update=weighted.scaled(figures_weight, len(FIGURES)))
        results = build_report(tables, out, args.quick, timings, progress=figures)
    t2 = time.perf_counter()
    print(
        f"wrote {out / 'report.html'} ({len(results['figures'])} figures, "
        f"{len(tables)} tables) in {t2 - t0:.1f} s; claims: "
        + summary_line(results["claims_summary"])
    )
    return 0
