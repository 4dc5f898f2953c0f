"""Figures beyond the paper: reverse order, ||tau||_2, single synergies, subsets, eps."""

from __future__ import annotations

import math

from .common import (
    COST_LABEL,
    KSS_VARIANTS,
    KSTRU_VARIANTS,
    _describe_curve,
    _finish,
    _first_defined,
    _variant_label,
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
            ax.plot(
                c.index,
                c.values,
                marker="o",
                ms=3,
                label=_variant_label(v),
                color="k" if v == "nominal" else None,
            )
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
    from ...studies import subset_summary

    axes = fig.subplots(1, 2)
    notes = []
    for ax, key, title in (
        (axes[0], "subsets_paper", "subsets of S5..S15"),
        (axes[1], "subsets_all", "subsets of S1..S15"),
    ):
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
