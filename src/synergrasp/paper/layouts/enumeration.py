"""The ashtray's contact enumeration: every choice of six contact limbs screened with the
rule-based postures, thumbs and CG rules (:func:`contact_enumeration`), the scan that finds the
criterion's choice without the full screen (:func:`first_qualifying`), and the shipped result of
the full screen (:mod:`.screen`)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ...errors import InputError
from ...hands.paradigmatic import paradigmatic_hand
from ...model.grasp import ContactSpec, Grasp
from ...model.synergies import santello_synergies
from .candidates import (
    ALPHAS,
    CG_RULES,
    PAPER_STRUCTURE,
    THUMBS,
    Candidate,
    _candidate,
    _rule_note,
    candidate_metrics,
    cg_by_rule,
)
from .fit import SPECS, fit_layout

FINGERS = ("thumb", "index", "middle", "ring", "little")
#: Limbs the contact enumeration draws from: the proximal (link 2), middle (3) and distal (4)
#: limbs of the five fingers, thumb included (link 1 of each finger has zero length).
ENUM_LIMBS = tuple((f, link) for f in FINGERS for link in (2, 3, 4))
#: Layouts whose contact limbs the paper leaves open (the ashtray: Fig. 4b only) and the number
#: of limbs in contact.
ENUMERATED = {"ashtray": 6}
#: The enumeration's rule (for notes and the report).
ENUM_RULE = (
    "every combination of 6 of the 15 proximal, middle and distal limbs of the five fingers in "
    "which every finger, thumb included, touches the object (so one finger touches with two "
    "limbs): a five-finger power grasp"
)


def limb_combinations(limbs=ENUM_LIMBS, k: int = 6) -> list[tuple[tuple[str, int], ...]]:
    """The contact-limb combinations of the enumeration (:data:`ENUM_RULE`): every ``k`` of
    ``limbs`` (itertools.combinations order) touching with every finger that ``limbs`` has."""
    fingers = {f for f, _ in limbs}
    return [c for c in itertools.combinations(limbs, k) if {f for f, _ in c} == fingers]


@dataclass(frozen=True)
class EnumerationRow:
    """One screened candidate of :func:`contact_enumeration`: the contact ``limbs`` ((finger,
    link), ...), the posture scaling ``alpha`` (sigma_0 = alpha sigma_fit), ``thumb``, CG
    ``rule``, ``p_PE`` (3,) m, the structure ``c, rank_G, h, e, p`` (tuple), ``s1_closure``
    (closure status with S1 alone) and ``s1_margin`` (the margin program's t*, a fraction of
    the total normal force; NaN where no program is solved)."""

    limbs: tuple[tuple[str, int], ...]
    alpha: float
    thumb: str
    rule: str
    p_PE: tuple[float, ...]  # (3,) m
    structure: tuple[int, ...]  # (c, rank_G, h, e, p)
    s1_closure: str
    s1_margin: float

    @property
    def label(self) -> str:
        limbs = " ".join(f"{f}{link}" for f, link in self.limbs)
        return f"limbs {limbs}; alpha = {self.alpha:g}, thumb {self.thumb}, CG = {self.rule}"


@dataclass(frozen=True, eq=False)
class ContactEnumeration:
    """:func:`contact_enumeration`'s result: the ``rows`` in listing order (combinations of
    ``limbs`` in :func:`itertools.combinations` order, then alpha, thumb, CG rule as in the
    rule-based family) and the least s with S1..Ss force-closure of the best-margin rows."""

    name: str
    limbs: tuple[tuple[str, int], ...]
    n_limbs: int
    rows: tuple[EnumerationRow, ...]

    @property
    def n_combinations(self) -> int:
        return len(limb_combinations(self.limbs, self.n_limbs))

    def paper_structure(self) -> list[EnumerationRow]:
        want = tuple(PAPER_STRUCTURE[self.name].values())
        return [r for r in self.rows if r.structure == want]

    def qualifying(self) -> list[EnumerationRow]:
        """Rows with the paper's structure and S1 alone force-closure."""
        return [r for r in self.paper_structure() if r.s1_closure == "force_closure"]

    def best_margin(self) -> EnumerationRow | None:
        """The row with the paper's structure and the largest S1-alone margin (listing order on
        ties)."""
        rows = [r for r in self.paper_structure() if not math.isnan(r.s1_margin)]
        return max(rows, key=lambda r: r.s1_margin, default=None)

    def summary(self) -> str:
        ps, q, best = self.paper_structure(), self.qualifying(), self.best_margin()
        limbs = ", ".join(f"{f}{link}" for f, link in self.limbs)
        text = (
            f"contact enumeration ({ENUM_RULE}; {self.n_combinations} combinations of "
            f"{limbs}) x {len(ALPHAS)} alphas x {len(THUMBS)} thumbs x {len(CG_RULES)} CG rules "
            f"= {len(self.rows)} candidates, {len(ps)} with the paper's structure, {len(q)} of "
            "them force-closure with S1 alone"
        )
        if best is not None:
            text += f"; largest S1-alone margin with the paper's structure {best.s1_margin:.3g}"
        return text


def _screen(grasp: Grasp, name: str) -> tuple[tuple[int, ...], str, float]:
    from ..engine import CaseModel

    st = grasp.internal_forces().ranks()
    struct = tuple(int(st[k]) for k in ("c", "rank_G", "h", "e", "p"))
    r = CaseModel.of(grasp).evaluate([1], ())[0]
    return struct, r["closure"], float(r["margin"])


