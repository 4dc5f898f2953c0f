"""Every claim of the paper's ``claims.json`` beside our value: "matches", "differs" or
"not comparable", with a one-line reason.

:func:`claim_paths` flattens the claims file into leaf paths (``cherry/c``, ...);
:data:`EVALUATORS` has one function per path, each computing our value from the study tables
and deciding the verdict by a stated rule (numbers: relative tolerance :data:`RTOL`; counts and
sets: equality; trends: the checks its reason names). :func:`claims_table` refuses to run if a
path has no evaluator, so no claim is silently dropped.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...errors import InputError
from .context import FC, ReportContext, rel_close

MATCHES, DIFFERS, NOT_COMPARABLE = "matches", "differs", "not comparable"
#: Relative tolerance for a number to "match" the paper's (which prints 2-3 digits).
RTOL = 0.05
#: Relative tolerance for "constant" (plateau) and "non-increasing" checks on our curves.
FLAT = 1e-6
#: The reason of a claim used to select the reconstruction (see synergrasp.paper.layouts.select_layout).
SELECTED = "used to select the reconstruction (S1-alone force closure is the selection criterion), not evidence"
RECON = "our posture, CG and link lengths are reconstructions (the paper's are not published; see the reconstruction-sensitivity table)"


def claim_paths(claims: dict) -> list[tuple[str, object]]:
    """Leaf ``(path, value)`` pairs of the claims file (``_description`` excluded)."""
    out = []

    def walk(o, p):
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, [*p, k])
        else:
            out.append(("/".join(p), o))

    for k, v in claims.items():
        if k != "_description":
            walk(v, [k])
    return out


def _verdict(ok: bool, why_ok: str, why_not: str) -> tuple[str, str]:
    return (MATCHES, why_ok) if ok else (DIFFERS, why_not)


def _fmt(v, unit="") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undefined"
    return f"{v:.3g}{(' ' + unit) if unit else ''}"


def _curve_defined(c):
    return c.dropna()


def _non_increasing(c) -> bool:
    d = _curve_defined(c).to_numpy()
    return bool(np.all(np.diff(d) <= FLAT * np.abs(d[:-1]) + 1e-12))


def _plateau_from(c, s0) -> bool:
    d = _curve_defined(c)
    d = d[d.index >= s0]
    return bool(len(d) and np.all(np.abs(d - d.iloc[0]) <= FLAT * abs(d.iloc[0]) + 1e-12))


def _trend(ctx: ReportContext, layout: str, cost: str, variant="nominal", table="order"):
    """(ok, text): non-increasing where defined, constant from where e_s reaches e."""
    c = ctx.curve(layout, cost, variant, table=table)
    reach = ctx.e_reach(layout)
    first = _curve_defined(c).index.min() if not _curve_defined(c).empty else None
    if first is None:
        return False, "never force-closure"
    if reach is None:
        return False, "e_s never reaches e"
    ni, pl = _non_increasing(c), _plateau_from(c, reach)
    # the plateau starts exactly at reach: the value before it (if defined) is larger
    before = c.get(reach - 1, math.nan)
    starts = math.isnan(before) or before > c[reach] * (1 + FLAT)
    text = (
        f"defined from s = {first}, {'non-increasing' if ni else 'NOT monotone'}, "
        f"{'constant' if pl else 'NOT constant'} from s = {reach} (e_s = e)"
        + ("" if starts else ", but already flat before")
    )
    return ni and pl, text


# ---- evaluators -----------------------------------------------------------------------------
Evaluator = Callable[[ReportContext, object], tuple[str, str, str]]


def _const(ours: str, verdict: str, reason: str) -> Evaluator:
    return lambda ctx, paper: (ours, verdict, reason)


def _number(layout: str, key: str) -> Evaluator:
    def ev(ctx, paper):
        v = ctx.structure[layout][key]
        return (str(v), *_verdict(v == paper, "same structural number", f"ours {v} vs {paper}"))

    return ev


def _n_contacts(layout):
    def ev(ctx, paper):
        k = len(ctx.grasps[layout].resolved_contacts)
        return str(k), *_verdict(k == paper, "same number of contacts", "different count")

    return ev


def _contacts(layout, comparable: bool):
    def ev(ctx, paper):
        ours = ", ".join(f"{c.finger} link {c.link}" for c in ctx.grasps[layout].resolved_contacts)
        if comparable:
            return ours, MATCHES, "thumb, index and middle distal (fingertip) limbs, as stated"
        return ours, NOT_COMPARABLE, "the paper does not state its limbs; ours are our choice"

    return ev


def _unpublished(layout, what):
    def ev(ctx, paper):
        g = ctx.grasps[layout]
        if what == "cg":
            ours = f"{np.round(g.p_PE * 1e3, 2).tolist()} mm (palm frame)"
        elif what == "posture":
            ours = f"{np.round(g.posture, 3).tolist()} rad"
        elif what == "points":
            ours = (
                "; ".join(
                    f"{c.finger}: {np.round(c.p_PC * 1e3, 1).tolist()}" for c in g.resolved_contacts
                )
                + " mm"
            )
        else:
            ours = "; ".join(
                f"{c.finger}: {np.round(c.normal, 3).tolist()}" for c in g.resolved_contacts
            )
        return (
            ours,
            NOT_COMPARABLE,
            "not published in the paper; ours come from the layout's reconstruction",
        )

    return ev


def _param(getter, unit=""):
    def ev(ctx, paper):
        v = getter(ctx)
        ok = np.allclose(np.asarray(v, float), np.asarray(paper, float))
        return (f"{v}{(' ' + unit) if unit else ''}",
                *_verdict(ok, "the same input value", "a different input value"))  # fmt: skip

    return ev


def _cherry_s1_f2(ctx, paper):
    st = ctx.closure("cherry").get(1)
    v = ctx.curve("cherry", "f2").get(1, math.nan)
    ours = f"S1 alone: {st}, ||f||_2 = {_fmt(v, 'N')}"
    if st != FC:
        return ours, DIFFERS, f"S1 alone is not force-closure for us; {RECON}"
    pre = (
        "S1-alone closure was used to select the reconstruction (not evidence); the value is "
        "a test: "
        if ctx.calibrated("cherry")
        else ""
    )
    return ours, *_verdict(rel_close(v, 0.284, RTOL), pre + "||f||_2 within 5% of 0.284 N",
                           pre + f"||f||_2 differs from 0.284 N by more than 5%; {RECON}")  # fmt: skip


def _trend_ev(layout, cost):
    def ev(ctx, paper):
        ok, text = _trend(ctx, layout, cost)
        return text, *_verdict(
            ok, "decreasing, then a plateau from e_s = e", f"trend differs; {RECON}"
        )

    return ev


def _single(layout, expected):
    def ev(ctx, paper):
        ours = ctx.single_fc(layout)
        txt = ", ".join(f"S{i}" for i in ours) or "none"
        pre = (
            "S1's membership was used to select the reconstruction (not evidence); the rest "
            "is a test: "
            if ctx.calibrated(layout)
            else ""
        )
        return txt, *_verdict(
            ours == expected, pre + "the same set", pre + f"a different set; {RECON}"
        )

    return ev


def _enumeration_note(ctx, layout) -> str:
    """The contact enumeration's evidence (``""`` if the run has no enumeration table)."""
    t = ctx.tables.get(f"{layout}_enumeration")
    if t is None or t.empty:
        return ""
    r, least = t.iloc[0], t["first_fc_s"].min()
    least = "none up to s = 15" if math.isnan(least) else f"{int(least)}"
    return (
        f"; the contact enumeration ({int(r['n_candidates'])} candidates, every six limbs "
        f"touching with all five fingers, {int(r['n_paper_structure'])} with the paper's "
        "structure) "
        f"has {int(r['n_s1_fc'])} S1-alone force-closure with that structure (largest margin "
        f"t* = {r['s1_margin']:.3g}, least s {least} among the "
        f"{len(t)} best)"
    )


