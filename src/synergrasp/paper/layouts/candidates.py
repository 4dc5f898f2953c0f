"""Candidate reconstructions of a layout (rule-based postures and CGs, geometric fits) and the
metrics the selection reads (:func:`layout_candidates`, :func:`candidate_metrics`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from ...errors import InputError
from ...hands.paradigmatic import paradigmatic_hand
from ...model.contacts import nearest_point_on_segment
from ...model.grasp import Grasp
from ...model.synergies import santello_synergies
from .files import LAYOUT_NAMES, file_text, grasp_from_file, layout_file
from .fit import SPECS, LayoutFit, LayoutSpec, ObjectShape, _limb_segments, fit_layout

#: Paper Sections 5.3 and 5.4: the structure every shipped layout must have.
PAPER_STRUCTURE = {
    "cherry": {"c": 9, "rank_G": 6, "h": 3, "e": 3, "p": 0},
    "ashtray": {"c": 18, "rank_G": 6, "h": 12, "e": 12, "p": 0},
}
#: Scalings alpha of the geometric fit's activations: sigma_0 = alpha * sigma_fit (0 = mean).
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Object-centre rules of the rule-based candidates (see :func:`cg_by_rule`).
CG_RULES = ("distal-point centroid", "contact-point centroid")
#: What each CG rule computes (for the fit notes).
RULE_TEXT = {
    "distal-point centroid": "the mean of the distal end points of the contact limbs",
    "contact-point centroid": "the point p equal to the mean of the contact limbs' points "
    "nearest to p, iterated from the distal-point centroid",
}
#: Thumb DH variants (see :func:`synergrasp.hands.paradigmatic.paradigmatic_hand`).
THUMBS = ("syngrasp", "table3")
#: Geometric-fit candidates: regularisation weights lam (m/rad) x object size scalings.
FIT_LAMS = (1e-3, 1e-2)
FIT_SCALES = (0.9, 1.0, 1.1)
#: The selection criterion (one claim of the paper per layout is used: S1-alone closure).
CRITERION = (
    "among the candidates with the paper's structure (c, rank G, h, e, p) for which S1 alone "
    "is force-closure, the one nearest Santello's mean posture (least ||sigma_0||_2); ties by "
    "the family's listing order (rule-based candidates first, alpha ascending, thumb syngrasp "
    "before table3, CG rule distal-point centroid before contact-point centroid). If no "
    "candidate qualifies, the geometric fit of the layout (fit_layout) is kept."
)


def cg_by_rule(hand, x, contacts, rule: str) -> np.ndarray:
    """Object centre p_PE (3,) (m, palm frame P) by a rule, for posture ``x`` (n,) rad.

    ``"distal-point centroid"``: the mean of the distal end points of the contact limbs.
    ``"contact-point centroid"``: the fixed point p = mean of the contact limbs' points nearest
    to p (the paper's contact rule), iterated from the distal-point centroid.
    """
    if rule not in CG_RULES:
        raise InputError(f"CG rule: expected one of {', '.join(CG_RULES)}, got {rule!r}")
    segs = _limb_segments(hand, x)
    p = np.mean([segs[k][1] for k in contacts], axis=0)
    if rule == "contact-point centroid":
        for _ in range(500):
            p_new = np.mean([nearest_point_on_segment(*segs[k], p)[0] for k in contacts], axis=0)
            done = np.linalg.norm(p_new - p) < 1e-13
            p = p_new
            if done:
                break
    return p


@dataclass(frozen=True, eq=False)
class Candidate:
    """One candidate reconstruction of a layout and what it gives.

    ``family``: "rule" (posture alpha * sigma_fit, CG by a rule) or "fit" (a geometric fit,
    :func:`fit_layout`); ``sigma0`` (k,) rad; ``p_PE`` (3,) m; ``grasp`` the Table 4 grasp;
    ``metrics``: structure ``c, rank_G, h, e, p``, ``s1_fc`` (S1 alone force-closure),
    ``single_fc`` (1-based synergies that alone are force-closure), ``first_fc_s`` (least s
    with S1..Ss force-closure, None if none), ``f2_s1`` (N, optimal ||f||_2 with S1 alone, NaN
    if not force-closure), ``sigma_norm`` (rad, ||sigma_0||_2), ``paper_structure`` (bool).
    """

    label: str
    family: str
    spec: LayoutSpec
    sigma0: np.ndarray
    p_PE: np.ndarray
    thumb: str
    note: str
    radius: float
    radius_note: str
    grasp: Grasp
    metrics: dict
    fit: LayoutFit | None = None

    def file(self, note: str | None = None):
        """The candidate's grasp file (:class:`~synergrasp.io.grasp_schema.GraspFile`); ``note``
        replaces its ``fit_note``."""
        return layout_file(
            self.spec,
            self.sigma0,
            self.p_PE,
            self.note if note is None else note,
            self.radius,
            None if self.thumb == "syngrasp" else self.thumb,
            None if self.fit is None else self.fit.delta,
            family_rule=self.fit is None,
        )

    def toml(self, note: str | None = None) -> str:
        """The candidate's grasp file as TOML text (written with tomli-w)."""
        return file_text(self.file(note), f"select_layout({self.spec.name!r})", self.radius_note)


def candidate_metrics(grasp: Grasp, layout: str) -> dict:
    """The quantities the candidate table records (see :class:`Candidate`)."""
    from ..engine import CaseModel

    fc = "force_closure"
    case = CaseModel.of(grasp)
    st = grasp.internal_forces().ranks()
    single = tuple(i for i in range(1, 16) if case.evaluate([i], ())[0]["closure"] == fc)
    first, f2 = None, math.nan
    for s in range(1, 16):
        r = case.evaluate(list(range(1, s + 1)), ("f2",) if s == 1 else ())[0]
        if s == 1 and r["closure"] == fc:
            f2 = float(r["value"])
        if r["closure"] == fc:
            first = s
            break
    struct = {k: int(st[k]) for k in ("c", "rank_G", "h", "e", "p")}
    return {
        **struct,
        "paper_structure": struct == PAPER_STRUCTURE[layout],
        "s1_fc": first == 1,
        "single_fc": single,
        "first_fc_s": first,
        "f2_s1": f2,
    }


def _rule_note(spec, alpha, rule, thumb, radius) -> str:
    return (
        f"Rule-based reconstruction (synergrasp.paper.layouts.select_layout('{spec.name}')): posture = "
        f"Santello mean posture plus {alpha:g} x the activations of the geometric fit "
        f"fit_layout('{spec.name}') (alpha = 0: the plain mean posture); object centre = the "
        f"{rule} ({RULE_TEXT[rule]}); thumb DH alphas: {thumb}; "
        "contacts by the paper's nearest-point rule. No object surface is modelled (the paper "
        f"does not model one); the drawing radius {radius * 1e3:.2f} mm is the mean distance "
        "from the centre to the contact points."
    )


def _candidate(spec, label, family, sigma0, p_PE, thumb, note, radius, radius_note, fit=None):
    c = Candidate(
        label,
        family,
        spec,
        np.asarray(sigma0, float),
        np.asarray(p_PE, float),
        thumb,
        note,
        radius,
        radius_note,
        cast(Grasp, None),  # replaced below, once c.file() can be written
        {},
        fit,
    )
    return replace(c, grasp=grasp_from_file(c.file()))


def rule_candidate(
    name: str, alpha: float, thumb: str, rule: str, base: LayoutFit | None = None
) -> Candidate:
    """The rule-based candidate of layout ``name``: posture ``q_mean + S[:, :k] (alpha
    sigma_fit)`` (``sigma_fit``: the activations of ``base``, default ``fit_layout(SPECS[name])``),
    thumb DH variant ``thumb``, centre by :func:`cg_by_rule` (``rule``), nearest-rule contacts.
    Its metrics are left empty (see :func:`layout_candidates`)."""
    spec = SPECS[name]
    base = fit_layout(spec) if base is None else base
    sigma0 = alpha * base.sigma0
    hand = paradigmatic_hand(spec.hand_variant, thumb)
    basis = santello_synergies()
    x = basis.q_mean + basis.S[:, : len(sigma0)] @ sigma0
    p_PE = cg_by_rule(hand, x, spec.contacts, rule)
    probe = _candidate(spec, "", "rule", sigma0, p_PE, thumb, "", 0.01, "")
    radius = float(np.mean([np.linalg.norm(c.p_PC - p_PE) for c in probe.grasp.resolved_contacts]))
    note = _rule_note(spec, alpha, rule, thumb, radius)
    label = f"alpha = {alpha:g}, thumb {thumb}, CG = {rule}"
    return _candidate(
        spec, label, "rule", sigma0, p_PE, thumb, note, radius, "mean contact distance"
    )


def _scaled_shape(shape: ObjectShape, k: float) -> ObjectShape:
    return ObjectShape(shape.kind, shape.a * k, None if shape.b is None else shape.b * k)


def layout_candidates(name: str) -> list[Candidate]:
    """The candidate family of layout ``name``, in listing order, each with its metrics.

    Rule-based: for each alpha in :data:`ALPHAS`, thumb in :data:`THUMBS` and CG rule in
    :data:`CG_RULES`, posture ``q_mean + S[:, :k] (alpha sigma_fit)`` (sigma_fit: the
    activations of ``fit_layout(SPECS[name])``) and the centre by :func:`cg_by_rule`.
    Geometric fits: :func:`fit_layout` with lam in :data:`FIT_LAMS` and the object scaled by
    :data:`FIT_SCALES` (lam = 1e-3, scale 1 is the layout's own fit).
    """
    if name not in SPECS:
        raise InputError(f"layout: expected one of {', '.join(LAYOUT_NAMES)}, got {name!r}")
    spec = SPECS[name]
    base = fit_layout(spec)
    out = []
    for alpha in ALPHAS:
        for thumb in THUMBS:
            for rule in CG_RULES:
                out.append(rule_candidate(name, alpha, thumb, rule, base))
    for lam in FIT_LAMS:
        for k in FIT_SCALES:
            fs = replace(spec, lam=lam, shape=_scaled_shape(spec.shape, k))
            fit = base if (lam, k) == (spec.lam, 1.0) else fit_layout(fs)
            label = f"geometric fit, lam = {lam:g} m/rad, {fs.shape.describe()}"
            out.append(
                _candidate(
                    fs,
                    label,
                    "fit",
                    fit.sigma0,
                    fit.p_PE,
                    "syngrasp",
                    fit.fit_note(),
                    fs.shape.a,
                    fs.shape.describe(),
                    fit,
                )
            )
    return [
        replace(
            c,
            metrics={
                **candidate_metrics(c.grasp, name),
                "sigma_norm": float(np.linalg.norm(c.sigma0)),
            },
        )
        for c in out
    ]
