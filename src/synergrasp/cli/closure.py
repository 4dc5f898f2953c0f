"""``synergrasp closure``: is a grasp force-closure with the chosen synergies (Definition 1)?"""

from __future__ import annotations

from ..forces.closure import MARGIN_TOL, ClosureStatus, force_closure
from ._common import (
    add_force_overrides,
    add_grasp_argument,
    add_synergy_arguments,
    contact_rows,
    format_contact_rows,
    grasp_and_synergies,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser(
        "closure",
        help="force closure of a grasp (margin program)",
        description="Decide force closure (paper Definition 1) by the margin program: the "
        "largest t with an internal force E_s y inside every cone with f_n replaced by "
        f"f_n - t, sum f_n = 1. Force-closure iff rank G = 6 and t > {MARGIN_TOL:g}. "
        "Exit code 0 with a result (whatever its status), 1 if the solver failed, 2 for bad "
        "input.",
    )
    add_grasp_argument(p)
    add_synergy_arguments(p)
    add_force_overrides(p, limits=False)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def closure_dict(grasp, sel, res) -> dict:
    """What ``closure --json`` prints."""
    out = {
        "grasp": grasp.name,
        "synergies": sel,
        "status": res.status.value,
        "reason": res.reason,
        "margin": res.margin,
        "margin_tol": MARGIN_TOL,
        "rank_G": res.rank_G,
        "e_s": res.e_s,
        "mu": grasp.mu,
        "mu_t": grasp.mu_t,
        "y": res.y,
        "cone_residuals": res.cone_residuals,
        "dual_cone": res.dual_cone,
        "dual_normalisation": res.dual_normalisation,
        "solver_status": res.solver_status,
        "solver_attempt": res.solver_attempt,
        "iterations": res.iterations,
    }
    out["contacts"] = None if res.f is None else contact_rows(grasp, res.f)
    return out


def run(args) -> int:
    grasp, sel = grasp_and_synergies(args)
    res = force_closure(grasp, **sel)
    if args.json:
        print_json(closure_dict(grasp, sel, res))
    else:
        print(f"grasp {grasp.name}: {res.status.value.replace('_', ' ')}")
        print(f"  {res.reason}")
        print(f"  rank G = {res.rank_G}, e_s = {res.e_s}, mu = {grasp.mu:g}, mu_t = {grasp.mu_t:g}")
        if res.margin is not None:
            print(f"  margin t* = {res.margin:.6g} (fraction of sum f_n; tolerance {MARGIN_TOL:g})")
            what = "witness" if res.is_force_closure else "best (outside some cone)"
            print(f"  {what} internal force, normalised to sum f_n = 1:")
            print(format_contact_rows(contact_rows(grasp, res.f)))
    return 1 if res.status is ClosureStatus.SOLVER_FAILURE else 0
