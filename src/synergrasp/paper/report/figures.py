"""The paper's Figures 4-19, redrawn from our study tables (matplotlib, Agg backend).

Each :class:`FigureSpec` names the paper figure, says what the paper found (from its text) and
draws our version; its ``draw`` returns one sentence on what *we* found, computed from the data.
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

COST_LABEL = {
    "f2": "||f||_2 (N)",
    "finf": "||f||_inf (N)",
    "tau2": "||tau||_2 (N·m)",
    "eta2": "||eta||_2 (N·m)",
}
KSS_VARIANTS = ("nominal", "k_ss = 25 N·mm/rad", "k_ss = 50 N·mm/rad")
KSTRU_VARIANTS = ("nominal", "k_stru = 5 N/mm", "k_stru = 10 N/mm")
LEGEND_NOMINAL = "nominal (k_stru = 1 N/mm, k_ss = 100 N·mm/rad)"


@dataclass(frozen=True)
class FigureSpec:
    """One figure: file ``key``, the paper's number and caption, what the paper found, and
    ``draw(ctx, fig) -> str`` (what we found)."""

    key: str
    number: str
    layout: str
    caption: str
    paper: str
    draw: Callable


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _s_axis(ax, n=15):
    ax.set_xlabel("number of synergies s (S1..Ss engaged)")
    ax.set_xticks(range(1, n + 1))
    ax.grid(True, alpha=0.3)


def _first_defined(series: pd.Series):
    d = series.dropna()
    return None if d.empty else int(d.index[0])


def _finish(ax, ylabel: str, title: str | None = None, legend: int = 7) -> None:
    """Label a "value against s" panel: y label, title, s axis, legend."""
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    _s_axis(ax)
    ax.legend(fontsize=legend)


def _plateau_line(ax, e_reach):
    if e_reach is not None:
        ax.axvline(e_reach, color="grey", ls=":", lw=1)
        ax.text(e_reach, ax.get_ylim()[1], " e_s = e", va="top", fontsize=7, color="grey")


def _variant_label(v: str) -> str:
    return LEGEND_NOMINAL if v == "nominal" else v


def _describe_curve(c: pd.Series, unit: str) -> str:
    first = _first_defined(c)
    if first is None:
        return "never force-closure"
    last = c.dropna().iloc[-1]
    return (
        f"defined from s = {first} ({c[first]:.3g} {unit}), {last:.3g} {unit} with all 15"
        if first > 1
        else f"force-closure from s = 1 ({c[1]:.3g} {unit}), {last:.3g} {unit} with all 15"
    )


def _cost_vs_s(cost: str, groups=("kss", "kstru")):
    unit = "N·m" if cost in ("tau2", "eta2") else "N"

    def draw(ctx, fig):
        layout = ctx.layout
        tab = ctx.tables[f"{layout}_order"]
        e = ctx.structure[layout]["e"]
        reach = ctx.e_reach(layout)
        axes = fig.subplots(1, len(groups))
        axes = np.atleast_1d(axes)
        for ax, grp, tag in zip(axes, groups, "ab", strict=False):
            variants = KSS_VARIANTS if grp == "kss" else KSTRU_VARIANTS
            for v in variants:
                c = ctx.curve(layout, cost, v)
                ax.plot(c.index, c.values, marker="o", ms=3,
                        color="k" if v == "nominal" else None, label=_variant_label(v))  # fmt: skip
            if cost == "finf":
                ax.axhline(ctx.grasps[layout].f_min, color="r", ls="--", lw=0.8, label="f_min")
            ax.set_ylabel(COST_LABEL[cost])
            ax.set_title(f"({tag}) {'k_ss' if grp == 'kss' else 'k_stru'} varied", fontsize=9)
            _s_axis(ax)
            _plateau_line(ax, reach)
            ax.legend(fontsize=7)
        c = ctx.curve(layout, cost)
        return (
            f"nominal curve {_describe_curve(c, unit)}; e_s reaches e = {e} at s = {reach}. "
            + _undefined_variants(ctx, layout, tab, cost)
        )

    return draw


def _undefined_variants(ctx, layout, tab, cost) -> str:
    parts = []
    for v in tab["variant"].unique():
        c = ctx.curve(layout, cost, v)
        first = _first_defined(c)
        if first != 1:
            parts.append(f"{v}: from s = {first}" if first else f"{v}: never")
    return ("Not force-closure at s = 1 — " + "; ".join(parts) + ".") if parts else ""


def _centre_f2(ctx, fig):
    layout = ctx.layout
    tab = ctx.tables[f"{layout}_centre"]
    ax = fig.subplots()
    parts = []
    for v in tab["variant"].unique():
        c = ctx.curve(layout, "f2", v, table="centre")
        ax.plot(c.index, c.values, marker="o", ms=3, color="k" if v == "nominal" else None,
                label=v)  # fmt: skip
        parts.append(f"{v}: from s = {_first_defined(c)}")
    ax.set_ylabel(COST_LABEL["f2"])
    _s_axis(ax)
    ax.legend(fontsize=7, ncol=2)
    return "first force-closure s per centre: " + "; ".join(parts) + "."


def _barrier_tab(ctx, group: str) -> pd.DataFrame:
    tab = ctx.tables[f"{ctx.layout}_barrier"]
    return tab[tab["group"] == group]


def _fig09(ctx, fig):
    d = _barrier_tab(ctx, "nominal").set_index("s").sort_index()
    a, b = fig.subplots(1, 2)
    for col, lab in (("V", "V"), ("V_f", "V_mu (friction)"), ("V_m", "V_min"), ("V_M", "V_max")):
        a.semilogy(d.index, d[col], marker="o", ms=3, label=lab)
    a.set_ylabel("V (1/N²; the paper: dimensionless)")
    a.set_title("(a) V and its parts", fontsize=9)
    _s_axis(a)
    a.legend(fontsize=7)
    k = ctx.k
    names = [c.finger for c in ctx.grasps[ctx.layout].resolved_contacts]
    for i in range(1, k + 1):
        b.plot(d.index, d[f"theta_{i}"], marker="o", ms=3, label=f"theta_{i} ({names[i - 1]})")
    b.plot(d.index, d["Theta"], "k-", marker="s", ms=3, label="Theta = sum theta_i")
    b.set_ylabel("angle from the normal (rad)")
    b.set_title("(b) contact angles", fontsize=9)
    _s_axis(b)
    b.legend(fontsize=7)
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "V is not defined for any s (no strictly feasible force)."
    dom = ok[["V_f", "V_m", "V_M"]].iloc[-1].idxmax()
    th = ok[[f"theta_{i}" for i in range(1, k + 1)]]
    most = int(np.argmax(th.iloc[0].to_numpy() - th.iloc[-1].to_numpy())) + 1
    return (
        f"V defined from s = {int(ok.index[0])} ({ok['V'].iloc[0]:.3g}) to {ok['V'].iloc[-1]:.3g} "
        f"at s = 15; the largest part at s = 15 is {dom}; the angle that decreases most is "
        f"theta_{most} ({names[most - 1]}); Theta from {ok['Theta'].iloc[0]:.3g} to "
        f"{ok['Theta'].iloc[-1]:.3g} rad."
    )


def _fig10(ctx, fig):
    tab = ctx.tables[f"{ctx.layout}_forces"]
    svals = sorted(tab["s"].unique())
    axes = np.atleast_1d(fig.subplots(1, len(svals)))
    out = []
    p_E = ctx.grasps[ctx.layout].p_PE
    for ax, s, tag in zip(axes, svals, "abcd", strict=False):
        d = tab[tab["s"] == s]
        ax.plot(d["p_x"] * 1e3, d["p_y"] * 1e3, "r*", ms=10, label="contact points")
        L = 8.0
        ax.quiver(d["p_x"] * 1e3, d["p_y"] * 1e3, d["n_x"] * L, d["n_y"] * L, color="b",
                  angles="xy", scale_units="xy", scale=1, width=0.006, label="normals")  # fmt: skip
        if d["f_x"].notna().all():
            fmax = float(np.sqrt(d["f_x"] ** 2 + d["f_y"] ** 2).max()) or 1.0
            sc = 15.0 / fmax
            ax.quiver(d["p_x"] * 1e3, d["p_y"] * 1e3, d["f_x"] * sc, d["f_y"] * sc, color="k",
                      angles="xy", scale_units="xy", scale=1, width=0.004,
                      label=f"forces (15 mm = {fmax:.3g} N)")  # fmt: skip
            out.append(f"s = {s}: forces shown")
        else:
            ax.text(0.5, 0.02, "no strictly feasible force:\nV not defined", ha="center",
                    transform=ax.transAxes, fontsize=8)  # fmt: skip
            out.append(f"s = {s}: no strictly feasible force")
        for _, r in d.iterrows():
            ax.annotate(f" {int(r['contact'])}-{r['finger']}", (r["p_x"] * 1e3, r["p_y"] * 1e3),
                        fontsize=7)  # fmt: skip
        ax.plot(p_E[0] * 1e3, p_E[1] * 1e3, "g+", ms=10, label="CG")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x_P (mm)")
        ax.set_ylabel("y_P (mm)")
        ax.set_title(f"({tag}) S1..S{s} engaged", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, loc="upper left")
    return "; ".join(out) + "."


def _fig11(ctx, fig):
    d = _barrier_tab(ctx, "nominal").set_index("s").sort_index()
    k = ctx.k
    a, b = fig.subplots(1, 2)
    for kind, lab in (
        ("f", "sum psi_f (friction)"),
        ("m", "sum psi_m (min)"),
        ("M", "sum psi_M (max)"),
    ):
        a.plot(d.index, d[[f"psi_{kind}_{i}" for i in range(1, k + 1)]].sum(axis=1, min_count=k),
               marker="o", ms=3, label=lab)  # fmt: skip
    a.axhline(0.0, color="k", lw=0.8)
    a.set_ylabel("psi (N)")
    a.set_title("(a) sum of psi per constraint type", fontsize=9)
    _s_axis(a)
    a.legend(fontsize=7)
    names = [c.finger for c in ctx.grasps[ctx.layout].resolved_contacts]
    for i in range(1, k + 1):
        b.plot(d.index, d[f"psi_f_{i}"], marker="o", ms=3, label=f"psi_{i},f ({names[i - 1]})")
    b.axhline(0.0, color="k", lw=0.8)
    b.set_ylabel("psi_i,f (N)")
    b.set_title("(b) friction psi per contact", fontsize=9)
    _s_axis(b)
    b.legend(fontsize=7)
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "no strictly feasible force for any s."
    sums = {kind: ok[[f"psi_{kind}_{i}" for i in range(1, k + 1)]].sum(axis=1).iloc[-1]
            for kind in "fmM"}  # fmt: skip
    closest = max(sums, key=lambda kind: sums[kind])
    return (
        f"at s = 15 the constraint type nearest to zero is psi_{closest} (sums: "
        + ", ".join(f"{kk} {v:.3g} N" for kk, v in sums.items())
        + ")."
    )


def _v_groups(groups):
    def draw(ctx, fig):
        axes = np.atleast_1d(fig.subplots(1, len(groups)))
        notes = []
        for ax, grp, tag in zip(axes, groups, "abc", strict=False):
            d = _barrier_tab(ctx, grp)
            for label, g in d.groupby("label", sort=False):
                g = g.set_index("s").sort_index()
                ax.semilogy(g.index, g["V"], marker="o", ms=3, label=label)
                first = _first_defined(g["V"])
                notes.append(f"{label}: {'from s = ' + str(first) if first else 'never defined'}")
            _finish(
                ax,
                "V at its minimum",
                f"({tag}) {grp} varied" if grp != "centre" else "centre moved",
                6,
            )
        return "V defined — " + "; ".join(notes) + "."

    return draw


def _fig04(ctx, fig):
    from ...model.kinematics import limb_segment

    grasp = ctx.grasps[ctx.layout]
    ax = fig.add_subplot(projection="3d")
    frames = grasp.hand.finger_frames(grasp.posture)
    for f in grasp.hand.fingers:
        pts = [limb_segment(f, frames[f.name], 1)[0]]
        pts += [limb_segment(f, frames[f.name], l)[1] for l in range(1, f.n_joints + 1)]
        P = np.array(pts) * 1e3
        ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", ms=2, label=f.name)
    for c in grasp.resolved_contacts:
        p = c.p_PC * 1e3
        ax.scatter(*p, color="r", marker="*", s=60)
        ax.quiver(*p, *(c.normal * 8), color="b")
    E = grasp.p_PE * 1e3
    ax.scatter(*E, color="g", marker="+", s=80)
    ax.set_xlabel("x_P (mm)")
    ax.set_ylabel("y_P (mm)")
    ax.set_zlabel("z_P (mm)")
    ax.legend(fontsize=7)
    ax.view_init(elev=20, azim=-120)
    return (
        f"reconstructed layout: centre {np.round(E, 1).tolist()} mm, contacts on "
        + ", ".join(f"{c.finger} {c.link}" for c in grasp.resolved_contacts)
        + "."
    )


def _extra_reverse(ctx, fig):
    axes = fig.subplots(1, 2)
    notes = []
    for ax, layout in zip(axes, ("cherry", "ashtray"), strict=True):
        for order in ("forward", "reverse"):
            c = ctx.curve(layout, "f2", "nominal", order)
            ax.plot(
                c.index,
                c.values,
                marker="o",
                ms=3,
                label=f"{order} ({'S1..Ss' if order == 'forward' else 'S15..S(16-s)'})",
            )
            notes.append(f"{layout} {order}: from s = {_first_defined(c)}")
        _finish(ax, COST_LABEL["f2"], layout, 7)
    return "first force-closure s — " + "; ".join(notes) + "."


def _extra_tau(ctx, fig):
    axes = fig.subplots(1, 2)
    notes = []
    for ax, layout in zip(axes, ("cherry", "ashtray"), strict=True):
        for v in (*KSS_VARIANTS, *KSTRU_VARIANTS[1:]):
            c = ctx.curve(layout, "tau2", v)
            ax.plot(c.index, c.values, marker="o", ms=3, label=_variant_label(v),
                    color="k" if v == "nominal" else None)  # fmt: skip
        notes.append(f"{layout}: {_describe_curve(ctx.curve(layout, 'tau2'), 'N·m')}")
        _finish(ax, COST_LABEL["tau2"], layout, 6)
    return "; ".join(notes) + "."


def _extra_single(ctx, fig):
    axes = fig.subplots(1, 2)
    notes = []
    for ax, layout in zip(axes, ("cherry", "ashtray"), strict=True):
        d = ctx.tables[f"{layout}_single"]
        d = d[d["cost"] == "f2"].set_index("synergy").sort_index()
        m = d["margin"].fillna(0.0)
        colors = ["tab:green" if s == "force_closure" else "tab:grey" for s in d["closure"]]
        ax.bar(d.index, m, color=colors)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(range(1, 16))
        ax.set_xlabel("synergy engaged alone")
        ax.set_ylabel("closure margin t* (fraction of sum f_n)")
        ax.set_title(f"{layout} (green: force-closure)", fontsize=9)
        fc = [f"S{i}" for i in d.index[d["closure"] == "force_closure"]]
        notes.append(f"{layout}: {', '.join(fc) or 'none'}")
    return "single synergies giving force closure — " + "; ".join(notes) + "."


def _extra_subsets(ctx, fig):
    from ..studies import subset_summary

    axes = fig.subplots(1, 2)
    notes = []
    for ax, key, title in ((axes[0], "subsets_paper", "subsets of S5..S15"),
                           (axes[1], "subsets_all", "subsets of S1..S15")):  # fmt: skip
        for layout in ("cherry", "ashtray"):
            sm = subset_summary(ctx.tables[f"{layout}_{key}"])
            ax.plot(sm["size"], 100 * sm["fraction"], marker="o", ms=3, label=layout)
            notes.append(
                f"{layout} {title}: "
                + ", ".join(
                    f"{int(r['n_force_closure'])}/{int(r['n_subsets'])}" for _, r in sm.iterrows()
                )
            )
        ax.set_xlabel("subset size")
        ax.set_ylabel("force-closure subsets (%)")
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return "force-closure counts by size — " + "; ".join(notes) + "."


def _extra_eps(ctx, fig):
    axes = fig.subplots(1, 2)
    notes = []
    for ax, layout in zip(axes, ("cherry", "ashtray"), strict=True):
        tab = ctx.tables[f"{layout}_barrier"]
        d = tab[tab["group"] == "eps"]
        for label, g in d.groupby("label", sort=False):
            g = g.set_index("s").sort_index()
            ax.semilogy(g.index, g["V"], marker="o", ms=3, label=label)
        Vs = d.pivot(index="s", columns="eps", values="V").dropna()
        spread = float((Vs.max(axis=1) / Vs.min(axis=1) - 1).max()) if not Vs.empty else math.nan
        notes.append(f"{layout}: largest relative spread of V over eps {spread:.2e}")
        _finish(ax, "V at its minimum", layout, 6)
    return "; ".join(notes) + "."


def _ctx_for(ctx, layout):
    return ctx.with_layout(layout)


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig04_cherry", "4a", "cherry", "Hand posture, CG and contacts (cherry)",
               "posture, CG and contact points shown only in the figure (values not published)", _fig04),
    FigureSpec("fig04_ashtray", "4b", "ashtray", "Hand posture, CG and contacts (ashtray)",
               "posture, CG and contact points shown only in the figure (values not published)", _fig04),
    FigureSpec("fig05", "5", "cherry", "The cherry. Norm of the optimal contact force f w.r.t. the cost ||f||_2, with increasing number of synergies",
               "force-closure with S1 alone, ||f||_2 = 0.284 N; decreases with s and plateaus once e_s = e = 3; trends robust to k_ss (a) and k_stru (b)", _cost_vs_s("f2")),
    FigureSpec("fig06", "6", "cherry", "The cherry. ||f||_2 with increasing number of synergies — sensitivity to CG displacement (+-5 mm in x, y, z)",
               "curve trends consistent under +-5 mm centre displacements", _centre_f2),
    FigureSpec("fig07", "7", "cherry", "The cherry. Infinity norm of the optimal contact force w.r.t. the cost ||f||_inf",
               "force-closure with S1 alone; plateau once e_s = e, with ||f||_inf = 0.1 N = f_min for s >= 3", _cost_vs_s("finf")),
    FigureSpec("fig08", "8", "cherry", "The cherry. Norm of the optimal synergistic force eta = S^T tau w.r.t. the cost ||eta||_2",
               "adding more synergies than needed (beyond e_s = e) increases ||eta||_2", _cost_vs_s("eta2")),
    FigureSpec("fig09", "9", "cherry", "The cherry. Results of V(y) minimisation against the engaged synergies (mu = 0.5, f_min = 1 N, f_max = 30 N)",
               "V decreases for s = 1..3, then constant; the friction part V_mu dominates; theta_2 (index) decreases most; Theta follows V", _fig09),
    FigureSpec("fig10", "10", "cherry", "The cherry. Contact points (red stars), normals (blue arrows) and V-optimal contact forces (black arrows), xy projection, S1 and S1..S3",
               "with S1..S3 the index force turns towards its normal compared with S1 alone", _fig10),
    FigureSpec("fig11", "11", "cherry", "The cherry. psi values against the number of engaged synergies",
               "friction constraints are the most critical (sum of psi_f nearest to zero); psi_2,f (index) decreases for s = 1..3", _fig11),
    FigureSpec("fig12", "12", "cherry", "The cherry. V sensitivity to mu (a), f_min (b) and f_max (c) for different numbers of synergies",
               "lower mu, higher f_min, lower f_max raise V; V decreases for s = 1..3 then stays constant; eps 1e-3..1e-7 N gives substantially the same results", _v_groups(("mu", "f_min", "f_max"))),
    FigureSpec("fig13", "13", "cherry", "The cherry. V sensitivity to CG displacement",
               "V trends consistent under small centre displacements", _v_groups(("centre",))),
    FigureSpec("fig14", "14", "ashtray", "The ashtray. Norm of the optimal contact force w.r.t. ||f||_2, with increasing number of synergies",
               "force-closure with S1 at nominal stiffness (not for k_ss 25, 50 or k_stru 5, 10: adding S2, S3 fixes it); monotone decrease until s = e; rapid for s <= 2, lighter to s = 4, then ~flat", _cost_vs_s("f2")),
    FigureSpec("fig15", "15", "ashtray", "The ashtray. ||f||_2 — sensitivity to CG displacement",
               "trends robust; with +z displacement not force-closure for s < 3", _centre_f2),
    FigureSpec("fig16", "16", "ashtray", "The ashtray. Infinity norm of the optimal contact force w.r.t. ||f||_inf",
               "trends similar to Fig. 14", _cost_vs_s("finf")),
    FigureSpec("fig17", "17", "ashtray", "The ashtray. Norm of the optimal synergistic force w.r.t. ||eta||_2",
               "trends shown only in the figure", _cost_vs_s("eta2")),
    FigureSpec("fig18", "18", "ashtray", "The ashtray. V sensitivity to mu (f_min = 5 N, f_max = 30 N) (a), f_min (b) and f_max (c)",
               "mu = 1.0, 0.8 feasible for all s; mu = 0.6 needs s >= 4; mu = 0.4 needs s >= 5; relaxing f_min/f_max lowers V (printed with mu = 0.1, taken as 1.0)", _v_groups(("mu", "f_min", "f_max"))),
    FigureSpec("fig19", "19", "ashtray", "The ashtray. V sensitivity to CG displacement (the paper's caption says 'cherry')",
               "V trends robust to small centre displacements", _v_groups(("centre",))),
    FigureSpec("extra_reverse_order", "extra", "both", "Synergies engaged in reverse order S15..S1 against S1..S15 (||f||_2, nominal stiffness)",
               "engaged backwards the trend is completely different (no figure in the paper)", _extra_reverse),
    FigureSpec("extra_tau2", "extra", "both", "||tau||_2 with increasing number of synergies (omitted in the paper)",
               "trends similar to Fig. 5 (text only)", _extra_tau),
    FigureSpec("extra_single_synergy", "extra", "both", "One synergy at a time: closure margin of each synergy alone",
               "cherry: only S1, S3, S4; ashtray: only S1", _extra_single),
    FigureSpec("extra_subsets", "extra", "both", "Fraction of force-closure subsets by size: S5..S15 (paper's study) and all of S1..S15 (beyond the paper)",
               "ashtray without S1..S4: none of size 1-3, 1/330 of size 4, 11/462 of size 5, 55/462 of size 6", _extra_subsets),
    FigureSpec("extra_eps", "extra", "both", "V against s for eps = 1e-3 .. 1e-7 N (mu = 0.5, f_min = 1 N, f_max = 30 N)",
               "results substantially the same for eps from 1e-3 to 1e-7 N", _extra_eps),
)  # fmt: skip


def render(spec: FigureSpec, ctx) -> tuple[bytes, str]:
    """Draw ``spec``; returns the PNG bytes and what we found (one sentence)."""
    plt = _plt()
    wide = spec.key in ("fig12", "fig18")
    fig = plt.figure(figsize=(13, 4.2) if wide else (10, 4.2))
    sub = ctx if spec.layout == "both" else _ctx_for(ctx, spec.layout)
    try:
        ours = spec.draw(sub, fig)
        title = f"Fig. {spec.number}" if spec.number != "extra" else "Extra"
        fig.suptitle(
            textwrap.fill(f"{title} (ours, reconstruction): {spec.caption}", 120), fontsize=9
        )
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
    finally:
        plt.close(fig)
    return buf.getvalue(), ours
