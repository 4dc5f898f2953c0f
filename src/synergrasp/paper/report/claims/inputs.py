"""Rules of the inputs: the values, units and definitions the reconstruction takes from the
paper (or could not take, because they are not published). Their verdicts are "same",
"different" or "not comparable"; they are listed apart from the results and are never evidence.
"""

from __future__ import annotations

import math
import re

import numpy as np

from . import read
from .inputs_barrier import V_ij_rule, psi_rule, quality_rule
from .verdicts import DIFFERENT, NOT_COMPARABLE, SAME, same

_LAYOUTS = ("cherry", "ashtray")
_QUANTITY = {
    "force": "force",
    "length": "length",
    "stiffness_contact": "contact stiffness",
    "stiffness_joint": "joint stiffness",
}


def _unit_of(claim, key: str) -> tuple[str, float]:
    """(name, SI factor) of the paper's unit ``common/units/<key>``."""
    name = claim.claims["common"]["units"][key]
    return name, read.unit(f"common/units/{key}", name)[1]


def _unit(key):
    def ev(ctx, claim):
        quantity, factor = read.unit(claim.path, claim.value)
        ok = quantity == _QUANTITY[key]
        ours = f"SI; paper values x {factor:g} on reading" if ok else "SI"
        return ours, *same(
            ok,
            f"a {quantity} unit, converted to SI",
            f"{claim.value!r} is a {quantity} unit, not a {_QUANTITY[key]} unit",
        )

    return ev


def _values(ctx, attr: str) -> list[float]:
    return sorted({float(getattr(ctx.grasps[n], attr)) for n in _LAYOUTS})


def _param(attr: str, unit_key: str | None = None, what: str = ""):
    """A grasp parameter of both layouts against the paper's value (in the paper's unit)."""

    def ev(ctx, claim):
        name, factor = _unit_of(claim, unit_key) if unit_key else ("", 1.0)
        paper = read.number(claim.path, claim.value)
        ours = [v / factor for v in _values(ctx, attr)]
        ok = all(math.isclose(v, paper, rel_tol=1e-9) for v in ours)
        txt = ", ".join(f"{v:g}" for v in ours) + (f" {name}" if name else "")
        return txt, *same(
            ok, f"the same {what or attr} in both layouts", f"ours {txt} vs {paper:g}"
        )

    return ev


def _hand(ctx, claim):
    m = re.search(r"(\d+)-DoF", str(claim.value))
    dof = int(m.group(1)) if m else None
    n = {ctx.grasps[x].S_full.shape[1] for x in _LAYOUTS}
    ours = f"SynGrasp's 20-joint paradigmatic hand driven by {'/'.join(map(str, sorted(n)))} coordinates"
    if dof is None or n != {dof}:
        return ours, DIFFERENT, f"the paper's hand has {dof} DoF"
    return (
        ours,
        NOT_COMPARABLE,
        f"{dof} coordinates as the paper's; its D-H table is symbolic, our link lengths are a proxy",
    )


def _synergies(ctx, claim):
    m = re.search(r"(\d+)\s*x\s*(\d+)", str(claim.value))
    shape = (int(m.group(1)), int(m.group(2))) if m else None
    orth = "orthogonal" in str(claim.value) or "orthonormal" in str(claim.value)
    S = ctx.grasps["cherry"].S_full
    err = float(np.abs(S.T @ S - np.eye(S.shape[1])).max())
    ours = f"Santello {S.shape[0]}x{S.shape[1]} synergy matrix as distributed with SynGrasp, |S^T S - I| = {err:.1e}"
    ok = shape == S.shape and (err < 1e-12) == orth
    return ours, *same(
        ok, "the same shape and orthogonality", f"the paper's is {shape}, orthogonal: {orth}"
    )


