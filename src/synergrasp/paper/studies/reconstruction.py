"""Studies of the reconstruction itself: the candidate table of each layout's selection, how
much the results depend on the reconstruction, and the ashtray's contact enumeration (the full
screen or its shipped result, checked)."""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
import pandas as pd

from ..engine import CaseModel, synergy_label
from .catalogue import FORCE_CLOSURE, _frame


def reconstruction_variants() -> dict[str, list[tuple[str, object]]]:
    """Alternative reconstructions of each layout for :func:`reconstruction_sensitivity`:
    (label, what) with ``what`` the string ``"shipped"`` (the shipped layout), a
    :class:`~synergrasp.paper.layouts.LayoutSpec` (re-fitted by
    :func:`~synergrasp.paper.layouts.fit_layout`) or a callable returning a
    :class:`~synergrasp.paper.layouts.Candidate` (a rule-based reconstruction). Both kinds of
    reconstruction appear for both layouts: the rule-based one (Santello mean posture, CG =
    distal-point centroid) and the geometric fit, with other object sizes, more fitted
    synergies or the strict Table 3 hand."""
    from dataclasses import replace as rep

    from ..layouts import ASHTRAY, CHERRY, ObjectShape, rule_candidate

    mean_rule = "Santello mean posture, CG = distal-point centroid (rule-based)"
    return {
        "cherry": [
            (f"shipped: {mean_rule}", "shipped"),
            ("geometric fit, sphere R = 11 mm (the previous shipped layout)", CHERRY),
            ("geometric fit, sphere R = 10 mm", rep(CHERRY, shape=ObjectShape("sphere", 0.010))),
            ("geometric fit, sphere R = 12 mm", rep(CHERRY, shape=ObjectShape("sphere", 0.012))),
            ("geometric fit, first 5 synergies", rep(CHERRY, n_synergies=5)),
            (
                "geometric fit, Table 3 hand (no DIP joints)",
                rep(
                    CHERRY,
                    hand_variant="table3",
                    contacts=(("thumb", 4), ("index", 3), ("middle", 2)),
                ),
            ),
        ],
        "ashtray": [
            ("shipped: geometric fit, spheroid 45 x 15 mm", "shipped"),
            (
                mean_rule,
                lambda: rule_candidate("ashtray", 0.0, "syngrasp", "distal-point centroid"),
            ),
            (
                "geometric fit, spheroid 40 x 15 mm",
                rep(ASHTRAY, shape=ObjectShape("spheroid", 0.040, 0.015)),
            ),
            (
                "geometric fit, spheroid 50 x 15 mm",
                rep(ASHTRAY, shape=ObjectShape("spheroid", 0.050, 0.015)),
            ),
            (
                "geometric fit, spheroid 45 x 20 mm",
                rep(ASHTRAY, shape=ObjectShape("spheroid", 0.045, 0.020)),
            ),
            ("geometric fit, first 6 synergies", rep(ASHTRAY, n_synergies=6)),
        ],
    }


def _closure_summary(grasp) -> dict:
    """``single_fc``, ``first_fc_s``, ``margin_s1`` and ``f2_plateau`` of a grasp."""
    case = CaseModel.of(grasp)
    single = [i for i in range(1, 16) if case.evaluate([i], ())[0]["closure"] == FORCE_CLOSURE]
    first, margin1 = None, math.nan
    for s in range(1, 16):
        r = case.evaluate(list(range(1, s + 1)), ())[0]
        if s == 1:
            margin1 = r["margin"]
        if r["closure"] == FORCE_CLOSURE:
            first = s
            break
    f2 = case.evaluate(list(range(1, 16)), ("f2",))[0]["value"]
    return {
        "single_fc": synergy_label(single) or "none",
        "first_fc_s": math.nan if first is None else first,
        "margin_s1": margin1,
        "f2_plateau": f2,
    }


def reconstruction_sensitivity(layout: str, variants=None) -> pd.DataFrame:
    """How much the headline results depend on the reconstruction: each alternative layout
    (:func:`reconstruction_variants`) is built (re-fitted where it is a geometric fit) and
    re-analysed.

    Columns: ``layout, variant, touch_mm`` (worst contact residual of a geometric fit; NaN for
    the other kinds, which model no surface), ``penetration_mm``, the structure ``c, rank_G,
    h, e, p``, ``single_fc`` (synergies that alone are force-closure), ``first_fc_s`` (least s
    with S1..Ss force-closure), ``margin_s1`` (closure margin of S1 alone), ``f2_plateau`` (N,
    optimal ||f||_2 with all 15).
    """
    from ..layouts import LayoutSpec, fit_layout, grasp_from_fit, load_layout

    variants = reconstruction_variants()[layout] if variants is None else variants
    rows = []
    for label, what in variants:
        touch = pen = math.nan
        if isinstance(what, LayoutSpec):
            fit = fit_layout(what)
            grasp = grasp_from_fit(fit)
            touch, pen = float(np.max(np.abs(fit.touch)) * 1e3), fit.penetration * 1e3
        elif what == "shipped":
            grasp = load_layout(layout)
        else:
            grasp = cast(Any, what)().grasp  # a layout factory (reconstruction_variants)
        st = grasp.internal_forces().ranks()
        rows.append(
            {
                "variant": label,
                "touch_mm": touch,
                "penetration_mm": pen,
                **{k: st[k] for k in ("c", "rank_G", "h", "e", "p")},
                **_closure_summary(grasp),
            }
        )
    return _frame(rows, layout=layout)