def _s1_fc(layout, cost):
    def ev(ctx, paper):
        st = ctx.closure(layout).get(1)
        v = ctx.curve(layout, cost).get(1, math.nan)
        if ctx.calibrated(layout):
            return f"S1 alone: {st} ({cost} = {_fmt(v, 'N')})", NOT_COMPARABLE, SELECTED
        return (f"S1 alone: {st} ({cost} = {_fmt(v, 'N')})",
                *_verdict(st == FC, "force-closure with S1 alone", f"not force-closure with S1 alone; {RECON}{_enumeration_note(ctx, layout)}"))  # fmt: skip

    return ev


def _finf_plateau(ctx, paper):
    c = ctx.curve("cherry", "finf")
    f_min = ctx.grasps["cherry"].f_min
    at = [int(s) for s, v in c.dropna().items() if abs(v - f_min) <= 1e-6 * f_min]
    s3 = [v for s, v in c.items() if s >= 3]
    ok = all(not math.isnan(v) and abs(v - f_min) <= 1e-6 * f_min for v in s3)
    ours = f"||f||_inf = f_min = {f_min} N at s = {at[0]}..{at[-1]}" if at else "never at f_min"
    return ours, *_verdict(
        ok, "equals f_min for every s >= 3", f"not at f_min for every s >= 3; {RECON}"
    )


