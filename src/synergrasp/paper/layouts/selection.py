"""The selection of each shipped layout from its candidates (:func:`select_layout`), the shipped
files (:func:`write_layout_files`) and the generated results log (:func:`results_log`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .candidates import ALPHAS, CG_RULES, CRITERION, THUMBS, Candidate, layout_candidates
from .enumeration import (
    ENUM_LIMBS,
    ENUM_RULE,
    ENUMERATED,
    enumeration_candidate,
    first_qualifying,
    limb_combinations,
)
from .files import LAYOUT_NAMES
from .fit import SPECS


@dataclass(frozen=True, eq=False)
class LayoutSelection:
    """:func:`select_layout`'s result: the ``candidates`` (listing order), the ``index`` of the
    chosen one, ``criterion_met`` (False: no candidate qualified, the geometric fit is kept),
    the ``note`` of the shipped file (its ``posture.fit_note``), its ``file`` (the
    :class:`~synergrasp.io.grasp_schema.GraspFile` model) and ``text`` (TOML, by tomli-w)."""

    name: str
    candidates: list[Candidate]
    index: int
    criterion_met: bool
    note: str
    screened: int | None = None

    @property
    def chosen(self) -> Candidate:
        return self.candidates[self.index]

    @property
    def file(self):
        return self.chosen.file(self.note)

    @property
    def text(self) -> str:
        return self.chosen.toml(self.note)


def _summary(cands: list[Candidate]) -> str:
    n = len(cands)
    ps = sum(c.metrics["paper_structure"] for c in cands)
    s1 = sum(c.metrics["paper_structure"] and c.metrics["s1_fc"] for c in cands)
    firsts = sorted({c.metrics["first_fc_s"] for c in cands if c.metrics["first_fc_s"]})
    return (
        f"{n} candidates ({sum(c.family == 'rule' for c in cands)} rule-based, "
        f"{sum(c.family == 'fit' for c in cands)} geometric fits): {ps} with the paper's "
        f"structure, {s1} of them force-closure with S1 alone; least s with S1..Ss "
        f"force-closure over the family: {', '.join(map(str, firsts)) or 'none'}"
    )


def select_layout(name: str) -> LayoutSelection:
    """Build the candidates of layout ``name`` and choose by :data:`CRITERION`."""
    cands = layout_candidates(name)
    n_family = len(cands)
    scan = first_qualifying(name) if name in ENUMERATED else None
    if scan is not None and scan[0] is not None:
        cands.append(enumeration_candidate(scan[0], name))
    ok = [i for i, c in enumerate(cands) if c.metrics["paper_structure"] and c.metrics["s1_fc"]]
    met = bool(ok)
    if met:
        index = min(ok, key=lambda i: (round(cands[i].metrics["sigma_norm"], 12), i))
    else:
        index = next(i for i, c in enumerate(cands) if c.fit is not None and c.spec == SPECS[name])
    c = cands[index]
    head = (
        f"Selected by synergrasp.paper.layouts.select_layout('{name}'). Criterion: {CRITERION} "
        f"Family: {_summary(cands)}. "
        + (
            ""
            if scan is None
            else (
                f"Widened by the contact enumeration ({ENUM_RULE}; "
                f"{len(limb_combinations(ENUM_LIMBS, ENUMERATED[name]))} combinations x "
                f"{len(ALPHAS) * len(THUMBS) * len(CG_RULES)} posture/thumb/CG rules), scanned by "
                f"increasing ||sigma_0|| and in listing order up to the first candidate meeting the "
                f"criterion, which follows the {n_family} candidates above in listing order: "
                f"{scan[1]} "
                "candidates screened. "
            )
        )
        + (
            f"Chosen: {c.label}. "
            if met
            else "No candidate met the criterion, so the geometric fit is kept. "
        )
        + "Procedure of the chosen candidate: "
    )
    return LayoutSelection(
        name, cands, index, met, head + c.note, None if scan is None else scan[1]
    )


def write_layout_files(directory) -> list[Path]:
    """Re-run the selection of both layouts and write ``<name>.toml`` into ``directory``."""
    directory = Path(directory)
    out = []
    for name in LAYOUT_NAMES:
        path = directory / f"{name}.toml"
        path.write_text(select_layout(name).text, "utf-8")
        out.append(path)
    return out


def _candidate_line(sel: LayoutSelection, i: int, c: Candidate) -> str:
    m = c.metrics
    return (
        f"{'*' if i == sel.index else ' '} {sel.name} {c.label}: {m['c']},{m['rank_G']},{m['h']},"
        f"{m['e']},{m['p']} s1_fc={m['s1_fc']} single={m['single_fc']} first={m['first_fc_s']} "
        f"f2_s1={m['f2_s1']:.4g} |sigma|={m['sigma_norm']:.3f}"
    )


def results_log(selections: dict[str, LayoutSelection] | None = None, enumeration=None) -> str:
    """The selection's results, generated: every candidate of each layout (``*`` the chosen
    one: structure c,rank_G,h,e,p, S1-alone closure, single synergies with closure, least s,
    ||f||_2 with S1 alone, ||sigma_0||), the chosen layout's centre, and the contact
    enumeration's summary (``enumeration``: default the shipped screen)."""
    from .screen import shipped_enumeration

    sels = selections or {name: select_layout(name) for name in LAYOUT_NAMES}
    lines = []
    for name, sel in sels.items():
        lines += [_candidate_line(sel, i, c) for i, c in enumerate(sel.candidates)]
        c = sel.chosen
        lines.append(
            f"  {name}: {_summary(sel.candidates)}; chosen: {c.label}; CG "
            f"{', '.join(f'{v * 1e3:.1f}' for v in c.p_PE)} mm; S1 alone ||f||_2 = "
            f"{c.metrics['f2_s1']:.3g} N"
            + ("" if sel.screened is None else f"; {sel.screened} enumeration rows screened")
        )
        if name in ENUMERATED:
            e = enumeration if enumeration is not None else shipped_enumeration(name)
            q = e.qualifying()
            lines.append(
                f"  {name}: {e.summary()}; of the qualifying ones {sum(r.alpha == 0 for r in q)} "
                f"with alpha = 0, {len({r.limbs for r in q})} limb combinations, "
                f"{sum(all(link != 2 for _, link in r.limbs) for r in q)} without a proximal "
                f"limb; S1-alone force-closure with any structure: "
                f"{sum(r.s1_closure == 'force_closure' for r in e.rows)}"
            )
    return "\n".join(lines)
