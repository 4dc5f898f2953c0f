"""Rules of the paper's results on the cherry and the ashtray (the combinatorial study is in
:mod:`.subsets`). Each reads what the paper says from the claim's text (:mod:`.read`)."""

from __future__ import annotations

import math
import re

from ..context import FC
from . import read
from .curves import defined, monotone, non_increasing, trend
from .results_barrier import v_sensitivity, v_trend
from .verdicts import DIFFERS, NOT_COMPARABLE, RECON, RTOL, SELECTED, fmt, verdict


def enumeration_note(ctx, layout) -> str:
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


def _used(ctx, layout, what: str) -> str:
    return (
        f"{what} was used to select the reconstruction (not evidence); the rest is a test: "
        if ctx.calibrated(layout)
        else ""
    )


def _s1_mismatch(ctx, layout, fc: bool, st, note: str = ""):
    """The verdict when the paper and we disagree on S1-alone closure (None if we agree)."""
    if (st == FC) == fc:
        return None
    return DIFFERS, f"S1 alone is {'' if st == FC else 'not '}force-closure for us; {RECON}{note}"


def _cherry_s1_f2(ctx, claim):
    fc, paper = read.closure(claim.path, claim.value), read.number(claim.path, claim.value, "N")
    st = ctx.closure("cherry").get(1)
    v = ctx.curve("cherry", "f2").get(1, math.nan)
    ours = f"S1 alone: {st}, ||f||_2 = {fmt(v, 'N')}"
    if bad := _s1_mismatch(ctx, "cherry", fc, st):
        return ours, *bad
    pre = (
        "S1-alone closure was used to select the reconstruction (not evidence); the value is "
        "a test: "
        if ctx.calibrated("cherry")
        else ""
    )
    return ours, *verdict(
        read.is_close(v, paper, RTOL),
        pre + f"||f||_2 within 5% of {paper:g} N",
        pre + f"||f||_2 differs from {paper:g} N by more than 5%; {RECON}",
    )


def _trend_ev(layout, cost):
    def ev(ctx, claim):
        sign = read.direction(claim.path, claim.value)
        s0 = int(re.findall(r"=\s*(\d+)", str(claim.value))[-1])
        ok, text = trend(ctx, layout, cost, sign, s0)
        return text, *verdict(
            ok,
            f"{'decreasing' if sign < 0 else 'increasing'}, then a plateau from s = {s0}",
            f"trend differs; {RECON}",
        )

    return ev


def _single(layout):
    def ev(ctx, claim):
        paper = sorted(read.synergies(claim.path, claim.value))
        ours = ctx.single_fc(layout)
        pre = _used(ctx, layout, "S1's membership")
        return ", ".join(f"S{i}" for i in ours) or "none", *verdict(
            ours == paper, pre + "the same set", pre + f"a different set; {RECON}"
        )

    return ev


def _s1_fc(layout, cost):
    def ev(ctx, claim):
        fc = read.closure(claim.path, claim.value)
        st = ctx.closure(layout).get(1)
        ours = f"S1 alone: {st} ({cost} = {fmt(ctx.curve(layout, cost).get(1, math.nan), 'N')})"
        if bad := _s1_mismatch(ctx, layout, fc, st, enumeration_note(ctx, layout)):
            return ours, *bad
        if ctx.calibrated(layout):
            return ours, NOT_COMPARABLE, SELECTED
        return ours, *verdict(True, "the same closure with S1 alone", "")

    return ev


def _finf_plateau(ctx, claim):
    s0 = int(read.after(claim.path, claim.path.rsplit("/", 1)[1], "s>="))
    paper = read.number(claim.path, claim.value, "N")
    c = ctx.curve("cherry", "finf")
    f_min = ctx.grasps["cherry"].f_min
    at = [int(s) for s, v in c.dropna().items() if abs(v - f_min) <= 1e-6 * f_min]
    ok = all(read.is_close(v, paper, RTOL) for s, v in c.items() if s >= s0)
    ours = f"||f||_inf = f_min = {f_min} N at s = {at[0]}..{at[-1]}" if at else "never at f_min"
    return ours, *verdict(
        ok,
        f"within 5% of {paper:g} N for every s >= {s0}",
        f"not {paper:g} N for every s >= {s0}; {RECON}",
    )


