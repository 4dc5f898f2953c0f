"""``synergrasp plan``: search pre-shapes and poses for the best force-optimal grasps of an object."""

from __future__ import annotations

from ._common import add_grasp_argument, require_extra


def register(sub) -> None:
    p = sub.add_parser(
        "plan",
        help="plan grasps of an object: search synergy pre-shapes and poses (CMA-ES)",
        description="Search the first k synergy activations of the pre-shape and the object's "
        "pose relative to the hand; close the hand on the object, build the grasp and score "
        "it by the chosen quality with its optimal forces. Every candidate goes to a Parquet "
        "table with its reason; the best are written as grasp files. OBJECT: a shape string "
        "(sphere:r=0.035, cylinder:r=0.025,l=0.12,axis=1x0x0, capsule:r=..,l=.., "
        "box:size=0.05x0.05x0.08; optional at=XxYxZ (m, in P; default the grasp file's object "
        "centre) and mass=KG) or a TOML file with an [object] table.",
    )
    add_grasp_argument(p)
    p.add_argument(
        "--object",
        metavar="OBJECT",
        help="object spec (see above); default the grasp file's [object] shape",
    )
    p.add_argument(
        "--synergies",
        type=int,
        required=True,
        metavar="k",
        help="synergies in the pre-shape and the force model",
    )
    p.add_argument(
        "--quality",
        choices=("barrier", "epsilon", "f2", "margin"),
        default="barrier",
        help="what to optimise (default barrier: 1/V, needs forces.f_max)",
    )
    p.add_argument("--budget", type=int, required=True, metavar="N", help="candidate evaluations")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument(
        "--method",
        choices=("cma", "random"),
        default="cma",
        help="CMA-ES (default) or the random-search baseline",
    )
    p.add_argument("--restarts", type=int, metavar="R", help="independent restarts")
    p.add_argument("--best", type=int, default=5, metavar="B", help="grasps to write (default 5)")
    p.add_argument(
        "--rotation",
        choices=("free", "roll", "fixed"),
        default="free",
        help="object rotation searched: all 3 DoF, only about --roll-axis, none",
    )
    p.add_argument(
        "--roll-axis",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 1.0),
        metavar="A",
        help="approach axis in P for --rotation roll (default 0 0 1)",
    )
    p.add_argument(
        "--position-range",
        type=float,
        default=0.02,
        metavar="M",
        help="largest object offset per axis (m, default 0.02)",
    )
    p.add_argument(
        "--sigma-range",
        type=float,
        default=1.0,
        metavar="RAD",
        help="largest |synergy activation| of the pre-shape (rad, default 1)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="run the restarts on a local Dask cluster of N processes",
    )
    g.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask cluster")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--gallery", action="store_true", help="also write gallery.html")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    dask = ("dask", "distributed") if args.workers or args.scheduler else ()
    require_extra("plan", "plan", ("cma", "pandas", "pyarrow", "tomli_w", "coal", *dask))
    from ..plan import plan_grasps

    space = {
        "rotation": args.rotation,
        "roll_axis": tuple(args.roll_axis),
        "position_range": args.position_range,
        "sigma_range": args.sigma_range,
    }
    res = plan_grasps(
        args.grasp,
        args.object,
        args.synergies,
        args.quality,
        args.budget,
        args.seed,
        args.out,
        args.method,
        args.restarts,
        args.workers,
        args.scheduler,
        args.resume,
        args.best,
        progress=not args.no_progress,
        space=space,
    )
    rate = res.evaluated / res.seconds if res.seconds > 0 else float("inf")
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(res.reasons.items()))
    print(
        f"plan {args.method}: {res.budget} candidates ({res.evaluated} evaluated now, "
        f"{res.replayed} read back) in {res.seconds:.1f} s ({rate:.2f}/s; set-up "
        f"{res.setup_seconds:.1f} s, ranking {res.rank_seconds:.1f} s); {reasons}"
    )
    if not res.best:
        print("no force-closure grasp found; raise --budget or widen the search")
    sense = "larger" if res.sense > 0 else "smaller"
    print(
        f"{'rank':>4} {res.quality + ' (' + res.unit + ')':>16} {'contacts':>10}  file "
        f"({sense} is better)"
    )
    for b in res.best:
        print(f"{b.rank:4d} {b.quality:16.6g} {len(b.evaluation.contacts):10d}  {b.path}")
    if args.gallery and res.best:
        from ..view.gallery import plan_gallery

        print(f"gallery: {plan_gallery(res)}")
    print(f"candidates: {res.out / 'candidates'} (Parquet, one file per round of generations)")
    return 0
