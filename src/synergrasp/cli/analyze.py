"""``synergrasp analyze``: sizes, ranks and internal-force subspaces of a grasp."""

from __future__ import annotations

import numpy as np

from ..linalg import RankTol
from ..model.frames import palm_components
from ._common import (
    add_grasp_argument,
    add_synergy_arguments,
    grasp_setup,
    parse_subset,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser(
        "analyze",
        help="sizes, ranks and internal-force subspaces of a grasp",
        description="Build G, J, K and the internal-force subspaces (paper (11)-(31)) of a grasp.",
    )
    add_grasp_argument(p)
    add_synergy_arguments(p)
    p.add_argument("--rtol", type=float, default=RankTol().rtol, help="relative rank tolerance")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--metrics",
        action="store_true",
        help="also the quality indices (SynGrasp's, Ferrari-Canny epsilon, the paper's)",
    )
    p.add_argument("--length", type=float, metavar="L", help="torque scale for --metrics, m")
    p.add_argument("--edges", type=int, default=8, metavar="M", help="cone edges for epsilon")
    p.set_defaults(func=run)


def search_dict(setup) -> dict | None:
    """What ``[contact_search]`` found: links touched (in order, when closing), every link's
    signed distance (m), the deepest penetration (m) and the posture (rad); None without it."""
    if setup.search is None:
        return None
    res = setup.search.result
    found = getattr(res, "contacts", res)  # a ClosingResult holds the GeometryContacts
    return {
        "mode": "close" if found is not res else "geometry",
        "touched": list(getattr(res, "touched", (ld.name for ld in found.touching))),
        "distances": {ld.name: ld.distance for ld in found.links},
        "max_penetration": found.max_penetration,
        "tolerance": found.tolerance,
        "posture": setup.search.posture,
        "sign": getattr(res, "sign", None),
        "stopped_by": list(getattr(res, "stopped_by", ())),
    }


def search_text(setup) -> str:
    """Two lines on what ``[contact_search]`` found ('' without it)."""
    d = search_dict(setup)
    if d is None:
        return ""
    how = "closing the hand" if d["mode"] == "close" else "at the posture"
    limited = [
        setup.grasp.hand.coordinate_names[i] for i, s in enumerate(d["stopped_by"]) if s == "limit"
    ]
    tail = f"; stopped at their limit: {', '.join(limited)}" if limited else ""
    return (
        f"\n  contacts from geometry ({how}): {len(d['touched'])} links touch: "
        f"{', '.join(d['touched'])}\n  deepest penetration {d['max_penetration'] * 1e3:.3g} mm "
        f"(tolerance {d['tolerance'] * 1e3:.3g} mm){tail}"
    )


def analysis_dict(grasp, model, setup=None) -> dict:
    """What ``analyze --json`` prints: sizes, ranks, bounds and the matrices (and, for a file
    with ``[contact_search]``, what the search found)."""
    out = {"name": grasp.name, **model.ranks()}
    out["rank_bounds"] = model.rank_bounds()
    out["contacts"] = [
        {"finger": c.finger, "link": c.link, "type": c.type.value, "p_PC": c.p_PC, "R_PC": c.R_PC}
        for c in grasp.resolved_contacts
    ]
    out["p_PE"] = grasp.p_PE
    out.update(G=model.G, J=model.J, K=model.K, S=model.S, E_s=model.E_s, P_s=model.P_s, A=model.A)
    if setup is not None and setup.search is not None:
        out["contact_search"] = search_dict(setup)
    # the same in palm-frame components (SynGrasp's convention; synergrasp.model.frames)
    out["palm"] = palm_components(
        grasp.resolved_contacts, model.G, model.J, model.K, E_s=model.E_s, P_s=model.P_s, A=model.A
    )
    return out


_TEXT = """\
grasp {name}: {k} contacts ({types}), {n} hand coordinates, {s} synergies
  c     = {c:3d}  contact force components
  rank G= {rank_G:3d}  {rank_G_note}
  h     = {h:3d}  internal forces: dim null(G)
  e     = {e:3d}  active internal forces of the fully actuated hand (rank F)
  p     = {p:3d}  passive internal forces of the fully actuated hand
  e_s   = {e_s:3d}  active internal forces the synergies control (rank F S)
  p_s   = {p_s:3d}  passive (preload) internal forces with synergies
  bounds (29)-(31): e_s = s - dim(null F ∩ range S) = {e_s_formula}; {lower} <= e_s <= {upper}: {holds}
  singular values of G: {sv}"""


def run(args) -> int:
    setup = grasp_setup(args)
    grasp, sel = setup.grasp, {"first": args.synergies, "subset": parse_subset(args.subset)}
    model = grasp.internal_forces(**sel, tol=RankTol(args.rtol))
    metrics = None
    if getattr(args, "metrics", False):
        from ..metrics import grasp_metrics

        metrics = grasp_metrics(grasp, **sel, L=args.length, m=args.edges).to_dict()
    if args.json:
        out = analysis_dict(grasp, model, setup)
        if metrics is not None:
            out["metrics"] = metrics
        print_json(out)
        return 0
    r = model.ranks()
    b = model.rank_bounds()
    types = sorted({c.type.value for c in grasp.resolved_contacts})
    note = (
        "full: the contacts can resist any wrench"
        if r["rank_G"] == 6
        else "deficient: some wrenches cannot be resisted"
    )
    print(
        _TEXT.format(
            name=grasp.name,
            k=len(grasp.resolved_contacts),
            types=", ".join(types),
            rank_G_note=note,
            sv=np.array2string(np.linalg.svd(model.G, compute_uv=False), precision=4),
            **r,
            e_s_formula=b["e_s_formula"],
            lower=b["lower"],
            upper=b["upper"],
            holds="holds" if b["holds"] else "VIOLATED",
        )
        + search_text(setup)
    )
    if metrics is not None:
        print(_metrics_text(metrics))
    return 0


def _metrics_text(d: dict) -> str:
    def v(x):
        return "n/a" if x is None else f"{x:.6g}"

    rows = [
        f"quality indices (wrenches scaled by L = {d['L']:.4g} m; cones with {d['m']} edges)",
        f"  sigma_min(G_L)        {v(d['sigma_min_G'])}   SGminSVG",
        f"  isotropy G_L          {v(d['isotropy_G'])}   SGgraspIsotropyIndex",
        f"  ellipsoid volume      {v(d['ellipsoid_volume'])}   SGmanipEllipsoidVolume (1/rad^6)",
        f"  dist. singular        {v(d['dist_singular'])}   SGdistSingularConfiguration (1/rad)",
        f"  unif. transformation  {v(d['unif_transf'])}   SGunifTransf (>= 1, 1 best)",
        f"  epsilon L1            {v(d['epsilon_l1'])}   Ferrari-Canny, linearised cones",
        f"  epsilon L-inf         {v(d['epsilon_linf'])}   Ferrari-Canny, linearised cones",
        f"  epsilon exact (L1)    {v(d['epsilon_exact'])}   exact cones (cone program)",
        f"  closure margin t*     {v(d['closure_margin'])}   paper, Definition 1",
        f"  barrier 1/V           {v(d['barrier_quality'])}   paper (35)-(42)",
        f"  optimal ||f||_2       {v(d['f2_opt'])}   paper (34), N",
    ]
    return "\n".join(rows)