def _eta(ctx, claim):
    sign = read.direction(claim.path, claim.value)
    c = ctx.curve("cherry", "eta2")
    reach = ctx.e_reach("cherry")
    d = c[c.index >= reach].dropna()
    moved = bool(len(d) > 1 and sign * (d.iloc[-1] - d.iloc[0]) > 1e-3 * abs(d.iloc[0]))
    ok = moved and monotone(d, sign)
    ours = f"||eta||_2 from {fmt(d.iloc[0], 'N·m')} at s = {reach} to {fmt(d.iloc[-1], 'N·m')} at s = 15"
    word = "increases" if sign > 0 else "decreases"
    return ours, *verdict(ok, f"{word} beyond s = e_s = e", f"does not {word[:-1]} beyond e")


def _tau(ctx, claim):
    alike = read.word(
        claim.path,
        claim.value,
        {"similar": True, "same": True, "unlike": False, "different": False},
    )
    ok, text = trend(ctx, "cherry", "tau2")
    ok2, _ = trend(ctx, "cherry", "f2")
    return text, *verdict(
        (ok == ok2 and ok) == alike,
        "the same shape as ||f||_2 (decrease, plateau at e)"
        if alike
        else "a different shape from ||f||_2",
        "the shape relation differs",
    )


def _cg_trend(ctx, claim):
    from ...studies import CENTRE_OFFSET

    text = str(claim.value)
    d = read.after(claim.path, text, "+-")
    axes = (
        read.search(claim.path, r"along\s+([xyz](?:\s*,\s*[xyz])*)", text)
        .group(1)
        .replace(" ", "")
        .split(",")
    )
    unchanged = read.word(claim.path, text, {"unchanged": True, "changed": False})
    labels = [f"{a}{s}{d:g} mm" for a in axes for s in "+-"]
    have = set(ctx.tables["cherry_centre"]["variant"].unique())
    if not math.isclose(d * 1e-3, CENTRE_OFFSET) or not set(labels) <= have:
        return (
            f"we move the centre by {CENTRE_OFFSET * 1e3:g} mm",
            NOT_COMPARABLE,
            f"we do not study {d:g} mm moves",
        )
    bad = [
        v
        for v in labels
        if defined(c := ctx.curve("cherry", "f2", v, table="centre")).empty or not non_increasing(c)
    ]
    for lab, g in ctx.barrier("cherry", "centre").groupby("label"):
        if lab in labels and not non_increasing(g.set_index("s").sort_index()["V"]):
            bad.append(f"V {lab}")
    ours = (
        "||f||_2 and V non-increasing in s for every displacement"
        if not bad
        else "trend breaks for: " + ", ".join(bad)
    )
    return ours, *verdict(
        (not bad) == unchanged,
        "the same (un)changed trend under every move",
        "the trend changes for some displacements" if unchanged else "the trend does not change",
    )


def _stiff_trend(ctx, claim):
    named = [
        n
        for n, k in (("kss", "k_ss"), ("kstru", "k_stru"))
        if re.search(rf"\b{n}\b", str(claim.value))
    ]
    variants = ctx.tables["cherry_order"]["variant"].unique()
    studied = {
        n: [v for v in variants if v.startswith({"kss": "k_ss", "kstru": "k_stru"}[n])]
        for n in named
    }
    if not named or not all(studied.values()):
        return (
            "k_ss, k_stru variants",
            NOT_COMPARABLE,
            f"we do not vary {', '.join(n for n in named if not studied[n]) or 'that'}",
        )
    bad = [
        f"{cost} {v}"
        for v in ["nominal", *[v for vs in studied.values() for v in vs]]
        for cost in ("f2", "finf")
        if defined(c := ctx.curve("cherry", cost, v)).empty or not non_increasing(c)
    ]
    ours = (
        ", ".join([v for vs in studied.values() for v in vs])
        + ": "
        + (
            "||f||_2, ||f||_inf non-increasing for all"
            if not bad
            else "trend breaks: " + ", ".join(bad)
        )
    )
    return ours, *verdict(
        not bad, "trends robust to the stiffness variants", "some variant differs"
    )