def _eta_increase(ctx, paper):
    c = ctx.curve("cherry", "eta2")
    reach = ctx.e_reach("cherry")
    d = c[c.index >= reach].dropna()
    inc = bool(len(d) > 1 and d.iloc[-1] > d.iloc[0] * (1 + 1e-3))
    nondec = bool(np.all(np.diff(d.to_numpy()) >= -FLAT * d.to_numpy()[:-1]))
    ours = f"||eta||_2 from {_fmt(d.iloc[0], 'N·m')} at s = {reach} to {_fmt(d.iloc[-1], 'N·m')} at s = 15"
    return ours, *_verdict(
        inc and nondec, "increases beyond s = e_s = e", "does not increase beyond e"
    )


def _tau_like_f2(ctx, paper):
    ok, text = _trend(ctx, "cherry", "tau2")
    ok2, _ = _trend(ctx, "cherry", "f2")
    return text, *_verdict(ok == ok2 and ok, "the same shape as ||f||_2 (decrease, plateau at e)",
                           "a different shape from ||f||_2")  # fmt: skip


def _v_trend(ctx, paper):
    d = ctx.barrier("cherry").set_index("s").sort_index()
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "V never defined", DIFFERS, f"no strictly feasible force; {RECON}"
    reach = ctx.e_reach("cherry")
    parts, good = [], True
    first = int(ok.index[0])
    dec = _non_increasing(ok["V"])
    flat = _plateau_from(ok["V"], reach)
    parts.append(f"V defined from s = {first}, {'non-increasing' if dec else 'not monotone'}, "
                 f"{'constant' if flat else 'not constant'} from s = {reach}")  # fmt: skip
    good &= dec and flat and first == 1
    dom = ok[["V_f", "V_m", "V_M"]].mean().idxmax()
    parts.append(f"dominant part {dom}")
    good &= dom == "V_f"
    th = ok[[c for c in ok.columns if c.startswith("theta_")]]
    most = int(np.argmax(th.iloc[0].to_numpy() - th.iloc[-1].to_numpy())) + 1
    parts.append(f"theta_{most} decreases most")
    good &= most == 2
    theta_follows = bool(np.corrcoef(ok["Theta"], ok["V"])[0, 1] > 0) if len(ok) > 2 else False
    parts.append("Theta follows V" if theta_follows else "Theta does not follow V")
    good &= theta_follows
    return "; ".join(parts), *_verdict(good, "every part of the trend holds",
                                       f"at least one part differs; {RECON}")  # fmt: skip


def _monotone_in(ctx, layout, group, col, increasing_V_with_param: bool):
    """Does V rise (or fall) with the parameter at every s where all settings are defined?"""
    d = ctx.barrier(layout, group)
    piv = d.pivot_table(index="s", columns=col, values="V").dropna()
    if piv.empty or piv.shape[1] < 2:
        return None, "no s where every setting is defined"
    diffs = np.diff(piv.to_numpy(), axis=1)
    ok = bool(np.all(diffs > 0) if increasing_V_with_param else np.all(diffs < 0))
    return (
        ok,
        f"{'rises' if increasing_V_with_param else 'falls'} with {col} at every s ({len(piv)} s values)"
        if ok
        else f"not monotone in {col}",
    )


