"""``synergrasp optimize``: optimal grasping forces (34) or the barrier quality index (35)."""

from __future__ import annotations

import math

from ..forces.barrier import EPS_DEFAULT, BarrierStatus, barrier_quality
from ..forces.optimize import Cost, GFOStatus, optimize_forces
from ._common import (
    add_force_overrides,
    add_grasp_argument,
    add_synergy_arguments,
    contact_rows,
    format_contact_rows,
    grasp_and_synergies,
    print_json,
)

COSTS = [c.value for c in Cost] + ["barrier"]


def register(sub) -> None:
    p = sub.add_parser(
        "optimize",
        help="optimal contact forces (f2, finf, tau2, eta2) or the barrier quality index",
        description="Minimise ||f||_2, ||f||_inf, ||J^T f||_2 or ||S^T J^T f||_2 over the "
        "internal forces (paper (34)) subject to the friction cones, f_n >= f_min and "
        "||f_i|| <= f_max; or minimise the barrier V (35)-(42) and report 1/V. Exit code 0 "
        "with a result (whatever its status), 1 if the solver failed, 2 for bad input.",
    )
    add_grasp_argument(p)
    p.add_argument("--cost", choices=COSTS, default="f2", help="cost (default f2)")
    add_synergy_arguments(p)
    add_force_overrides(p)
    p.add_argument(
        "--eps", type=float, default=EPS_DEFAULT, help=f"barrier eps, N (default {EPS_DEFAULT:g})"
    )
    p.add_argument(
        "--method",
        choices=["newton", "nelder-mead"],
        default="newton",
        help="barrier minimiser (nelder-mead: the paper's fminsearch, for comparison)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _finite_or_none(v):
    """JSON has no infinity: ``force_excess`` is -inf without an upper bound; write null."""
    return v if v is None or math.isfinite(v) else None


def gfo_dict(grasp, sel, res) -> dict:
    out = {
        "grasp": grasp.name,
        "synergies": sel,
        "cost": res.cost.value,
        "status": res.status.value,
        "reason": res.reason,
        "value": res.value,
        "mu": grasp.mu,
        "mu_t": grasp.mu_t,
        "f_min": grasp.f_min,
        "f_max": grasp.f_max,
        "y": res.y,
        "tau": res.tau,
        "eta": res.eta,
        "delta_sigma": res.delta_sigma,
        "delta_xi_E": res.delta_xi_E,
        "diagnostics": {
            "cone_violation": res.cone_violation,
            "normal_margin": res.normal_margin,
            "force_excess": _finite_or_none(res.force_excess),
            "dual_cone": res.dual_cone,
            "dual_f_min": res.dual_f_min,
            "dual_f_max": res.dual_f_max,
            "solver_status": res.solver_status,
            "solver_attempt": res.solver_attempt,
            "iterations": res.iterations,
            "solve_time": res.solve_time,
        },
    }
    out["contacts"] = None if res.f is None else contact_rows(grasp, res.f)
    return out


def barrier_dict(grasp, sel, res) -> dict:
    out = {
        "grasp": grasp.name,
        "synergies": sel,
        "cost": "barrier",
        "method": res.method,
        "status": res.status.value,
        "reason": res.reason,
        "value": res.V,
        "V": res.V,
        "quality": res.quality,
        "eps": res.eps,
        "mu": grasp.mu,
        "mu_t": grasp.mu_t,
        "f_min": grasp.f_min,
        "f_max": grasp.f_max,
        "y": res.y,
        "diagnostics": {
            "V_f": res.V_f,
            "V_m": res.V_m,
            "V_M": res.V_M,
            "psi_f": res.psi_f,
            "friction_contacts": list(res.friction_contacts),
            "psi_m": res.psi_m,
            "psi_M": res.psi_M,
            "theta": res.theta,
            "Theta": res.Theta,
            "grad_norm": res.grad_norm,
            "start_margin": res.start_margin,
            "iterations": res.iterations,
            "evaluations": res.evaluations,
        },
    }
    out["contacts"] = None if res.f is None else contact_rows(grasp, res.f)
    return out


def _print_gfo(grasp, res) -> None:
    print(f"grasp {grasp.name}: cost {res.cost.value}: {res.status.value.replace('_', ' ')}")
    print(f"  {res.reason}")
    if not res.status.has_solution:
        return
    unit = "N" if res.cost in (Cost.F2, Cost.FINF) else "N·m"
    print(f"  optimum {res.cost.value} = {res.value:.6g} {unit}")
    print(format_contact_rows(contact_rows(grasp, res.f)))
    print(
        f"  worst cone residual {res.cone_violation:.3g} N (<= 0 inside), "
        f"least f_n - f_min {res.normal_margin:.3g} N; Clarabel {res.solver_status}, "
        f"{res.iterations} iterations"
    )


def _print_barrier(grasp, res) -> None:
    print(f"grasp {grasp.name}: barrier V ({res.method}): {res.status.value.replace('_', ' ')}")
    print(f"  {res.reason}")
    if res.V is None:
        return
    print(f"  V(y*) = {res.V:.6g} 1/N², quality 1/V = {res.quality:.6g} N², eps = {res.eps:g} N")
    print(f"  V_f = {res.V_f:.4g}, V_m = {res.V_m:.4g}, V_M = {res.V_M:.4g}")
    print(f"  Theta = {res.Theta:.4f} rad (sum of force-normal angles)")
    print(format_contact_rows(contact_rows(grasp, res.f)))
    print(f"  |grad V| = {res.grad_norm:.3g}, {res.iterations} iterations")


def run(args) -> int:
    grasp, sel = grasp_and_synergies(args)
    if args.cost == "barrier":
        res = barrier_quality(grasp, **sel, eps=args.eps, method=args.method)
        if args.json:
            print_json(barrier_dict(grasp, sel, res))
        else:
            _print_barrier(grasp, res)
        return 1 if res.status is BarrierStatus.SOLVER_FAILURE else 0
    res = optimize_forces(grasp, args.cost, **sel)
    if args.json:
        print_json(gfo_dict(grasp, sel, res))
    else:
        _print_gfo(grasp, res)
    return 1 if res.status is GFOStatus.SOLVER_FAILURE else 0