def _eps(ctx, claim):
    tried = read.numbers(claim.path, str(claim.value).split(",")[0])
    lo, hi = max(tried), min(tried)
    same_p = read.word(
        claim.path, claim.value, {"substantially the same": True, "the same": True, "differ": False}
    )
    worst, values = 0.0, set()
    for layout in ("cherry", "ashtray"):
        piv = ctx.barrier(layout, "eps").pivot_table(index="s", columns="eps", values="V").dropna()
        values |= {float(v) for v in piv.columns}
        if not piv.empty:
            worst = max(worst, float((piv.max(axis=1) / piv.min(axis=1) - 1).max()))
    ours = f"largest relative spread of V(y*) over eps = {', '.join(f'{v:g}' for v in sorted(values))} N, both layouts: {worst:.2e}"
    if not any(math.isclose(lo, v) for v in values) or not any(math.isclose(hi, v) for v in values):
        return ours, NOT_COMPARABLE, f"we do not try eps = {lo:g} ... {hi:g} N"
    return ours, *verdict(
        (worst <= 0.01) == same_p,
        "substantially the same (spread <= 1%)" if same_p else "V changes with eps",
        "V changes with eps" if same_p else "V does not change",
    )


def _ashtray_f2(ctx, claim):
    text = str(claim.value)
    sign = read.direction(claim.path, text)
    cuts = [int(v) for v in re.findall(r"(\d+)\s*<=?\s*s\s*<=\s*(\d+)", text)[0]]
    cuts += [int(re.findall(r"(\d+)\s*<\s*s\s*<=\s*(\d+)", text)[0][1])]
    ok, txt = trend(ctx, "ashtray", "f2", sign)
    c = ctx.curve("ashtray", "f2")
    a, b, e = cuts
    if math.isnan(c.get(a, math.nan)):
        return txt, DIFFERS, f"not force-closure at s = {a}; {RECON}"
    drops = (c[a] - c[b], c[b] - c[e], c[e] - defined(c).iloc[-1])
    ok &= drops[0] > drops[1] > drops[2]
    txt += (
        f"; drops {drops[0]:.3g}, {drops[1]:.3g}, {drops[2]:.3g} N over s {a}-{b}, {b}-{e}, {e}-15"
    )
    return txt, *verdict(
        ok, "monotone to e, rapid then lighter then flat", f"trend differs; {RECON}"
    )


def _ashtray_variants(ctx, claim):
    text = str(claim.value)
    kss = read.numbers(claim.path, read.search(claim.path, r"kss\s*=\s*([\d.,\s]+)", text).group(1))
    kstru = read.numbers(
        claim.path, read.search(claim.path, r"kstru\s*=\s*([\d.,\s]+)", text).group(1)
    )
    fix = max(read.synergies(claim.path, text.split(";")[-1]))
    vs = [f"k_ss = {v:g} N·mm/rad" for v in kss] + [f"k_stru = {v:g} N/mm" for v in kstru]
    have = set(ctx.tables["ashtray_order"]["variant"].unique())
    firsts = {v: ctx.first_fc("ashtray", v) if v in have else None for v in vs}
    nominal = ctx.first_fc("ashtray")
    ours = f"first force-closure s: nominal {nominal}; " + "; ".join(
        f"{v}: {s}" for v, s in firsts.items()
    )
    if not set(vs) <= have:
        return ours, NOT_COMPARABLE, "we do not study " + ", ".join(sorted(set(vs) - have))
    ok = nominal == 1 and all(s is not None and 1 < s <= fix for s in firsts.values())
    pre = _used(ctx, "ashtray", "nominal closure at s = 1")
    return ours, *verdict(
        ok,
        pre + f"nominal FC at s = 1, the variants from s = 2 to {fix}",
        pre + f"pattern differs; {RECON}",
    )