def _v_sensitivity(layout, mu_too=True):
    def ev(ctx, paper):
        checks = []
        if mu_too:
            checks.append(("mu", _monotone_in(ctx, layout, "mu", "mu", False)))
        checks.append(("f_min", _monotone_in(ctx, layout, "f_min", "f_min", True)))
        checks.append(("f_max", _monotone_in(ctx, layout, "f_max", "f_max", False)))
        ours = "; ".join(f"V {t}" for _, (_, t) in checks)
        ok = all(c is True for _, (c, _) in checks)
        return ours, *_verdict(ok, "V rises as mu falls, f_min rises, f_max falls",
                               "some direction differs (see our value)")  # fmt: skip

    return ev


def _cg_trend(layout):
    def ev(ctx, paper):
        labels = [v for v in ctx.tables[f"{layout}_centre"]["variant"].unique() if v != "nominal"]
        bad = []
        for v in labels:
            c = ctx.curve(layout, "f2", v, table="centre")
            if _curve_defined(c).empty or not _non_increasing(c):
                bad.append(v)
        vb = ctx.barrier(layout, "centre")
        for lab, g in vb.groupby("label"):
            if not _non_increasing(g.set_index("s").sort_index()["V"]):
                bad.append(f"V {lab}")
        ours = ("||f||_2 and V non-increasing in s for every displacement" if not bad
                else "trend breaks for: " + ", ".join(bad))  # fmt: skip
        return ours, *_verdict(not bad, "same monotone trend under every +-5 mm displacement",
                               "the trend changes for some displacements")  # fmt: skip

    return ev


def _stiff_trend(layout):
    def ev(ctx, paper):
        t = ctx.tables[f"{layout}_order"]
        bad = []
        for v in t["variant"].unique():
            for cost in ("f2", "finf"):
                c = ctx.curve(layout, cost, v)
                if _curve_defined(c).empty or not _non_increasing(c):
                    bad.append(f"{cost} {v}")
        ours = ("k_ss 25, 50 N·mm/rad and k_stru 5, 10 N/mm: " +
                ("||f||_2, ||f||_inf non-increasing for all" if not bad else "trend breaks: " + ", ".join(bad)))  # fmt: skip
        return ours, *_verdict(
            not bad, "trends robust to the stiffness variants", "some variant differs"
        )

    return ev


def _ashtray_f2(ctx, paper):
    ok, text = _trend(ctx, "ashtray", "f2")
    c = ctx.curve("ashtray", "f2")
    shape = ""
    if not math.isnan(c.get(1, math.nan)):
        d12 = c[1] - c[2]
        d24 = c[2] - c[4]
        d4e = c[4] - c.dropna().iloc[-1]
        shape_ok = d12 > d24 > d4e
        shape = f"; drops {d12:.3g}, {d24:.3g}, {d4e:.3g} N over s 1-2, 2-4, 4-15"
        ok &= shape_ok
    else:
        ok = False
    return text + shape, *_verdict(ok, "monotone to e, rapid then lighter then flat",
                                   f"trend differs; {RECON}")  # fmt: skip


def _ashtray_variants_s1(ctx, paper):
    vs = ["k_ss = 25 N·mm/rad", "k_ss = 50 N·mm/rad", "k_stru = 5 N/mm", "k_stru = 10 N/mm"]
    firsts = {v: ctx.first_fc("ashtray", v) for v in vs}
    nominal = ctx.first_fc("ashtray")
    ours = f"first force-closure s: nominal {nominal}; " + "; ".join(
        f"{v}: {s}" for v, s in firsts.items()
    )
    ok = nominal == 1 and all(s is not None and 1 < s <= 3 for s in firsts.values())
    pre = (
        "nominal closure at s = 1 was used to select the reconstruction (not evidence); the "
        "variants are a test: "
        if ctx.calibrated("ashtray")
        else ""
    )
    return ours, *_verdict(ok, pre + "nominal FC at s = 1, the variants from s = 2 or 3",
                           pre + f"pattern differs; {RECON}")  # fmt: skip


def _ashtray_cg_z(ctx, paper):
    s = ctx.first_fc("ashtray", "z+5 mm", table="centre")
    return (f"z+5 mm: first force-closure s = {s}",
            *_verdict(s == 3, "not force-closure for s < 3, force-closure at s = 3", f"different; {RECON}"))  # fmt: skip