def _stiffness_model(ctx, claim):
    d = read.definitions(claim.path, re.sub(r"\(eqs?\.[^)]*\)", "", str(claim.value)))
    form = {k: re.sub(r"\s", "", v) for k, v in d.items()}
    text_ok = (
        form.get("K") == "(Cs+JCqJ^T)^-1"
        and form.get("Cs", "").startswith("(1/kstru)")
        and form.get("Cq", "").startswith("(1/kss)")
    )
    errs = []
    for n in _LAYOUTS:
        g = ctx.grasps[n]
        K2 = np.linalg.inv(g.C_s_matrix + g.J @ g.C_q_matrix @ g.J.T)
        errs.append(float(np.abs(g.K - K2).max() / np.abs(K2).max()))
        errs.append(float(np.abs(g.C_s_matrix - np.eye(g.c) / g.k_stru).max() * g.k_stru))
        errs.append(float(np.abs(g.C_q_matrix - np.eye(g.J.shape[1]) / g.k_ss).max() * g.k_ss))
    err = max(errs)
    ours = f"K = (C_s + J C_q J^T)^-1, C_s = I/k_stru, C_q = I/k_ss (checked, rel. err {err:.1e})"
    return ours, *same(
        text_ok and err < 1e-10,
        "the same model",
        "a different formula" if not text_ok else "our K is not that formula",
    )


def _w_E(ctx, claim):
    paper = np.asarray(read.numbers(claim.path, claim.value), float)
    ours = {n: ctx.grasps[n].w_E for n in _LAYOUTS}
    ok = all(v.shape == paper.shape and np.allclose(v, paper) for v in ours.values())
    return str(ours["cherry"].tolist()), *same(ok, "the same net wrench", "a different net wrench")


def _contact_type(ctx, claim):
    paper = read.word(
        claim.path,
        claim.value,
        {
            "hard finger": "hard_finger",
            "pcwf": "hard_finger",
            "soft finger": "soft_finger",
            "sf": "soft_finger",
            "frictionless": "frictionless",
        },
    )
    ours = sorted({t.value for g in ctx.grasps.values() for t in g.contact_types})
    return ", ".join(ours), *same(
        ours == [paper], f"{paper} at every contact", f"the paper's is {paper}"
    )


def _gfo(ctx, claim):
    d = read.definitions(claim.path, str(claim.value).replace("assumptions", ","))
    w = float(read.formula(claim.path, d.get("we", "nan"), {"nan": math.nan}))
    z = float(read.formula(claim.path, d.get("z", "nan").split("(")[0], {"nan": math.nan}))
    ours_w = max(float(np.abs(ctx.grasps[n].w_E).max()) for n in _LAYOUTS)
    ours = (
        "min Psi(y), f = G_K^R w_E + E_s y in the friction cones, f_n >= f_min; no preload (z = 0), |w_E| = "
        + f"{ours_w:g}"
    )
    ok = w == ours_w and z == 0.0 and "f_n >= fmin" in str(claim.value)
    return ours, *same(
        ok, "the same problem (34) and assumptions", "a different problem or assumption"
    )


_COST_NAMES = {"f2": "||f||_2", "finf": "||f||_inf", "tau2": "||tau||_2", "eta2": "||eta||_2"}


def _costs(ctx, claim):
    from ...engine import COSTS

    paper = [re.match(r"\s*(\|\|\w+\|\|_\w+)", str(c)) for c in claim.value]
    paper = [m.group(1) if m else str(c) for m, c in zip(paper, claim.value, strict=True)]
    ours = [_COST_NAMES[c] for c in COSTS]
    return ", ".join(f"{c} ({k})" for k, c in zip(COSTS, ours, strict=True)), *same(
        sorted(paper) == sorted(ours), "the same four costs", f"the paper's are {paper}"
    )


_OUR_SOLVERS = ("clarabel", "nelder-mead")


def _solver(ctx, claim):
    names = [n.strip().lower() for n in re.findall(r"[A-Za-z][\w-]+", str(claim.value))]
    paper = [
        n
        for n in names
        if n
        in (
            "cvx",
            "sdpt3",
            "sedumi",
            "mosek",
            "clarabel",
            "ecos",
            "fminsearch",
            "nelder-mead",
            "newton",
        )
    ]
    ours = "Clarabel interior point (SOCP); damped Newton for V, Nelder-Mead as an option"
    if paper and all(n in _OUR_SOLVERS for n in paper):
        return ours, SAME, "the same solvers"
    return (
        ours,
        NOT_COMPARABLE,
        f"the paper uses {', '.join(paper) or 'unnamed solvers'}; the convex optima do not depend on the solver",
    )


