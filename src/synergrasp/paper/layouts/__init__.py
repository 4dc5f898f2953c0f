"""The paper's two case-study grasps (Section 5.2), reconstructed: the cherry and the ashtray.

The paper builds each grasp from the mean posture Santello's subjects used when miming the grasp
of that object, a "reasonable" object centre CG placed by hand, and the limbs in contact; on each
contact limb the contact point is the limb's point nearest to CG and the normal points from it
to CG. It models no object surface. The per-object postures, CG positions and link lengths were
never published, so **these layouts are reconstructions**. Each shipped layout is chosen from a
small family of candidates by one disclosed criterion (:func:`select_layout`).

Candidate family (:func:`layout_candidates`)
--------------------------------------------
*Rule-based* (20 per layout): posture ``x = q_mean + S[:, :k] (alpha sigma_fit)``, with
``sigma_fit`` the activations of the layout's geometric fit (below) and ``alpha`` in
:data:`ALPHAS` = 0, 0.25, 0.5, 0.75, 1 (alpha = 0: Santello's plain mean posture, the closest
stand-in for a per-object mean posture); thumb DH alphas "syngrasp" or "table3"
(:data:`THUMBS`); CG by a rule (:func:`cg_by_rule`): the centroid of the contact limbs' distal
end points, or the contact-point centroid (the fixed point p = mean of the limbs' points
nearest to p). No object surface; contacts by the nearest-point rule.

*Geometric fits* (6 per layout, :func:`fit_layout`): lam in :data:`FIT_LAMS` = 1e-3, 1e-2 m/rad
and the object scaled by :data:`FIT_SCALES` = 0.9, 1, 1.1.

*Contact enumeration* (ashtray only, :func:`contact_enumeration`): the paper does not state
which six limbs touch the ashtray (its Fig. 4b only), so the family is widened along that axis
(:data:`ENUM_RULE`): every combination of 6 of the 15 proximal, middle and distal limbs
(links 2, 3, 4; :data:`ENUM_LIMBS`) in which all five fingers, thumb included, touch (a
five-finger power grasp: one finger touches with two limbs; :func:`limb_combinations`,
5 x C(3, 2) x 3^4 = 1215 combinations), each with the 20 rule-based posture / thumb / CG rules
above (sigma_fit stays the activations of the geometric fit; the CG rules use the
combination's limbs): 24300 candidates, listed by combination (itertools order), alpha, thumb,
CG rule. The selection does not need the full screen: ||sigma_0|| grows with alpha, so
:func:`first_qualifying` screens the rows by alpha ascending, each alpha in listing order, up
to the first meeting the criterion, which is then the criterion's choice among the
enumeration's rows; it is built in full (:func:`enumeration_candidate`) and joins the family
after the 26 candidates above. The full screen (a few minutes) is shipped and checked
(:mod:`.screen`); ``python -m synergrasp.paper.layouts --enumerate`` runs it again and rewrites it.

For each candidate :func:`candidate_metrics` records the structure (c, rank G, h, e, p), whether
S1 alone is force-closure, the single synergies that are, the least s with S1..Ss force-closure
and ||f||_2 at s = 1 (Table 4 nominal data).

Selection criterion (:data:`CRITERION`)
---------------------------------------
Among the candidates with the paper's structure (cherry c = 9, rank G = 6, h = e = 3, p = 0;
ashtray c = 18, rank G = 6, h = e = 12, p = 0) for which S1 alone is force-closure, the one
nearest Santello's mean posture (least ||sigma_0||_2), ties by listing order. This uses ONE of
the paper's result claims per layout (S1-alone closure); the report marks it as used for the
selection, not as evidence, and every other claim stays a test. If no candidate qualifies, the
layout's own geometric fit is kept.

Results: generated, never written by hand: ``python -m synergrasp.paper.layouts`` prints the
candidate tables, the selections and the contact enumeration's summary (:func:`results_log`);
the report shows the same tables.

Geometric fit (:func:`fit_layout`)
----------------------------------
Unknowns: the activations ``sigma_0`` (k,) of the first k Santello synergies (rad), optional
per-coordinate adjustments ``delta`` (rad), and the object centre ``p_PE`` (3,) (m). The posture
is ``x = q_mean + S[:, :k] sigma_0 + delta`` (Santello's mean posture plus synergies), exactly
what a grasp file's ``[posture]`` table (``base = "synergy_mean"``, ``synergies``, ``adjust``)
expresses. The object is a shape around ``p_PE`` (:class:`ObjectShape`: a sphere of radius R, or
an oblate spheroid with semi-axes a, a, b and its short axis along the palm normal z_P), whose
surface residual ``g(d)`` (m) is ``|d| - R`` for the sphere and
``a (sqrt((d_x^2 + d_y^2)/a^2 + d_z^2/b^2) - 1)`` for the spheroid (``d`` = point - centre, in
P). ``scipy.optimize.least_squares`` (trust-region reflective, 2-point differences,
``xtol = ftol = gtol = 1e-12``, start ``sigma_0 = 0``, ``delta = 0``, ``p_PE`` = the spec's
guess) minimises the sum of squares of:

1. *touch*: ``g(p_i - p_PE)`` for each contact limb i, with ``p_i`` the limb point nearest to
   ``p_PE`` (the paper's rule): the contact point lies on the object surface;
2. *pad*: ``0.01 m * max(0, t_pad - t_i)``, ``t_i`` in [0, 1] the position of ``p_i`` along its
   limb: the contact is on the distal part of the limb, not at its proximal joint;
3. *no penetration*: ``10 * min(0, g(q - p_PE))`` at 6 points q evenly along every other limb
   of the hand (links 2..4 of every finger);
4. *palm*: for the spheroid, ``10 * max(0, p_PE,z + b)``: the object stays on the palm side
   of the palm plane z_P = 0;
5. *regularisation*: ``lam * sigma_0`` and ``lam * delta`` (lam in m/rad), keeping the
   posture near Santello's mean.

The cherry's fit (sphere R = 11 mm, S1..S3; the shipped layout before the selection, now an
alternative in the report's reconstruction-sensitivity study) moves S1 by about -1 rad to close
the hand on the sphere, and S1 alone is then not force-closure; the ashtray's (spheroid
45 x 45 x 15 mm, S1..S4, residuals within 0.033 mm) was the shipped ashtray before the
contact enumeration; it stays in the family (S1 alone not force-closure with it).

The selected layout is written to ``synergrasp/data/grasps/<name>.toml`` (a
:class:`~synergrasp.io.grasp_schema.GraspFile` model dumped with ``tomli-w``); each file's
``posture.fit_note`` records the criterion, the family summary, the chosen candidate and its
procedure, and a test re-runs the selection and compares it with the shipped file.
"""