def _summary(ctx, layout="ashtray"):
    from ..studies import subset_summary

    key = "_summary_" + layout
    if key not in ctx.extra:
        ctx.extra[key] = subset_summary(ctx.tables[f"{layout}_subsets_paper"]).set_index("size")
    return ctx.extra[key]


def _fc_subsets(ctx, size):
    t = ctx.tables["ashtray_subsets_paper"]
    d = t[(t["size"] == size) & (t["cost"] == "f2") & (t["closure"] == FC)]
    return list(d["synergies"])


def _dim123(ctx, paper):
    sm = _summary(ctx)
    n = {k: int(sm.loc[k, "n_force_closure"]) for k in (1, 2, 3)}
    return (f"force-closure subsets of size 1, 2, 3: {n[1]}, {n[2]}, {n[3]}",
            *_verdict(sum(n.values()) == 0, "none, as in the paper", f"some found; {RECON}"))  # fmt: skip


def _sub_field(size, field, kind):
    def ev(ctx, paper):
        sm = _summary(ctx)
        r = sm.loc[size]
        if kind == "count":
            v = int(r["n_force_closure"])
            return str(v), *_verdict(v == paper, "the same count", f"ours {v} vs {paper}; {RECON}")
        if kind == "of":
            v = int(r["n_subsets"])
            return str(v), *_verdict(v == paper, f"C(11,{size}) = {v}", "different count")
        if kind == "fraction":
            v = 100 * float(r["fraction"])
            p = float(str(paper).rstrip("%"))
            return f"{v:.3g}%", *_verdict(
                abs(v - p) <= 0.05, "the same fraction", f"ours {v:.3g}% vs {paper}; {RECON}"
            )
        if kind == "set":
            fc = _fc_subsets(ctx, size)
            want = ",".join(paper)
            return (", ".join(fc) or "none",
                    *_verdict(fc == [want], "the same single subset", f"a different set; {RECON}"))  # fmt: skip
        if kind == "subset_value":
            t = ctx.tables["ashtray_subsets_paper"]
            want = ",".join(["S5", "S6", "S7", "S13"])
            d = t[(t["synergies"] == want) & (t["cost"] == "f2")]
            v = float(d["value"].iloc[0]) if len(d) else math.nan
            return (f"{want}: {_fmt(v, 'N')} ({d['closure'].iloc[0] if len(d) else 'absent'})",
                    *_verdict(rel_close(v, paper, RTOL), "within 5%", f"ours {_fmt(v)}; {RECON}"))  # fmt: skip
        if kind == "best":
            best = r["best"]
            want = ",".join(paper)
            return (best or "none",
                    *_verdict(best == want, "the same best subset", f"a different best subset; {RECON}"))  # fmt: skip
        if kind == "best_printed":
            best = r["best"]
            return (best or "none", NOT_COMPARABLE,
                    "the paper prints 5 synergies for a size-6 subset (typo), so it cannot be compared")  # fmt: skip
        v = float(r[field])
        return _fmt(v, "N" if field != "variance" else "N²"), *_verdict(
            rel_close(v, float(paper), RTOL), "within 5%", f"ours {_fmt(v)} vs {paper}; {RECON}"
        )

    return ev


def _ashtray_mu_result(ctx, paper):
    d = ctx.barrier("ashtray", "mu")
    firsts = {}
    for mu, g in d.groupby("mu"):
        ok = g[g["status"] == "optimal"]
        firsts[float(mu)] = int(ok["s"].min()) if len(ok) else None
    want = {1.0: 1, 0.8: 1, 0.6: 4, 0.4: 5}
    ours = "; ".join(
        f"mu = {m:g}: V defined from s = {s}" for m, s in sorted(firsts.items(), reverse=True)
    )
    return ours, *_verdict(firsts == want, "the same least s per mu", f"different; {RECON}")