#: What we do for each step of the paper's layout procedure, by the words of the step.
_STEPS = (
    ("nearest", SAME, "contacts by the nearest-point rule"),
    (
        "not public",
        NOT_COMPARABLE,
        "posture reconstructed (Santello's data per object is not public)",
    ),
    ("reasonable", NOT_COMPARABLE, "CG placed by a disclosed rule"),
    ("limbs", NOT_COMPARABLE, "limbs chosen by a disclosed criterion"),
)


def _procedure(ctx, claim):
    from .results import enumeration_note

    parts = []
    for layout in _LAYOUTS:
        d = ctx.candidates(layout)
        chosen = d.loc[d["selected"], "label"].iloc[0]
        parts.append(
            f"{layout}: {chosen}"
            + (
                ""
                if ctx.calibrated(layout)
                else " (no candidate met the criterion, geometric fit kept)"
            )
        )
    ours = (
        "chosen from a candidate family by a disclosed criterion (paper structure, S1 alone "
        "force-closure, least ||sigma_0||); " + "; ".join(parts) + "; contacts by the "
        "nearest-point rule; cherry limbs as the paper states, ashtray limbs (not stated in "
        "the paper) chosen by the same criterion from a contact enumeration"
        + enumeration_note(ctx, "ashtray")
    )
    steps = []
    for step in claim.value if isinstance(claim.value, list) else [claim.value]:
        hit = next((s for s in _STEPS if s[0] in str(step).lower()), None)
        steps.append(hit or (None, DIFFERENT, f"no counterpart for {step!r}"))
    verdicts = {s[1] for s in steps}
    v = (
        DIFFERENT
        if DIFFERENT in verdicts
        else NOT_COMPARABLE
        if NOT_COMPARABLE in verdicts
        else SAME
    )
    return ours, v, "; ".join(s[2] for s in steps)


def _contact_frame(ctx, claim):
    into = read.word(
        claim.path,
        claim.value,
        {
            "outward normal of the fingertip": 1,
            "into the object": 1,
            "outward normal of the object": -1,
            "out of the object": -1,
        },
    )
    dots = [
        float(c.normal @ (g.p_PE - c.p_PC))
        for g in ctx.grasps.values()
        for c in g.resolved_contacts
    ]
    ok = all(np.sign(d) == into for d in dots)
    ours = (
        "n along the normal from the contact into the object (n·(CG - p) > 0 at every "
        "contact); G_i = [R; [p-o]x R] (43)"
    )
    return ours, *same(ok, "the same normal direction", "the opposite normal direction")


# ---- the layouts ------------------------------------------------------------------------------
def _type(layout):
    def ev(ctx, claim):
        kind = read.word(claim.path, claim.value, {"precision": "precision", "power": "power"})
        g = ctx.grasps[layout]
        distal = all(c.link == g.hand.finger(c.finger).dh.shape[0] for c in g.resolved_contacts)
        ours = "precision" if distal else "power"
        fingers = len({c.finger for c in g.resolved_contacts})
        txt = f"{ours} grasp: {len(g.resolved_contacts)} limbs of {fingers} fingers" + (
            " (all distal)" if distal else ""
        )
        return txt, *same(ours == kind, "the same kind of grasp", f"the paper's is a {kind} grasp")

    return ev


def _n_contacts(layout):
    def ev(ctx, claim):
        k = len(ctx.grasps[layout].resolved_contacts)
        return str(k), *same(
            k == read.number(claim.path, claim.value),
            "the same number of contacts",
            "a different count",
        )

    return ev


def _c(layout):
    def ev(ctx, claim):
        c = ctx.structure[layout]["c"]
        return str(c), *same(
            c == read.number(claim.path, claim.value),
            "the same number of force components (3 per hard-finger contact)",
            f"ours {c}",
        )

    return ev


_FINGERS = ("thumb", "index", "middle", "ring", "little")


def _contacts(layout):
    def ev(ctx, claim):
        cs = ctx.grasps[layout].resolved_contacts
        ours = ", ".join(f"{c.finger} link {c.link}" for c in cs)
        named = [f for f in _FINGERS if re.search(rf"\b{f}\b", str(claim.value))]
        if not named:
            return ours, NOT_COMPARABLE, "the paper does not state its limbs; ours are our choice"
        mine = sorted({c.finger for c in cs}, key=_FINGERS.index)
        return ours, *same(
            mine == named,
            f"the same fingers ({', '.join(named)}); ours on the distal limbs",
            f"the paper's fingers are {', '.join(named)}",
        )

    return ev


