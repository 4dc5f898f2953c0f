"""Rules of the ashtray's combinatorial study without S1..S4 (paper Section 5.2): every subset
of S5..S15 of each size. Counts and sets must be equal; costs match within :data:`RTOL`."""

from __future__ import annotations

import math
import re

from ..context import FC
from . import read
from .verdicts import NOT_COMPARABLE, RECON, RTOL, fmt, same, verdict

_WO = "ashtray/results/without_S1_to_S4 (combinatorial search over S5..S15, 11 synergies)"


def _summary(ctx):
    from ...studies import subset_summary

    if "_summary_ashtray" not in ctx.extra:
        ctx.extra["_summary_ashtray"] = subset_summary(
            ctx.tables["ashtray_subsets_paper"]
        ).set_index("size")
    return ctx.extra["_summary_ashtray"]


def _label(subset) -> str:
    return ",".join(f"S{i}" for i in subset)


def _size(claim) -> int:
    return int(read.search(claim.path, r"dim_(\d+)/", claim.path).group(1))


def _dim123(ctx, claim):
    sizes = [
        int(v) for v in read.search(claim.path, r"dim_([\d_]+)", claim.path).group(1).split("_")
    ]
    text = str(claim.value)
    paper = 0 if re.match(r"\s*no\b", text) else int(read.number(claim.path, text))
    sm = _summary(ctx)
    n = {k: int(sm.loc[k, "n_force_closure"]) for k in sizes}
    ours = (
        "force-closure subsets of size "
        + ", ".join(map(str, sizes))
        + ": "
        + ", ".join(map(str, n.values()))
    )
    return ours, *verdict(
        sum(n.values()) == paper,
        f"{paper or 'none'}, as in the paper",
        f"ours {sum(n.values())}; {RECON}",
    )


def _count(ctx, claim):
    v, p = (
        int(_summary(ctx).loc[_size(claim), "n_force_closure"]),
        int(read.number(claim.path, claim.value)),
    )
    return str(v), *verdict(v == p, "the same count", f"ours {v} vs {p}; {RECON}")


def _of(ctx, claim):
    k = _size(claim)
    v, p = int(_summary(ctx).loc[k, "n_subsets"]), int(read.number(claim.path, claim.value))
    return str(v), *same(
        v == p, f"C(11,{k}) = {math.comb(11, k)} subsets examined", f"ours {v} vs {p}"
    )


def _fraction(ctx, claim):
    v, p = (
        100 * float(_summary(ctx).loc[_size(claim), "fraction"]),
        read.percent(claim.path, claim.value),
    )
    return f"{v:.3g}%", *verdict(
        abs(v - p) <= 0.05, "the same fraction", f"ours {v:.3g}% vs {claim.value}; {RECON}"
    )


def _value(field, unit="N"):
    def ev(ctx, claim):
        v, p = float(_summary(ctx).loc[_size(claim), field]), read.number(claim.path, claim.value)
        return fmt(v, unit), *verdict(
            read.is_close(v, p, RTOL), "within 5%", f"ours {fmt(v)} vs {p:g}; {RECON}"
        )

    return ev


def _fc_subsets(ctx, size):
    t = ctx.tables["ashtray_subsets_paper"]
    d = t[(t["size"] == size) & (t["cost"] == "f2") & (t["closure"] == FC)]
    return list(d["synergies"])


def _set(ctx, claim):
    fc = _fc_subsets(ctx, _size(claim))
    want = [_label(read.synergies(claim.path, claim.value))] if claim.value != [] else []
    return ", ".join(fc) or "none", *verdict(
        fc == want, "the same subsets", f"a different set; {RECON}"
    )


def _subset_value(ctx, claim):
    want = _label(read.synergies(claim.path, claim.sibling("subset")))
    p = read.number(claim.path, claim.value)
    t = ctx.tables["ashtray_subsets_paper"]
    d = t[(t["synergies"] == want) & (t["cost"] == "f2")]
    v = float(d["value"].iloc[0]) if len(d) else math.nan
    ours = f"{want}: {fmt(v, 'N')} ({d['closure'].iloc[0] if len(d) else 'absent'})"
    return ours, *verdict(
        read.is_close(v, p, RTOL), "within 5%", f"ours {fmt(v)} vs {p:g}; {RECON}"
    )


def _best(ctx, claim):
    k = _size(claim)
    best, paper = _summary(ctx).loc[k, "best"], read.synergies(claim.path, claim.value)
    if len(paper) != k:
        return (
            best or "none",
            NOT_COMPARABLE,
            f"the paper prints {len(paper)} synergies for a size-{k} subset (typo), so it cannot be compared",
        )
    return best or "none", *verdict(
        best == _label(paper), "the same best subset", f"a different best subset; {RECON}"
    )


def _note(ctx, claim):
    m = re.search(r"C\((\d+),\s*(\d+)\)\s*=\s*(\d+)", str(claim.value))
    if not m:
        read._fail(claim.path, claim.value, "'C(n,k)=N'")
    n, k, p = (int(v) for v in m.groups())
    v = int(_summary(ctx).loc[k, "n_subsets"])
    return f"{v} subsets of size {k} of the {n} synergies", *same(
        v == p == math.comb(n, k), f"C({n},{k}) = {p}", f"ours {v}"
    )


SUBSET_RULES = {f"{_WO}/dim_1_2_3": ("result", _dim123)}
for _k in (4, 5, 6):
    SUBSET_RULES |= {
        f"{_WO}/dim_{_k}/force_closure": ("result", _count),
        f"{_WO}/dim_{_k}/of": ("input", _of),
    }
SUBSET_RULES |= {
    f"{_WO}/dim_4/subset": ("result", _set),
    f"{_WO}/dim_4/||f||_2": ("result", _subset_value),
    **{f"{_WO}/dim_{k}/fraction": ("result", _fraction) for k in (5, 6)},
    **{f"{_WO}/dim_{k}/mean_||f||_2": ("result", _value("mean")) for k in (5, 6)},
    **{f"{_WO}/dim_{k}/variance": ("result", _value("variance", "N²")) for k in (5, 6)},
    f"{_WO}/dim_5/best": ("result", _best),
    f"{_WO}/dim_5/best_||f||_2": ("result", _value("best_value")),
    f"{_WO}/dim_6/best_as_printed": ("result", _best),
    f"{_WO}/dim_6/note": ("input", _note),
}