@lru_cache(maxsize=4)
def contact_enumeration(name: str = "ashtray", limbs: tuple | None = None) -> ContactEnumeration:
    """Screen every choice of the contact limbs of layout ``name`` (module doc).

    For each combination of :data:`ENUMERATED` [name] limbs among ``limbs`` (default
    :data:`ENUM_LIMBS`) and each posture / thumb / CG rule of the rule-based family (posture
    ``q_mean + S[:, :k] (alpha sigma_fit)``, sigma_fit the activations of
    ``fit_layout(SPECS[name])``; centre by :func:`cg_by_rule` over the combination's limbs):
    the structure (c, rank G, h, e, p) with all synergies and force closure with S1 alone
    (Table 4 data, nearest-point contacts). Cached per process; the full screen of the ashtray
    is shipped (:mod:`.screen`).
    """
    return run_enumeration(name, limbs)


def run_enumeration(name: str = "ashtray", limbs: tuple | None = None, progress=None):
    """:func:`contact_enumeration`, uncached, calling ``progress(k)`` as rows are screened."""
    if name not in ENUMERATED:
        raise InputError(
            f"contact enumeration: expected one of {', '.join(ENUMERATED)}, got {name!r}"
        )
    limbs = ENUM_LIMBS if limbs is None else tuple(tuple(x) for x in limbs)
    screen = _row_screener(name)
    rows = []
    for combo in limb_combinations(limbs, ENUMERATED[name]):
        for alpha in ALPHAS:
            for thumb in THUMBS:
                for rule in CG_RULES:
                    rows.append(screen(combo, alpha, thumb, rule))
        if progress is not None:
            progress(len(ALPHAS) * len(THUMBS) * len(CG_RULES))
    return ContactEnumeration(name, limbs, ENUMERATED[name], tuple(rows))


def _row_screener(name: str):
    spec = SPECS[name]
    base = fit_layout(spec)
    template = _template(name)
    basis = santello_synergies()
    ctype = template.contact_types[0]

    def screen(combo, alpha, thumb, rule) -> EnumerationRow:
        contacts = tuple(ContactSpec(f, link, ctype) for f, link in combo)
        sigma0 = alpha * base.sigma0
        x = basis.q_mean + basis.S[:, : len(sigma0)] @ sigma0
        hand = _hand(spec.hand_variant, thumb)
        p_PE = cg_by_rule(hand, x, combo, rule)
        g = replace(template, hand=hand, posture=x, p_PE=p_PE, contacts=contacts)
        struct, status, margin = _screen(g, name)
        return EnumerationRow(
            combo, alpha, thumb, rule, tuple(map(float, p_PE)), struct, status, margin
        )

    return screen


def _template(name: str) -> Grasp:
    """A grasp with the layout's nominal data (Table 4), whatever the shipped limbs."""
    return _candidate(
        SPECS[name],
        "",
        "rule",
        np.zeros(SPECS[name].n_synergies),
        np.asarray(SPECS[name].p_PE0),
        "syngrasp",
        "",
        0.01,
        "",
    ).grasp


def first_qualifying(name: str = "ashtray") -> tuple[EnumerationRow | None, int]:
    """The enumeration row the criterion picks, found without the full screen: the rows are
    scanned by increasing ||sigma_0|| (alpha ascending), each alpha in listing order
    (combination, thumb, CG rule), up to the first with the paper's structure and S1 alone
    force-closure; that row is the criterion's choice among the enumeration's rows. Returns it
    (None if none) and the number of rows screened."""
    screen = _row_screener(name)
    want = tuple(PAPER_STRUCTURE[name].values())
    n = 0
    for alpha in ALPHAS:
        for combo in limb_combinations(ENUM_LIMBS, ENUMERATED[name]):
            for thumb in THUMBS:
                for rule in CG_RULES:
                    r = screen(combo, alpha, thumb, rule)
                    n += 1
                    if r.structure == want and r.s1_closure == "force_closure":
                        return r, n
    return None, n


@lru_cache(maxsize=8)
def _hand(variant: str, thumb: str):
    return paradigmatic_hand(variant, thumb)


def enumeration_candidate(row: EnumerationRow, name: str = "ashtray") -> Candidate:
    """The full :class:`Candidate` (grasp file, metrics) of an enumeration row."""
    spec = replace(SPECS[name], contacts=row.limbs, description=_limbs_description(name, row.limbs))
    base = fit_layout(SPECS[name])
    sigma0 = row.alpha * base.sigma0
    probe = _candidate(spec, "", "rule", sigma0, row.p_PE, row.thumb, "", 0.01, "")
    radius = float(
        np.mean([np.linalg.norm(c.p_PC - probe.p_PE) for c in probe.grasp.resolved_contacts])
    )
    note = _rule_note(spec, row.alpha, row.rule, row.thumb, radius)
    c = _candidate(
        spec,
        row.label,
        "enumerated",
        sigma0,
        row.p_PE,
        row.thumb,
        note,
        radius,
        "mean contact distance",
    )
    return replace(
        c,
        metrics={**candidate_metrics(c.grasp, name), "sigma_norm": float(np.linalg.norm(c.sigma0))},
    )


def _limbs_description(name: str, limbs) -> str:
    parts = ", ".join(f"{f} link {link}" for f, link in limbs)
    return (
        f"Power grasp of an ashtray by six limbs ({parts}; links 2, 3, 4 = proximal, middle, "
        "distal limb); reconstruction of the paper's Section 5.4 layout, limbs chosen by the "
        "contact enumeration."
    )
