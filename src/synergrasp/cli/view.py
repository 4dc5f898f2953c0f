"""``synergrasp view``: an interactive 3D page (and optionally a PNG) of a grasp."""

from __future__ import annotations

from pathlib import Path

from ..forces.optimize import Cost
from ..io.grasp_file import build_grasp_setup, load_grasp_file
from ._common import add_grasp_argument, require_extra

COSTS = [c.value for c in Cost]


def register(sub) -> None:
    p = sub.add_parser(
        "view",
        help="interactive 3D page (and PNG) of a grasp, with optimal forces per synergy count",
        description=(
            "Write a self-contained interactive 3D page (plotly.js inline; opens from disk with no "
            "network) of the grasp: palm, finger links, joints, object, contacts, normals and "
            "friction cones. With --cost, the optimal contact forces of the grasping-force "
            "optimisation (paper (34)) for 1..N engaged synergies, with a slider to step through "
            "them."
        ),
    )
    add_grasp_argument(p)
    p.add_argument("--out", required=True, metavar="HTML", help="the page to write")
    p.add_argument("--cost", choices=COSTS, help="GFO cost whose optimal forces are drawn")
    p.add_argument(
        "--synergies",
        type=int,
        metavar="N",
        help="step through 1..N engaged synergies (default: all); needs --cost",
    )
    p.add_argument("--png", metavar="PNG", help="also write a static picture (matplotlib)")
    p.set_defaults(func=run)


def run(args) -> int:
    require_extra("view", "report", ("plotly", "matplotlib") if args.png else ("plotly",))
    from ..errors import InputError
    from ..view import forces, grasp_figure, grasp_png, write_html

    path = Path(args.grasp)
    gf = load_grasp_file(path)
    setup = build_grasp_setup(gf, path.parent, path.name)
    grasp = setup.grasp
    if args.synergies is not None and args.cost is None:
        raise InputError("--synergies: expected together with --cost (the forces it steps through)")
    frames = None
    if args.cost is not None:
        forces.synergy_counts(grasp, args.synergies)  # a bad N fails before any solve
        frames = forces.optimal_force_frames(grasp, args.cost, args.synergies)
    radius = gf.object.radius
    shown = {"object_radius": radius, "frames": frames}
    if setup.object is not None:  # the object's real surface, and the links' shapes
        from ..objects import link_shapes

        shown |= {"obj": setup.object, "links": link_shapes(grasp.hand, gf.hand.link_radius)}
    out = write_html(grasp_figure(grasp, **shown), args.out)
    print(f"wrote {out}")
    if args.png:
        print(f"wrote {grasp_png(grasp, args.png, **shown)}")
    return 0