def layout_candidate_table(layout: str) -> pd.DataFrame:
    """The candidate family of a layout and the selection (:func:`synergrasp.paper.layouts.
    select_layout`), one row per candidate in listing order.

    Columns: ``layout, index, label, family`` ("rule" | "fit"), ``thumb``, ``sigma_norm`` (rad,
    ||sigma_0||_2), ``cg_x_mm, cg_y_mm, cg_z_mm`` (palm frame), ``c, rank_G, h, e, p``,
    ``paper_structure``, ``s1_fc``, ``single_fc``, ``first_fc_s``, ``f2_s1`` (N, ||f||_2 at
    s = 1), ``selected``, ``criterion_met`` (the selection's, same on every row).
    """
    from ..layouts import select_layout

    sel = select_layout(layout)
    rows = []
    for i, c in enumerate(sel.candidates):
        m = c.metrics
        rows.append(
            {
                "index": i,
                "label": c.label,
                "family": c.family,
                "thumb": c.thumb,
                "sigma_norm": m["sigma_norm"],
                **{f"cg_{a}_mm": v * 1e3 for a, v in zip("xyz", c.p_PE, strict=True)},
                **{k: m[k] for k in ("c", "rank_G", "h", "e", "p")},
                "paper_structure": m["paper_structure"],
                "s1_fc": m["s1_fc"],
                "single_fc": synergy_label(m["single_fc"]) or "none",
                "first_fc_s": math.nan if m["first_fc_s"] is None else m["first_fc_s"],
                "f2_s1": m["f2_s1"],
                "selected": i == sel.index,
                "criterion_met": sel.criterion_met,
            }
        )
    return _frame(rows, layout=layout)


#: Number of best-margin rows of the contact enumeration re-analysed in full in its table.
ENUMERATION_TOP = 10


def contact_enumeration_table(
    layout: str = "ashtray",
    top: int = ENUMERATION_TOP,
    limbs: tuple | None = None,
    enumeration=None,
    screen: str = "computed in this run",
    progress=None,
) -> pd.DataFrame:
    """The contact enumeration of a layout (:func:`synergrasp.paper.layouts.contact_enumeration`,
    or the screen ``enumeration`` given, e.g. the shipped one): the ``top`` candidates with the
    paper's structure and the largest S1-alone margin, each re-analysed in full, largest margin
    first; every row also carries the enumeration's counts and ``screen`` (where the screen
    comes from). ``progress(k)`` is called per re-analysed row.

    Columns: ``layout, rank, label, limbs`` (e.g. "thumb4 index4 ..."), ``alpha, thumb, rule``,
    ``cg_x_mm, cg_y_mm, cg_z_mm`` (palm frame), ``s1_margin`` (t*, fraction of the total normal
    force; > 0 is force closure), ``single_fc``, ``first_fc_s`` (least s with S1..Ss
    force-closure), ``n_combinations, n_candidates, n_paper_structure, n_s1_fc`` (S1-alone
    force-closure with the paper's structure), ``n_s1_fc_any`` (S1-alone force-closure with any
    structure), ``screen``. The full re-analysis must agree with the screen's structure and
    S1-alone closure (else :class:`~synergrasp.errors.ModelError`).
    """
    from ...errors import ModelError
    from ..layouts import contact_enumeration, enumeration_candidate

    e = enumeration if enumeration is not None else contact_enumeration(layout, limbs)
    ps = e.paper_structure()
    best = sorted((r for r in ps if not math.isnan(r.s1_margin)), key=lambda r: -r.s1_margin)[
        :top
    ]  # sorted() is stable: ties stay in listing order
    counts = {
        "n_combinations": e.n_combinations,
        "n_candidates": len(e.rows),
        "n_paper_structure": len(ps),
        "n_s1_fc": len(e.qualifying()),
        "n_s1_fc_any": sum(r.s1_closure == "force_closure" for r in e.rows),
    }
    rows = []
    for rank, r in enumerate(best, start=1):
        m = enumeration_candidate(r, layout).metrics
        if tuple(m[k] for k in ("c", "rank_G", "h", "e", "p")) != r.structure or m["s1_fc"] != (
            r.s1_closure == "force_closure"
        ):
            raise ModelError(
                f"contact enumeration: {r.label}: the full re-analysis disagrees "
                "with the screen; regenerate it (python -m synergrasp.paper.layouts "
                "--enumerate)"
            )
        rows.append(
            {
                "rank": rank,
                "label": r.label,
                "limbs": " ".join(f"{f}{link}" for f, link in r.limbs),
                "alpha": r.alpha,
                "thumb": r.thumb,
                "rule": r.rule,
                **{f"cg_{a}_mm": v * 1e3 for a, v in zip("xyz", r.p_PE, strict=True)},
                "s1_margin": r.s1_margin,
                "single_fc": synergy_label(m["single_fc"]) or "none",
                "first_fc_s": math.nan if m["first_fc_s"] is None else m["first_fc_s"],
                **counts,
                "screen": screen,
            }
        )
        if progress is not None:
            progress(1)
    return _frame(rows, layout=layout)


def enumeration_check_table(layout: str = "ashtray", progress=None) -> pd.DataFrame:
    """The shipped screen of the contact enumeration checked (see
    :func:`synergrasp.paper.layouts.check_screen`): a seeded sample of its rows screened again;
    raises :class:`~synergrasp.errors.ModelError` on any disagreement."""
    from ..layouts import check_screen, shipped_enumeration

    return _frame(
        check_screen(shipped_enumeration(layout), progress=progress).to_dict("records"),
        layout=layout,
    )