def _ours_unpublished(g, what):
    if what == "object_CG_mm":
        return g.p_PE * 1e3
    if what == "joint_posture_rad":
        return g.posture
    if what == "contact_points_mm":
        return np.array([c.p_PC * 1e3 for c in g.resolved_contacts])
    return np.array([c.normal for c in g.resolved_contacts])


def _unpublished(layout, what):
    def ev(ctx, claim):
        v = _ours_unpublished(ctx.grasps[layout], what)
        ours = f"{np.round(v, 3).tolist()}"
        if claim.value is None:
            return (
                ours,
                NOT_COMPARABLE,
                "not published in the paper; ours come from the layout's reconstruction",
            )
        p = np.asarray(claim.value, float)
        ok = p.shape == v.shape and np.allclose(v, p, rtol=0.05, atol=1.0 if "mm" in what else 0.05)
        return ours, *same(ok, "the same values (5%, 1 mm, 0.05)", "different values")

    return ev


def _barrier_nominal(key):
    def ev(ctx, claim):
        from ...studies import BARRIER_NOMINAL

        v, p = BARRIER_NOMINAL[key], read.number(claim.path, claim.value)
        return f"{v:g}", *same(math.isclose(v, p), "the same setting", f"ours {v:g} vs {p:g}")

    return ev


def _ashtray_mu_sweep(key):
    def ev(ctx, claim):
        from ...studies import barrier_settings

        st = [s for s in barrier_settings("ashtray") if s["group"] == "mu"]
        ours = [float(s[key]) for s in st]
        paper = read.numbers(claim.path, claim.value)
        if key != "mu":  # one f_min, f_max for every mu
            ours = sorted(set(ours))
        ok = ours == paper
        return ", ".join(f"{v:g}" for v in ours), *same(
            ok, "the same setting(s)", f"ours {ours} vs {paper}"
        )

    return ev


INPUT_RULES = {
    "common/hand": _hand,
    "common/synergies": _synergies,
    **{f"common/units/{k}": _unit(k) for k in _QUANTITY},
    "common/stiffness_model": _stiffness_model,
    "common/nominal_stiffness/kstru_N_per_mm": _param("k_stru", "stiffness_contact", "k_stru"),
    "common/nominal_stiffness/kss_Nmm_per_rad": _param("k_ss", "stiffness_joint", "k_ss"),
    "common/table4_nominal/net_wrench_we": _w_E,
    "common/table4_nominal/contact_type": _contact_type,
    "common/table4_nominal/mu": _param("mu"),
    "common/table4_nominal/fmin_N": _param("f_min", "force", "f_min"),
    "common/gfo_problem_eq34": _gfo,
    "common/costs": _costs,
    "common/solver_used_in_paper": _solver,
    "common/grasp_layout_procedure": _procedure,
    "common/contact_frame": _contact_frame,
    "common/V_barrier/psi_friction": psi_rule("f"),
    "common/V_barrier/psi_min": psi_rule("m"),
    "common/V_barrier/psi_max": psi_rule("M"),
    "common/V_barrier/V_ij": V_ij_rule,
    "common/V_barrier/quality_index": quality_rule,
    **{f"{n}/type": _type(n) for n in _LAYOUTS},
    **{f"{n}/n_contacts": _n_contacts(n) for n in _LAYOUTS},
    **{f"{n}/contacts": _contacts(n) for n in _LAYOUTS},
    **{f"{n}/c": _c(n) for n in _LAYOUTS},
    **{
        f"{n}/{w}": _unpublished(n, w)
        for n in _LAYOUTS
        for w in ("object_CG_mm", "joint_posture_rad", "contact_points_mm", "contact_normals")
    },
    "cherry/results/V_cost/params/mu": _barrier_nominal("mu"),
    "cherry/results/V_cost/params/fmin_N": _barrier_nominal("f_min"),
    "cherry/results/V_cost/params/fmax_N": _barrier_nominal("f_max"),
    "ashtray/results/V_cost/mu_sweep/fmin_N": _ashtray_mu_sweep("f_min"),
    "ashtray/results/V_cost/mu_sweep/fmax_N": _ashtray_mu_sweep("f_max"),
    "ashtray/results/V_cost/mu_sweep/mu": _ashtray_mu_sweep("mu"),
}
