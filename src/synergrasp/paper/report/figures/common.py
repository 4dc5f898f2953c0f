"""What every figure shares: labels, the figure spec, axes helpers and the cost-against-s plots."""

from __future__ import annotations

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
                ax.plot(
                    c.index,
                    c.values,
                    marker="o",
                    ms=3,
                    color="k" if v == "nominal" else None,
                    label=_variant_label(v),
                )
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
        ax.plot(c.index, c.values, marker="o", ms=3, color="k" if v == "nominal" else None, label=v)
        parts.append(f"{v}: from s = {_first_defined(c)}")
    ax.set_ylabel(COST_LABEL["f2"])
    _s_axis(ax)
    ax.legend(fontsize=7, ncol=2)
    return "first force-closure s per centre: " + "; ".join(parts) + "."


def _barrier_tab(ctx, group: str) -> pd.DataFrame:
    tab = ctx.tables[f"{ctx.layout}_barrier"]
    return tab[tab["group"] == group]
