"""The reconstructed case-study layouts: structure, candidates, selection and the shipped files."""

import itertools
import math
import tomllib

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.hands.paradigmatic import paradigmatic_hand
from synergrasp.io.grasp_file import load_grasp_file
from synergrasp.model.subspaces import internal_force_map
from synergrasp.model.synergies import santello_synergies
from synergrasp.paper.layouts import (
    CG_RULES,
    LAYOUT_NAMES,
    PAPER_STRUCTURE,
    SPECS,
    ObjectShape,
    cg_by_rule,
    fit_ashtray,
    fit_cherry,
    grasp_from_fit,
    layout_candidates,
    layout_path,
    layout_structure,
    load_layout,
    select_layout,
)
from tests._cvx_reference import cvx_gfo, cvx_margin


@pytest.fixture(scope="module")
def fits():
    return {"cherry": fit_cherry(), "ashtray": fit_ashtray()}


@pytest.fixture(scope="module")
def selections():
    return {name: select_layout(name) for name in LAYOUT_NAMES}


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_structure_matches_paper(name):
    r = layout_structure(load_layout(name))
    assert {k: r[k] for k in PAPER_STRUCTURE[name]} == PAPER_STRUCTURE[name]
    assert r["n"] == 15 and r["s"] == 15 and r["e_s"] == r["e"] and r["p_s"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_shipped_file_is_the_selection(name, selections):
    sel = selections[name]
    shipped = load_grasp_file(layout_path(name))
    rebuilt = tomllib.loads(sel.text)
    # to 1e-6 rad and 0.1 micrometre: the selection is re-run here, possibly on other floating point
    np.testing.assert_allclose(
        shipped.posture.synergies, rebuilt["posture"]["synergies"], atol=1e-6
    )
    np.testing.assert_allclose(shipped.object.centre, rebuilt["object"]["centre"], atol=1e-7)
    np.testing.assert_allclose(shipped.posture.synergies, sel.chosen.sigma0, atol=1e-6)
    assert shipped.hand.thumb == rebuilt["hand"].get("thumb")
    assert dict(shipped.posture.adjust) == pytest.approx(rebuilt["posture"].get("adjust", {}))
    # the note: criterion, family summary and the chosen candidate exactly; its procedure up to
    # the numbers it reached
    note, ref = shipped.posture.fit_note, rebuilt["posture"]["fit_note"]
    head = ref.split("Procedure of the chosen candidate:")[0]
    assert head.startswith(
        "Selected by synergrasp.paper.layouts.select_layout"
    ) and note.startswith(head)
    for stop in ("Residuals reached", "the drawing radius"):
        if stop in ref:
            assert note.startswith(ref.split(stop)[0])
    # every contact by the paper's nearest-point rule
    assert all(c.point is None for c in shipped.contacts)
    assert [(c.finger, c.link) for c in shipped.contacts] == list(sel.chosen.spec.contacts)
    np.testing.assert_allclose(load_layout(name).posture, sel.chosen.grasp.posture, atol=1e-6)


@pytest.mark.slow
def test_the_selections(selections):
    """Cherry: the criterion is met, by the plain Santello mean posture with the CG at the
    fingertips' centroid. Ashtray: no candidate of the 26 meets it; the contact enumeration's
    first qualifying candidate (the plain mean posture, other limbs) is chosen."""
    cherry, ashtray = selections["cherry"], selections["ashtray"]
    c = cherry.chosen
    assert cherry.criterion_met and c.family == "rule" and c.thumb == "syngrasp"
    assert np.all(c.sigma0 == 0.0)
    np.testing.assert_allclose(c.grasp.posture, santello_synergies().q_mean, atol=0)
    # the centre is the mean of the distal end points of the three distal limbs
    from synergrasp.model.kinematics import limb_segment

    hand = c.grasp.hand
    frames = hand.finger_frames(c.grasp.posture)
    ends = [limb_segment(hand.finger(f), frames[f], 4)[1] for f in ("thumb", "index", "middle")]
    np.testing.assert_allclose(c.p_PE, np.mean(ends, axis=0), atol=1e-12)
    np.testing.assert_allclose(load_layout("cherry").p_PE, c.p_PE, atol=1e-9)
    assert cherry.screened is None and len(cherry.candidates) == 26
    a = ashtray.chosen
    assert ashtray.criterion_met and a.family == "enumerated" and ashtray.index == 26
    assert not any(
        k.metrics["paper_structure"] and k.metrics["s1_fc"] for k in ashtray.candidates[:26]
    )
    assert a.spec.contacts == (
        ("thumb", 2),
        ("thumb", 3),
        ("index", 3),
        ("middle", 3),
        ("ring", 2),
        ("little", 4),
    )
    assert np.all(a.sigma0 == 0.0) and a.thumb == "syngrasp"
    # CG = the contact-point centroid: the mean of the nearest-rule contact points is the centre
    g = load_layout("ashtray")
    np.testing.assert_allclose(
        np.mean([k.p_PC for k in g.resolved_contacts], axis=0), g.p_PE, atol=1e-12
    )
    assert a.metrics["single_fc"] == (1,) and a.metrics["first_fc_s"] == 1
    assert ashtray.screened == 154


@pytest.mark.slow
@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_selection_follows_the_criterion(name, selections):
    sel = selections[name]
    ok = [
        i
        for i, k in enumerate(sel.candidates)
        if k.metrics["paper_structure"] and k.metrics["s1_fc"]
    ]
    if ok:
        best = min(sel.candidates[i].metrics["sigma_norm"] for i in ok)
        assert sel.index == min(i for i in ok if sel.candidates[i].metrics["sigma_norm"] <= best)
    for k in sel.candidates:
        assert k.metrics["sigma_norm"] == pytest.approx(float(np.linalg.norm(k.sigma0)), abs=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_candidate_closure_cross_checked_with_ecos(name, selections):
    """Every candidate's structure and S1-alone closure re-decided independently: ranks by SVD
    of G and F S, closure by ECOS on the margin program over F S1 (no shared code with the
    Clarabel path); the cherry's ||f||_2 at s = 1 re-solved with ECOS."""
    for k in selections[name].candidates:
        g = k.grasp
        sv = np.linalg.svd(g.G, compute_uv=False)
        assert int(np.sum(sv > 1e-9 * sv[0])) == k.metrics["rank_G"]
        F = internal_force_map(g.G, g.J, g.K)
        sv = np.linalg.svd(F @ g.S_full, compute_uv=False)
        assert int(np.sum(sv > 1e-9 * sv[0])) == k.metrics["e"]
        st, t = cvx_margin(F @ g.S_full[:, :1], g.contact_types, g.mu, g.mu_t)
        fc = st.startswith("optimal") and t > 1e-6
        assert fc == k.metrics["s1_fc"], k.label
        if fc:
            m = g.internal_forces(first=1)
            _, val, _ = cvx_gfo(
                m.E_s, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, math.inf, "f2"
            )
            assert k.metrics["f2_s1"] == pytest.approx(val, rel=1e-5)
        else:
            assert math.isnan(k.metrics["f2_s1"])
    if name == "cherry":
        # the shipped cherry: S1 alone force-closure, ||f||_2 = 0.289 N (paper 0.284 N)
        assert selections[name].chosen.metrics["f2_s1"] == pytest.approx(0.2892, abs=5e-4)


def test_cg_rules(fits):
    spec = SPECS["cherry"]
    hand = paradigmatic_hand()
    x = fits["cherry"].posture  # a closed hand: some nearest points are not the fingertips
    p = cg_by_rule(hand, x, spec.contacts, "contact-point centroid")
    # a fixed point: the mean of the nearest-rule contact points of a grasp centred at p is p
    from dataclasses import replace

    g = replace(load_layout("cherry"), posture=x, p_PE=p)
    np.testing.assert_allclose(
        np.mean([c.p_PC for c in g.resolved_contacts], axis=0), p, atol=1e-12
    )
    q = cg_by_rule(hand, x, spec.contacts, "distal-point centroid")
    assert np.linalg.norm(q - p) > 5e-4  # the two rules differ here (by about 1 mm)
    with pytest.raises(InputError, match=r"CG rule: expected one of distal-point centroid, "):
        cg_by_rule(hand, x, spec.contacts, "centre of mass")
    with pytest.raises(InputError, match="layout: expected one of cherry, ashtray, got 'mug'"):
        layout_candidates("mug")
    assert len(CG_RULES) == 2


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_fit_touches_and_does_not_penetrate(name, fits):
    fit = fits[name]
    spec = SPECS[name]
    assert fit.success
    assert np.max(np.abs(fit.touch)) < 1e-4  # every contact limb within 0.1 mm of the surface
    assert fit.penetration < 1e-5
    assert np.all(fit.t >= spec.t_pad - 1e-6)
    # independent recomputation: the nearest-rule contact points lie on the object's surface
    grasp = grasp_from_fit(fit)
    for c in grasp.resolved_contacts:
        assert abs(spec.shape.residual(c.p_PC - grasp.p_PE)) < 1e-4
        # the normal points from the contact to the centre
        d = grasp.p_PE - c.p_PC
        np.testing.assert_allclose(c.normal, d / np.linalg.norm(d), atol=1e-12)


def test_layouts_carry_table4_nominal_data():
    for name in LAYOUT_NAMES:
        g = load_layout(name)
        assert (g.mu, g.f_min, g.k_stru, g.k_ss) == (1.0, 0.1, 1000.0, 0.1)
        assert np.all(g.w_E == 0.0)
        assert all(t.value == "hard_finger" for t in g.contact_types)


def test_object_shape_residuals():
    s = ObjectShape("sphere", 0.01)
    assert s.residual(np.array([0.0, 0.02, 0.0])) == pytest.approx(0.01)
    e = ObjectShape("spheroid", 0.04, 0.01)
    assert e.residual(np.array([0.04, 0.0, 0.0])) == pytest.approx(0.0, abs=1e-15)
    assert e.residual(np.array([0.0, 0.0, 0.01])) == pytest.approx(0.0, abs=1e-15)
    assert e.residual(np.array([0.0, 0.0, 0.005])) < 0.0
    with pytest.raises(InputError, match=r"spheroid: expected 0 < b <= a, got a = 0.01, b = 0.02"):
        ObjectShape("spheroid", 0.01, 0.02)
    with pytest.raises(InputError, match="shape kind: expected 'sphere' or 'spheroid'"):
        ObjectShape("cube", 0.01)
    with pytest.raises(InputError, match="layout: expected one of cherry, ashtray, got 'mug'"):
        layout_path("mug")


@pytest.mark.slow
def test_the_ashtray_geometric_fit_is_a_candidate(fits, selections):
    """The ashtray's geometric fit (the shipped layout before the contact enumeration) stays in
    the family, built from the same grasp file, and S1 alone is not force-closure with it."""
    k = next(
        k
        for k in selections["ashtray"].candidates
        if k.fit is not None and k.spec == SPECS["ashtray"]
    )
    g1 = grasp_from_fit(fits["ashtray"])
    np.testing.assert_allclose(g1.posture, k.grasp.posture, atol=1e-12)
    np.testing.assert_allclose(g1.G, k.grasp.G, atol=1e-12)
    assert k.metrics["paper_structure"] and not k.metrics["s1_fc"]


def test_reconstruction_sensitivity_rows():
    from synergrasp.paper.studies import CaseModel, reconstruction_sensitivity

    df = reconstruction_sensitivity(
        "cherry", [("shipped", "shipped"), ("geometric fit", SPECS["cherry"])]
    )
    for row, grasp in zip(
        df.itertuples(), (load_layout("cherry"), grasp_from_fit(fit_cherry())), strict=True
    ):
        case = CaseModel.of(grasp)
        fc = [i for i in range(1, 16) if case.evaluate([i], ())[0]["closure"] == "force_closure"]
        assert row.single_fc == (",".join(f"S{i}" for i in fc) or "none")
        first = next(
            s
            for s in range(1, 16)
            if case.evaluate(list(range(1, s + 1)), ())[0]["closure"] == "force_closure"
        )
        assert row.first_fc_s == first
        assert (row.c, row.rank_G, row.h, row.e, row.p) == (9, 6, 3, 3, 0)
    assert df.iloc[0]["first_fc_s"] == 1 and math.isnan(df.iloc[0]["touch_mm"])
    assert df.iloc[1]["first_fc_s"] == 2 and df.iloc[1]["touch_mm"] < 0.1


def test_limb_combinations_rule():
    """Every 6 of the 15 proximal/middle/distal limbs with all five fingers touching: a brute
    recount (one finger touches twice: 5 fingers x C(3, 2) pairs x 3^4 single limbs)."""
    from synergrasp.paper.layouts import ENUM_LIMBS, limb_combinations

    combos = limb_combinations()
    assert len(ENUM_LIMBS) == 15 and {k for _, k in ENUM_LIMBS} == {2, 3, 4}
    assert len(combos) == 5 * math.comb(3, 2) * 3**4 == 1215
    brute = [
        c
        for c in itertools.product([0, 1], repeat=15)
        if sum(c) == 6 and all(any(c[3 * f : 3 * f + 3]) for f in range(5))
    ]
    assert len(brute) == 1215
    assert len(set(combos)) == 1215 and all(len(set(c)) == 6 for c in combos)
    assert combos == sorted(combos, key=lambda c: [ENUM_LIMBS.index(x) for x in c])


@pytest.mark.slow
def test_contact_enumeration_small_and_consistent(selections):
    """contact_enumeration on a 7-limb set (the geometric fit's limbs plus little3): its rows for
    the fit's limbs agree with the rule-based candidates (built from grasp files), row by row."""
    from synergrasp.paper.layouts import contact_enumeration

    limbs = (*SPECS["ashtray"].contacts, ("little", 3))
    e = contact_enumeration("ashtray", limbs)
    assert e.n_combinations == 4 and len(e.rows) == 80  # drop one of middle3/4, little3/4
    rows = [r for r in e.rows if r.limbs == SPECS["ashtray"].contacts]
    rule = [k for k in selections["ashtray"].candidates if k.family == "rule"]
    assert len(rows) == len(rule) == 20
    for r, k in zip(rows, rule, strict=True):
        assert k.label == f"alpha = {r.alpha:g}, thumb {r.thumb}, CG = {r.rule}"
        np.testing.assert_allclose(r.p_PE, k.p_PE, atol=1e-12)
        assert r.structure == tuple(k.metrics[x] for x in ("c", "rank_G", "h", "e", "p"))
        assert (r.s1_closure == "force_closure") == k.metrics["s1_fc"]
    assert e.qualifying() == [r for r in e.paper_structure() if r.s1_closure == "force_closure"]
    with pytest.raises(InputError, match="contact enumeration: expected one of ashtray, got 'ch"):
        contact_enumeration("cherry")


@pytest.mark.slow
def test_first_qualifying_scan_cross_checked_with_ecos(selections):
    """The scan behind the ashtray's choice: the rows screened before the chosen one (alpha = 0,
    listing order) all fail the criterion, the chosen one meets it; a seeded sample of the
    earlier rows and the chosen row re-decided by SVD ranks and ECOS on the margin program."""
    from synergrasp.paper.layouts import (
        CG_RULES,
        ENUM_LIMBS,
        THUMBS,
        _row_screener,
        enumeration_candidate,
        limb_combinations,
    )

    screen = _row_screener("ashtray")
    order = [(c, t, r) for c in limb_combinations(ENUM_LIMBS) for t in THUMBS for r in CG_RULES]
    n = selections["ashtray"].screened
    chosen = selections["ashtray"].chosen
    assert order[n - 1][0] == chosen.spec.contacts
    rng = np.random.default_rng(4)
    picks = sorted(rng.choice(n - 1, 8, replace=False)) + [n - 1]
    for i in picks:
        r = screen(order[i][0], 0.0, order[i][1], order[i][2])
        meets = r.structure == (18, 6, 12, 12, 0) and r.s1_closure == "force_closure"
        assert meets == (i == n - 1)
        g = enumeration_candidate(r).grasp
        F = internal_force_map(g.G, g.J, g.K)
        sv = np.linalg.svd(F @ g.S_full, compute_uv=False)
        assert int(np.sum(sv > 1e-9 * sv[0])) == r.structure[3]
        st, t = cvx_margin(F @ g.S_full[:, :1], g.contact_types, g.mu, g.mu_t)
        assert st.startswith("optimal") and t == pytest.approx(r.s1_margin, abs=1e-6)
        assert (t > 1e-6) == (r.s1_closure == "force_closure")
    # the screen of the chosen row equals the full candidate's metrics
    assert chosen.metrics["s1_fc"] and chosen.metrics["paper_structure"]


@pytest.mark.slow
def test_contact_enumeration_table_small():
    """The report's enumeration table on the 7-limb set: counts equal a recount of the rows,
    rows by decreasing margin, each re-analysed in full."""
    from synergrasp.paper.layouts import contact_enumeration
    from synergrasp.paper.studies import contact_enumeration_table

    limbs = (*SPECS["ashtray"].contacts, ("little", 3))
    e = contact_enumeration("ashtray", limbs)
    df = contact_enumeration_table("ashtray", top=3, limbs=limbs)
    ps = e.paper_structure()
    assert len(df) == min(3, len(ps)) > 0
    assert (df["n_candidates"] == 80).all() and (df["n_paper_structure"] == len(ps)).all()
    assert (df["n_s1_fc"] == len(e.qualifying())).all()
    assert list(df["s1_margin"]) == sorted((r.s1_margin for r in ps), reverse=True)[: len(df)]
    assert df["s1_margin"].iloc[0] == e.best_margin().s1_margin
    assert set(df["limbs"]) <= {" ".join(f"{f}{k}" for f, k in r.limbs) for r in ps}


def test_shipped_screen_is_the_full_enumeration():
    """The shipped screen of the full contact enumeration: every candidate of the family in
    listing order; a seeded sample re-screened agrees (check_screen); the first qualifying row
    by alpha, then listing order, is the one the independent scan (first_qualifying) finds; a
    tampered row is refused with the row named."""
    import pandas as pd

    from synergrasp.errors import ModelError
    from synergrasp.paper.layouts import (
        check_screen,
        enumeration_from_frame,
        first_qualifying,
        screen_frame,
        screen_path,
        shipped_enumeration,
    )

    e = shipped_enumeration("ashtray")
    assert len(e.rows) == 1215 * 20 and e.n_combinations == 1215
    df = check_screen(e, n=25, seed=101)
    assert len(df) == 25 and df["agree"].all()
    q = e.qualifying()
    first = min(q, key=lambda r: (r.alpha, e.rows.index(r)))
    row, n = first_qualifying("ashtray")
    assert row == first
    assert n == sum(1 for r in e.rows[: e.rows.index(first) + 1] if r.alpha == first.alpha)
    # a stale or edited screen is refused
    bad = pd.read_parquet(screen_path("ashtray"))
    i = int(df["index"].iloc[3])
    bad.loc[i, "s1_margin"] += 1e-3
    with pytest.raises(ModelError, match=f"row {i} "):  # the same seed re-screens row i
        check_screen(enumeration_from_frame(bad), n=25, seed=101)
    with pytest.raises(ModelError, match="listing order"):
        enumeration_from_frame(bad.iloc[::-1].reset_index(drop=True))
    assert screen_frame(e).equals(pd.read_parquet(screen_path("ashtray")))


def test_results_log_is_generated_from_the_selection(selections):
    """The results log (python -m synergrasp.paper.layouts) is computed, not written: every
    candidate's line, the chosen one starred, and the enumeration's counts of the shipped screen."""
    from synergrasp.paper.layouts import results_log, shipped_enumeration

    log = results_log(selections)
    for name, sel in selections.items():
        lines = [x for x in log.splitlines() if x.startswith(("* ", "  ")) and f" {name} " in x]
        assert len(lines) == len(sel.candidates)
        assert [x[0] for x in lines].count("*") == 1
        assert lines[sel.index].startswith(f"* {name} {sel.chosen.label}: ")
    e = shipped_enumeration("ashtray")
    assert f"{selections['ashtray'].screened} enumeration rows screened" in log
    assert f"{len(e.paper_structure())} with the paper's structure, {len(e.qualifying())} of" in log
