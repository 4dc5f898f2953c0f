"""``synergrasp sweep``: run a sweep file into a Parquet dataset (in-process or on Dask)."""

from __future__ import annotations

from ._common import require_extra


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a sweep (synergy subsets x stiffness x offsets x friction x bounds x costs)",
        description="Solve force closure and the force optimisation (34) for every problem of a "
        "sweep file; results go to a Parquet dataset, one file per chunk (atomic), resumable.",
    )
    p.add_argument("sweep", metavar="SWEEP.toml", help="sweep file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--workers", type=int, metavar="N", help="run on a local Dask cluster of N processes"
    )
    g.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask cluster")
    p.add_argument("--resume", action="store_true", help="skip the chunks already finished")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    dask = ("dask", "distributed") if args.workers or args.scheduler else ()
    require_extra("sweep", "sweep", ("pandas", "pyarrow", *dask))
    from ..sweep import load_sweep, run_sweep, summary_table

    sweep = load_sweep(args.sweep)
    rep = run_sweep(
        sweep, args.out, args.workers, args.scheduler, args.resume, progress=not args.no_progress
    )
    rate = rep.problems_run / rep.seconds if rep.seconds > 0 else float("inf")
    print(
        f"sweep {sweep.spec.name}: {rep.n_problems} problems in {rep.n_chunks} chunks "
        f"({rep.ran} run now, {rep.skipped} already finished); {rep.problems_run} problems in "
        f"{rep.seconds:.2f} s ({rate:.0f}/s); results in {rep.out}"
    )
    print(
        f"grasp {sweep.spec.grasp} (a reconstruction: the paper's postures and object "
        "positions are not published)"
    )
    print(summary_table(rep.out))  # streamed over the chunk files
    return 0
