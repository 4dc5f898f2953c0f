"""The reproduction report: claims table, figures, results.json (plotting lives here only).

:func:`build_report` takes the study tables of :func:`synergrasp.paper.studies.run_studies` and writes
``report.html`` (self-contained: every figure an embedded base64 PNG), ``figures/*.png`` and
``results.json`` (every number the report shows) into a directory.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from ..._data import data_path
from ...io.jsonable import to_jsonable
from ..layouts import LAYOUT_NAMES, layout_structure, load_layout
from .claims import claims_summary, claims_table, load_claims
from .context import ReportContext

#: The note the report opens with.
RECONSTRUCTION_NOTE = (
    "The paper's hand postures, object centres (CG) and link lengths were never published. "
    "Everything here is computed on RECONSTRUCTIONS with SynGrasp's paradigmatic-hand link "
    "lengths. Each layout is chosen from a family of candidates (Santello's mean posture with "
    "scaled synergy activations and a rule-placed CG, and geometric fits that make the limbs "
    "touch a modelled object) by one disclosed criterion: the paper's structure, S1 alone "
    "force-closure, nearest the Santello mean posture. That one claim per layout is used to "
    "select, so it is marked as such in the claims table, never counted as a match. Cherry: "
    "the plain Santello mean posture, CG = centroid of the three fingertips. Ashtray: none of "
    "the 26 candidates with the geometric fit's limbs met the criterion; the paper does not say "
    "which six limbs touch, so the family is widened to every choice of six of the 15 "
    "proximal, middle and distal limbs with all five fingers touching (see 'Contact "
    "enumeration'), and its first qualifying candidate is chosen: the plain Santello mean "
    "posture with limbs thumb 2 and 3, index 3, middle 3, ring 2, little 4 (links 2, 3, 4 = "
    "proximal, middle, distal) and CG = centroid of the contact points (see 'Candidate "
    "reconstructions'). Where our numbers differ from the paper's, the reconstruction is the "
    "first suspect."
)


def default_claims_path() -> Path:
    """The paper's claims shipped with the package (``data/paper_claims.json``)."""
    return Path(str(data_path("paper_claims.json")))


def _records(df: pd.DataFrame) -> list[dict]:
    return json.loads(df.to_json(orient="records"))


def _curves(ctx: ReportContext) -> dict:
    out = {}
    for layout in LAYOUT_NAMES:
        t = ctx.tables[f"{layout}_order"]
        out[layout] = {}
        for (cost, variant, order), g in t.groupby(["cost", "variant", "order"]):
            g = g.set_index("s").sort_index()
            out[layout].setdefault(cost, {}).setdefault(order, {})[variant] = {
                "value": [None if math.isnan(v) else v for v in g["value"]],
                "closure": list(g["closure"]),
                "e_s": [int(v) for v in g["e_s"]],
            }
    return out


def layout_summary(layout: str, grasp, structure: dict) -> dict:
    """Structural numbers (``analyze --json`` keys) and the layout's reconstruction data."""
    from ...io.grasp_file import load_grasp_file
    from ..layouts import layout_path

    gf = load_grasp_file(layout_path(layout))
    return {
        **structure,
        "p_PE_mm": (grasp.p_PE * 1e3).tolist(),
        "posture_rad": grasp.posture.tolist(),
        "synergy_activations_rad": list(gf.posture.synergies),
        "object_shape": gf.description,
        "fit_note": gf.posture.fit_note,
        "contacts": [
            {
                "finger": c.finger,
                "link": c.link,
                "p_PC_mm": (c.p_PC * 1e3).tolist(),
                "normal": c.normal.tolist(),
            }
            for c in grasp.resolved_contacts
        ],
    }


def build_context(tables: dict[str, pd.DataFrame], quick: bool) -> ReportContext:
    grasps = {name: load_layout(name) for name in LAYOUT_NAMES}
    structure = {name: layout_structure(g) for name, g in grasps.items()}
    return ReportContext(tables=tables, grasps=grasps, structure=structure, quick=quick)


def build_report(
    tables: dict[str, pd.DataFrame],
    out: Path | str,
    quick: bool = False,
    timings: dict | None = None,
    claims_path: Path | str | None = None,
    progress=None,
) -> dict:
    """Write ``report.html``, ``figures/*.png`` and ``results.json`` into ``out``; returns the
    results dictionary."""
    from ..studies import subset_summary
    from . import figures as figs
    from .html import render_html

    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    ctx = build_context(tables, quick)
    claims = claims_table(load_claims(claims_path or default_claims_path()), ctx)
    counts = claims_summary(claims)
    fig_rows, pngs = [], {}
    for spec in figs.FIGURES:
        png, ours = figs.render(spec, ctx)
        (out / "figures" / f"{spec.key}.png").write_bytes(png)
        pngs[spec.key] = png
        fig_rows.append(
            {
                "key": spec.key,
                "number": spec.number,
                "layout": spec.layout,
                "caption": spec.caption,
                "paper": spec.paper,
                "ours": ours,
                "file": f"figures/{spec.key}.png",
            }
        )
        if progress is not None:
            progress.update(1)
    subsets = {
        layout: {
            "without_S1_S4": _records(subset_summary(tables[f"{layout}_subsets_paper"])),
            "all_15": _records(subset_summary(tables[f"{layout}_subsets_all"])),
        }
        for layout in LAYOUT_NAMES
    }
    results = {
        "title": "synergrasp reproduce: Gabiccini et al. (2011), Section 5 case studies",
        "reconstruction_note": RECONSTRUCTION_NOTE,
        "quick": quick,
        "timings_s": timings or {},
        "layouts": {
            name: layout_summary(name, ctx.grasps[name], ctx.structure[name])
            for name in LAYOUT_NAMES
        },
        "claims_summary": counts,
        "claims": claims,
        "figures": fig_rows,
        "single_synergy_force_closure": {n: ctx.single_fc(n) for n in LAYOUT_NAMES},
        "subsets": subsets,
        "curves": _curves(ctx),
        "barrier_nominal": {
            n: _records(ctx.barrier(n).drop(columns=["layout"])) for n in LAYOUT_NAMES
        },
        **{
            key: {
                n: _records(tables[f"{n}_{suffix}"].drop(columns=["layout"]))
                for n in LAYOUT_NAMES
                if f"{n}_{suffix}" in tables
            }
            for key, suffix in (
                ("layout_candidates", "candidates"),
                ("contact_enumeration", "enumeration"),
                ("contact_enumeration_check", "enumeration_check"),
                ("reconstruction_sensitivity", "reconstruction"),
            )
        },
        "tables": sorted(f"tables/{k}.parquet" for k in tables),
    }
    results = to_jsonable(results)
    (out / "results.json").write_text(json.dumps(results, indent=1, allow_nan=False), "utf-8")
    (out / "report.html").write_text(render_html(results, pngs), "utf-8")
    return results


__all__ = ["RECONSTRUCTION_NOTE", "build_context", "build_report", "default_claims_path"]
