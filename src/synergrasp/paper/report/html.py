"""The report page: one self-contained HTML file (inline CSS, figures as base64 data URIs)."""

from __future__ import annotations

import base64
import html

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
.note { background: #fff4d6; border: 2px solid #e0a800; padding: 0.8em 1em; font-size: 1.05em; }
table { border-collapse: collapse; font-size: 0.82em; width: 100%; }
th, td { border: 1px solid #ccc; padding: 3px 6px; vertical-align: top; text-align: left; }
th { background: #f0f0f0; }
td.matches { background: #e3f5e1; } td.differs { background: #fde2e2; }
td.not-comparable { background: #eeeeee; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; } .po { margin: 0.2em 0; }
code { font-size: 0.9em; }
"""


def _e(v) -> str:
    return html.escape(str(v))


def _table(headers, rows, classes=None) -> str:
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in headers) + "</tr>"]
    for i, r in enumerate(rows):
        cells = []
        for j, v in enumerate(r):
            cls = classes[i][j] if classes and classes[i][j] else ""
            cells.append(f'<td class="{cls}">{_e(v)}</td>' if cls else f"<td>{_e(v)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def _num(v, nd=4):
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.{nd}g}"
    return str(v)


def render_html(results: dict, pngs: dict[str, bytes]) -> str:
    """The page for ``results`` (see :func:`synergrasp.paper.report.build_report`)."""
    r = results
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{_e(r['title'])}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(r['title'])}</h1>",
        f"<p class='note'><strong>Reconstruction.</strong> {_e(r['reconstruction_note'])}</p>",
    ]
    if r["quick"]:
        parts.append(
            "<p class='note'>This is the reduced <code>--quick</code> run: the all-15 subset "
            "study covers sizes 1-3 and 13-15 only, and fewer eps values are tried.</p>"
        )
    res, inp = r["claims_summary"]["results"], r["claims_summary"]["inputs"]
    parts.append("<h2>Claims of the paper beside ours</h2>")
    parts.append(
        f"<p>Of the paper's {sum(res.values())} result claims: <strong>{res['matches']} "
        f"match</strong>, <strong>{res['differs']} differ</strong>, <strong>"
        f"{res['not comparable']} not comparable</strong>. Every paper value is read from the "
        "claims file; numbers match within 5% relative; counts and sets must be equal; trends "
        "are checked as the reason says. "
        f"{sum('used to select' in cl['reason'] for cl in r['claims'])} claim(s) were used, "
        "wholly or in part, to select the reconstruction (their reason says so): a claim used "
        "wholly counts as not comparable, never as a match; for one used in part, the verdict "
        "is on the remaining part only. The inputs and definitions we take from the paper are "
        "listed apart below and are not evidence.</p>"
    )

    def claim_rows(section):
        rows, classes = [], []
        for cl in r["claims"]:
            if cl["section"] == section:
                rows.append([cl["path"], cl["paper"], cl["ours"], cl["verdict"], cl["reason"]])
                verdict: str = cl["verdict"]
                cls = {"same": "matches", "different": "differs"}.get(verdict, verdict)
                classes.append([None, None, None, cls.replace(" ", "-"), None])
        return _table(["claim", "paper", "ours", "verdict", "reason"], rows, classes)

    parts.append(claim_rows("result"))
    parts.append("<h3>Inputs and definitions taken from the paper (not counted)</h3>")
    parts.append(
        f"<p>{sum(inp.values())} inputs, units and definitions: {inp['same']} the same as "
        f"ours, {inp['different']} different, {inp['not comparable']} not comparable (mostly "
        "not published). Each is still checked: a value against our setting, a unit by its "
        "SI factor, a formula evaluated against our implementation.</p>"
    )
    parts.append(claim_rows("input"))

    parts.append("<h2>Layouts (reconstructed)</h2>")
    keys = ["c", "n", "s", "rank_G", "h", "e", "e_s", "p", "p_s"]
    parts.append(
        _table(["layout", *keys], [[n, *[L[k] for k in keys]] for n, L in r["layouts"].items()])
    )
    for name, L in r["layouts"].items():
        parts.append(
            f"<h3>{_e(name)}</h3><p>Object: {_e(L['object_shape'])}; centre "
            f"{_e([round(v, 2) for v in L['p_PE_mm']])} mm (palm frame).</p>"
        )
        parts.append(f"<p><em>Reconstruction:</em> {_e(L['fit_note'])}</p>")
        parts.append(
            _table(
                ["finger", "link", "contact point (mm)", "normal (into the object)"],
                [
                    [
                        k["finger"],
                        k["link"],
                        [round(v, 2) for v in k["p_PC_mm"]],
                        [round(v, 3) for v in k["normal"]],
                    ]
                    for k in L["contacts"]
                ],
            )
        )

    def per_layout_tables(title, intro, hdr, groups, subtitle=lambda name, rows_: name):
        if not groups:
            return
        parts.append(f"<h2>{_e(title)}</h2><p>{_e(intro)}</p>")
        for name, rows_ in groups.items():
            parts.append(f"<h3>{_e(subtitle(name, rows_))}</h3>")
            parts.append(_table(hdr, [[_num(row[h]) for h in hdr] for row in rows_]))

    per_layout_tables(
        "Candidate reconstructions and the selection",
        "For each layout a family of candidates is built (synergrasp.paper.layouts.select_layout): "
        "Santello's mean posture plus alpha times the geometric fit's activations (alpha 0 to "
        "1), both thumb DH variants, the CG at the centroid of the contact limbs' distal points "
        "or of the contact points themselves; and geometric fits with other regularisation "
        "weights and object sizes; for the ashtray, the contact enumeration's first candidate "
        "meeting the criterion is appended (see 'Contact enumeration'). Criterion: among the "
        "candidates with the paper's structure for which S1 alone is force-closure, the one "
        "with the least ||sigma_0||; if none qualifies, the geometric fit is kept. The claim "
        "used (S1-alone force closure) is marked in the claims table, not counted as a match.",
        [
            "label",
            "sigma_norm",
            "c",
            "rank_G",
            "h",
            "e",
            "p",
            "s1_fc",
            "single_fc",
            "first_fc_s",
            "f2_s1",
            "selected",
        ],
        r.get("layout_candidates", {}),
        lambda name, rows_: (
            f"{name}: "
            + (
                "criterion met"
                if rows_ and rows_[0]["criterion_met"]
                else "no candidate met the criterion; geometric fit kept"
            )
        ),
    )
    per_layout_tables(
        "Contact enumeration: which limbs touch the ashtray",
        "The paper does not state which six limbs touch the ashtray (its Fig. 4b only), so the "
        "ashtray's family is widened along that axis (synergrasp.paper.layouts.contact_enumeration): "
        "every choice of six of the 15 proximal, middle and distal limbs (links 2, 3, 4) in "
        "which all five fingers touch, each with the rule-based postures, both thumb variants "
        "and both CG rules, screened for the paper's structure and S1-alone force closure; the "
        "same criterion then applies (least ||sigma_0||, ties by listing order). Shown: the "
        "candidates with the paper's structure and the largest S1-alone margin t* (> 0 is "
        "force closure), each re-analysed in full. Limb labels: finger + link number.",
        ["rank", "limbs", "alpha", "thumb", "rule", "s1_margin", "single_fc", "first_fc_s"],
        r.get("contact_enumeration", {}),
        lambda name, rows_: (
            f"{name}: "
            + (
                f"{rows_[0]['n_combinations']} limb combinations, {rows_[0]['n_candidates']} "
                f"candidates, {rows_[0]['n_paper_structure']} with the paper's structure, "
                f"{rows_[0]['n_s1_fc']} of them force-closure with S1 alone "
                f"({rows_[0]['n_s1_fc_any']} S1-alone force-closure with another structure); "
                f"screen: {rows_[0].get('screen', 'computed in this run')}"
                if rows_
                else "no candidate with the paper's structure"
            )
        ),
    )
    per_layout_tables(
        "How much the results depend on the reconstruction",
        "Each layout rebuilt another way (the rule-based reconstruction and the geometric fit, "
        "the latter with another object size, more fitted synergies or the strict Table 3 "
        "hand), then re-analysed: worst contact residual (geometric fits only), structure, "
        "which synergies alone give force closure, the least s with S1..Ss force-closure, the "
        "closure margin of S1 alone (negative: not force-closure) and the optimal ||f||_2 with "
        "all synergies.",
        [
            "variant",
            "touch_mm",
            "penetration_mm",
            "c",
            "rank_G",
            "h",
            "e",
            "p",
            "single_fc",
            "first_fc_s",
            "margin_s1",
            "f2_plateau",
        ],
        r.get("reconstruction_sensitivity", {}),
    )

    parts.append("<h2>Figures (paper / ours)</h2>")
    for f in r["figures"]:
        b64 = base64.b64encode(pngs[f["key"]]).decode("ascii")
        title = f"Fig. {f['number']}" if f["number"] != "extra" else "Extra figure"
        parts.append(
            f"<figure id='{_e(f['key'])}'><img alt='{_e(title)}: {_e(f['caption'])}' "
            f"src='data:image/png;base64,{b64}'>"
            f"<figcaption><strong>{_e(title)}.</strong> {_e(f['caption'])}"
            f"<p class='po'><strong>Paper:</strong> {_e(f['paper'])}</p>"
            f"<p class='po'><strong>Ours:</strong> {_e(f['ours'])}</p></figcaption></figure>"
        )

    parts.append("<h2>Subset studies</h2>")
    for name, S in r["subsets"].items():
        for key, title in (
            ("without_S1_S4", "subsets of S5..S15"),
            ("all_15", "subsets of S1..S15"),
        ):
            parts.append(f"<h3>{_e(name)}: {title}</h3>")
            hdr = [
                "size",
                "n_subsets",
                "n_force_closure",
                "fraction",
                "mean",
                "variance",
                "best",
                "best_value",
            ]
            parts.append(_table(hdr, [[_num(row[h]) for h in hdr] for row in S[key]]))
    parts.append("<h2>Run</h2>")
    t = r.get("timings_s", {})
    parts.append(
        "<p>" + _e(", ".join(f"{k}: {v:.1f} s" for k, v in t.items())) + "</p>"
        "<p>Raw tables (Parquet): " + _e(", ".join(r["tables"])) + "</p>"
    )
    parts.append("</body></html>")
    return "\n".join(parts)