def _ashtray_cg(ctx, claim):
    from ...studies import CENTRE_OFFSET

    m = read.search(claim.path, r"([+-])\s*([xyz])", claim.value)
    s_p = int(read.after(claim.path, claim.value, "s <"))
    label = f"{m.group(2)}{m.group(1)}{CENTRE_OFFSET * 1e3:g} mm"
    s = ctx.first_fc("ashtray", label, table="centre")
    return f"{label}: first force-closure s = {s}", *verdict(
        s == s_p,
        f"not force-closure for s < {s_p}, force-closure at s = {s_p}",
        f"different; {RECON}",
    )


def _mu_result(ctx, claim):
    want = {}
    for part in str(claim.value).split(";"):
        mus = read.numbers(
            claim.path,
            read.search(claim.path, r"mu\s*=\s*([\d.,\s]+?)(?:\s+[a-z]|$)", part.strip()).group(1),
        )
        s = 1 if "all s" in part else int(read.after(claim.path, part, "s>="))
        want |= {m: s for m in mus}
    firsts = {}
    for mu, g in ctx.barrier("ashtray", "mu").groupby("mu"):
        ok = g[g["status"] == "optimal"]
        firsts[float(mu)] = int(ok["s"].min()) if len(ok) else None
    ours = "; ".join(
        f"mu = {m:g}: V defined from s = {s}" for m, s in sorted(firsts.items(), reverse=True)
    )
    return ours, *verdict(firsts == want, "the same least s per mu", f"different; {RECON}")


def _number(layout: str, key: str):
    def ev(ctx, claim):
        v, p = ctx.structure[layout][key], read.number(claim.path, claim.value)
        return str(v), *verdict(v == p, "the same structural number", f"ours {v} vs {p:g}")

    return ev


_C = "cherry/results"
_A = "ashtray/results"
RESULT_RULES = {
    **{f"{n}/{k}": _number(n, k) for n in ("cherry", "ashtray") for k in ("rank_G", "h", "e", "p")},
    f"{_C}/psi_f_2norm/s=1 (S1 only)": _cherry_s1_f2,
    f"{_C}/psi_f_2norm/trend": _trend_ev("cherry", "f2"),
    f"{_C}/single_synergy_force_closure": _single("cherry"),
    f"{_C}/psi_f_inf/s=1": _s1_fc("cherry", "finf"),
    f"{_C}/psi_f_inf/plateau_for_s>=3": _finf_plateau,
    f"{_C}/psi_eta": _eta,
    f"{_C}/psi_tau": _tau,
    f"{_C}/V_cost/trend": v_trend,
    f"{_C}/V_sensitivity": v_sensitivity("cherry"),
    f"{_C}/CG_sensitivity": _cg_trend,
    f"{_C}/stiffness_sensitivity": _stiff_trend,
    "common/V_barrier/eps_tested": _eps,
    f"{_A}/psi_f_2norm": _ashtray_f2,
    f"{_A}/single_synergy_force_closure": _single("ashtray"),
    f"{_A}/not_force_closure_at_s=1": _ashtray_variants,
    f"{_A}/CG_sensitivity": _ashtray_cg,
    f"{_A}/V_cost/mu_sweep/result": _mu_result,
    f"{_A}/V_cost/fmin_fmax_sweep": v_sensitivity("ashtray", ("fmin", "fmax")),
}