from __future__ import annotations

from .candidates import (
    ALPHAS,
    CG_RULES,
    CRITERION,
    FIT_LAMS,
    FIT_SCALES,
    PAPER_STRUCTURE,
    RULE_TEXT,
    THUMBS,
    Candidate,
    candidate_metrics,
    cg_by_rule,
    layout_candidates,
    rule_candidate,
)
from .enumeration import (
    ENUM_LIMBS,
    ENUM_RULE,
    ENUMERATED,
    FINGERS,
    ContactEnumeration,
    EnumerationRow,
    _row_screener,  # noqa: F401 (the tests screen rows one by one)
    contact_enumeration,
    enumeration_candidate,
    first_qualifying,
    limb_combinations,
    run_enumeration,
)
from .files import (
    LAYOUT_NAMES,
    file_text,
    grasp_from_file,
    grasp_from_fit,
    layout_file,
    layout_path,
    layout_structure,
    layout_toml,
    load_layout,
)
from .fit import (
    ASHTRAY,
    CHERRY,
    SPECS,
    LayoutFit,
    LayoutSpec,
    ObjectShape,
    fit_ashtray,
    fit_cherry,
    fit_layout,
)
from .screen import (
    SCREEN_CHECK,
    check_screen,
    enumeration_from_frame,
    screen_frame,
    screen_path,
    shipped_enumeration,
    write_screen,
)
from .selection import LayoutSelection, results_log, select_layout, write_layout_files

__all__ = [
    "ALPHAS",
    "ASHTRAY",
    "CG_RULES",
    "CHERRY",
    "CRITERION",
    "ENUMERATED",
    "ENUM_LIMBS",
    "ENUM_RULE",
    "FINGERS",
    "FIT_LAMS",
    "FIT_SCALES",
    "LAYOUT_NAMES",
    "PAPER_STRUCTURE",
    "RULE_TEXT",
    "SCREEN_CHECK",
    "SPECS",
    "THUMBS",
    "Candidate",
    "ContactEnumeration",
    "EnumerationRow",
    "LayoutFit",
    "LayoutSelection",
    "LayoutSpec",
    "ObjectShape",
    "candidate_metrics",
    "cg_by_rule",
    "check_screen",
    "contact_enumeration",
    "enumeration_candidate",
    "enumeration_from_frame",
    "file_text",
    "first_qualifying",
    "fit_ashtray",
    "fit_cherry",
    "fit_layout",
    "grasp_from_file",
    "grasp_from_fit",
    "layout_candidates",
    "layout_file",
    "layout_path",
    "layout_structure",
    "layout_toml",
    "limb_combinations",
    "load_layout",
    "results_log",
    "rule_candidate",
    "run_enumeration",
    "screen_frame",
    "screen_path",
    "select_layout",
    "shipped_enumeration",
    "write_layout_files",
    "write_screen",
]