def _eps(ctx, paper):
    worst = 0.0
    for layout in ("cherry", "ashtray"):
        d = ctx.barrier(layout, "eps")
        piv = d.pivot_table(index="s", columns="eps", values="V").dropna()
        if not piv.empty:
            worst = max(worst, float((piv.max(axis=1) / piv.min(axis=1) - 1).max()))
    return (f"largest relative spread of V(y*) over the eps values, both layouts: {worst:.2e}",
            *_verdict(worst <= 0.01, "substantially the same (spread <= 1%)", "V changes with eps"))  # fmt: skip


def _stiffness_model(ctx, paper):
    g = ctx.grasps["cherry"]
    K2 = np.linalg.inv(g.C_s_matrix + g.J @ g.C_q_matrix @ g.J.T)
    err = float(np.abs(g.K - K2).max() / np.abs(K2).max())
    return (f"K = (C_s + J C_q J^T)^-1, C_s = I/k_stru, C_q = I/k_ss (checked, rel. err {err:.1e})",
            *_verdict(err < 1e-10, "the same model", "different"))  # fmt: skip


def _orthonormal(ctx, paper):
    S = ctx.grasps["cherry"].S_full
    err = float(np.abs(S.T @ S - np.eye(S.shape[1])).max())
    return (f"Santello 15x15 synergy matrix as distributed with SynGrasp, |S^T S - I| = {err:.1e}",
            *_verdict(err < 1e-12, "an orthogonal 15x15 PCA matrix of Santello's data", "not orthogonal"))  # fmt: skip


def _layout_procedure(ctx, paper):
    parts = []
    for layout in ("cherry", "ashtray"):
        d = ctx.candidates(layout)
        chosen = d.loc[d["selected"], "label"].iloc[0]
        parts.append(f"{layout}: {chosen}" + ("" if ctx.calibrated(layout) else
                     " (no candidate met the criterion, geometric fit kept)"))  # fmt: skip
    ours = (
        "chosen from a candidate family by a disclosed criterion (paper structure, S1 alone "
        "force-closure, least ||sigma_0||); "
        + "; ".join(parts)
        + "; contacts by the nearest-point rule; cherry limbs as the paper states, ashtray "
        "limbs (not stated in the paper) chosen by the same criterion from a contact "
        "enumeration" + _enumeration_note(ctx, "ashtray")
    )
    return (
        ours,
        DIFFERS,
        "the per-object mean postures and CGs are not public, so they are reconstructed",
    )


_WO = "results/without_S1_to_S4 (combinatorial search over S5..S15, 11 synergies)"


def _both(getter):
    return lambda ctx: sorted({getter(ctx.grasps[n]) for n in ("cherry", "ashtray")})[0]


EVALUATORS: dict[str, Evaluator] = {
    "common/hand": _const(
        "SynGrasp's 20-joint paradigmatic hand driven by the paper's 15 coordinates",
        NOT_COMPARABLE,
        "the paper gives symbolic DH tables only; link lengths are a proxy",
    ),
    "common/synergies": _orthonormal,
    "common/units/force": _const("N", MATCHES, "the same unit"),
    "common/units/length": _const(
        "m (SI), mm in the report", NOT_COMPARABLE, "a unit convention; values converted"
    ),
    "common/units/stiffness_contact": _const(
        "N/m (SI)", NOT_COMPARABLE, "a unit convention; values converted"
    ),
    "common/units/stiffness_joint": _const(
        "N·m/rad (SI)", NOT_COMPARABLE, "a unit convention; values converted"
    ),
    "common/stiffness_model": _stiffness_model,
    "common/nominal_stiffness/kstru_N_per_mm": _param(
        lambda c: _both(lambda g: g.k_stru / 1000.0)(c), "N/mm"
    ),
    "common/nominal_stiffness/kss_Nmm_per_rad": _param(
        lambda c: _both(lambda g: g.k_ss * 1000.0)(c), "N·mm/rad"
    ),
    "common/table4_nominal/net_wrench_we": _param(lambda c: c.grasps["cherry"].w_E.tolist()),
    "common/table4_nominal/contact_type": lambda ctx, p: (
        ", ".join(sorted({t.value for g in ctx.grasps.values() for t in g.contact_types})),
        *_verdict(
            all(t.value == "hard_finger" for g in ctx.grasps.values() for t in g.contact_types),
            "hard finger (PCWF) at every contact",
            "another contact type",
        ),
    ),
    "common/table4_nominal/mu": _param(lambda c: _both(lambda g: g.mu)(c)),
    "common/table4_nominal/fmin_N": _param(lambda c: _both(lambda g: g.f_min)(c), "N"),
    "common/gfo_problem_eq34": _const(
        "min Psi(y), f = G_K^R w_E + E_s y in the friction cones, f_n >= f_min, z = 0, w_E = 0",
        MATCHES,
        "the same problem (34)",
    ),
    "common/costs": _const(
        "f2, finf (component-wise), tau2 (J^T f), eta2 (S^T J^T f)", MATCHES, "the same four costs"
    ),
    "common/solver_used_in_paper": _const(
        "Clarabel interior point (SOCP); damped Newton for V",
        NOT_COMPARABLE,
        "different solvers; the convex optima do not depend on the solver",
    ),
    "common/grasp_layout_procedure": _layout_procedure,
    "common/contact_frame": _const(
        "frame with n along the normal from the contact to CG (into the object); G_i = [R; [p-o]x R]",
        MATCHES,
        "the same frame convention and grasp matrix (43)",
    ),
    "common/V_barrier/psi_friction": _const(
        "alpha ||f_ij|| - f_ij3, alpha = (1 + mu^2)^-1/2", MATCHES, "the same expression (36)"
    ),
    "common/V_barrier/psi_min": _const("f_min - f_ij3", MATCHES, "the same expression (37)"),
    "common/V_barrier/psi_max": _const("||f_ij|| - f_max", MATCHES, "the same expression (38)"),
    "common/V_barrier/V_ij": _const(
        "V = 1/(2 psi^2) for psi < -eps, a psi^2 + b psi + c otherwise, d = 2, a = 3/(2 eps^4), b = 4/eps^3, c = 3/eps^2 (synergrasp.forces.barrier)",
        MATCHES,
        "the same function (41); C2 at psi = -eps",
    ),
    "common/V_barrier/quality_index": _const(
        "1/V(y*) (column 'quality')", MATCHES, "the same index"
    ),
    "common/V_barrier/eps_tested": _eps,
    # cherry
    "cherry/type": _const("precision grasp: three distal limbs", MATCHES, "the same kind of grasp"),
    "cherry/n_contacts": _n_contacts("cherry"),
    "cherry/contacts": _contacts("cherry", True),
    **{f"cherry/{k}": _number("cherry", k) for k in ("c", "rank_G", "h", "e", "p")},
    "cherry/object_CG_mm": _unpublished("cherry", "cg"),
    "cherry/joint_posture_rad": _unpublished("cherry", "posture"),
    "cherry/contact_points_mm": _unpublished("cherry", "points"),
    "cherry/contact_normals": _unpublished("cherry", "normals"),
    "cherry/results/psi_f_2norm/s=1 (S1 only)": _cherry_s1_f2,
    "cherry/results/psi_f_2norm/trend": _trend_ev("cherry", "f2"),
    "cherry/results/single_synergy_force_closure": _single("cherry", [1, 3, 4]),
    "cherry/results/psi_f_inf/s=1": _s1_fc("cherry", "finf"),
    "cherry/results/psi_f_inf/plateau_for_s>=3": _finf_plateau,
    "cherry/results/psi_eta": _eta_increase,
    "cherry/results/psi_tau": _tau_like_f2,
    "cherry/results/V_cost/params/mu": _const("0.5", MATCHES, "the same input value"),
    "cherry/results/V_cost/params/fmin_N": _const("1.0 N", MATCHES, "the same input value"),
    "cherry/results/V_cost/params/fmax_N": _const("30.0 N", MATCHES, "the same input value"),
    "cherry/results/V_cost/trend": _v_trend,
    "cherry/results/V_sensitivity": _v_sensitivity("cherry"),
    "cherry/results/CG_sensitivity": _cg_trend("cherry"),
    "cherry/results/stiffness_sensitivity": _stiff_trend("cherry"),
    # ashtray
    "ashtray/type": _const(
        "power grasp: six limbs around a flat object", MATCHES, "the same kind of grasp"
    ),
    "ashtray/n_contacts": _n_contacts("ashtray"),
    "ashtray/contacts": _contacts("ashtray", False),
    **{f"ashtray/{k}": _number("ashtray", k) for k in ("c", "rank_G", "h", "e", "p")},
    "ashtray/object_CG_mm": _unpublished("ashtray", "cg"),
    "ashtray/joint_posture_rad": _unpublished("ashtray", "posture"),
    "ashtray/contact_points_mm": _unpublished("ashtray", "points"),
    "ashtray/contact_normals": _unpublished("ashtray", "normals"),
    "ashtray/results/psi_f_2norm": _ashtray_f2,
    "ashtray/results/single_synergy_force_closure": _single("ashtray", [1]),
    "ashtray/results/not_force_closure_at_s=1": _ashtray_variants_s1,
    "ashtray/results/CG_sensitivity": _ashtray_cg_z,
    f"ashtray/{_WO}/dim_1_2_3": _dim123,
    f"ashtray/{_WO}/dim_4/force_closure": _sub_field(4, "", "count"),
    f"ashtray/{_WO}/dim_4/of": _sub_field(4, "", "of"),
    f"ashtray/{_WO}/dim_4/subset": _sub_field(4, "", "set"),
    f"ashtray/{_WO}/dim_4/||f||_2": _sub_field(4, "", "subset_value"),
    f"ashtray/{_WO}/dim_5/force_closure": _sub_field(5, "", "count"),
    f"ashtray/{_WO}/dim_5/of": _sub_field(5, "", "of"),
    f"ashtray/{_WO}/dim_5/fraction": _sub_field(5, "", "fraction"),
    f"ashtray/{_WO}/dim_5/mean_||f||_2": _sub_field(5, "mean", "value"),
    f"ashtray/{_WO}/dim_5/variance": _sub_field(5, "variance", "value"),
    f"ashtray/{_WO}/dim_5/best": _sub_field(5, "", "best"),
    f"ashtray/{_WO}/dim_5/best_||f||_2": _sub_field(5, "best_value", "value"),
    f"ashtray/{_WO}/dim_6/force_closure": _sub_field(6, "", "count"),
    f"ashtray/{_WO}/dim_6/of": _sub_field(6, "", "of"),
    f"ashtray/{_WO}/dim_6/fraction": _sub_field(6, "", "fraction"),
    f"ashtray/{_WO}/dim_6/mean_||f||_2": _sub_field(6, "mean", "value"),
    f"ashtray/{_WO}/dim_6/variance": _sub_field(6, "variance", "value"),
    f"ashtray/{_WO}/dim_6/best_as_printed": _sub_field(6, "", "best_printed"),
    f"ashtray/{_WO}/dim_6/note": _sub_field(6, "", "best_printed"),
    "ashtray/results/V_cost/mu_sweep/fmin_N": _const("5.0 N", MATCHES, "the same input value"),
    "ashtray/results/V_cost/mu_sweep/fmax_N": _const("30.0 N", MATCHES, "the same input value"),
    "ashtray/results/V_cost/mu_sweep/mu": _const(
        "[1.0, 0.8, 0.6, 0.4]", MATCHES, "the same input values"
    ),
    "ashtray/results/V_cost/mu_sweep/result": _ashtray_mu_result,
    "ashtray/results/V_cost/fmin_fmax_sweep": _v_sensitivity("ashtray", mu_too=False),
}


def load_claims(path: Path | str) -> dict:
    try:
        return json.loads(Path(path).read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"claims file: {path} not found; give --claims PATH") from None


def claims_table(claims: dict, ctx: ReportContext) -> list[dict]:
    """One row per claim: ``path, layout, paper, ours, verdict, reason``."""
    paths = claim_paths(claims)
    missing = [p for p, _ in paths if p not in EVALUATORS]
    if missing:
        raise InputError(
            f"claims: no evaluator for {len(missing)} claim(s): {', '.join(missing[:5])}; "
            "add them to synergrasp.paper.report.claims.EVALUATORS"
        )
    rows = []
    for path, paper in paths:
        ours, verdict, reason = EVALUATORS[path](ctx, paper)
        rows.append({
            "path": path, "layout": path.split("/")[0],
            "paper": paper if isinstance(paper, str) else json.dumps(paper),
            "ours": ours, "verdict": verdict, "reason": reason,
        })  # fmt: skip
    return rows
