"""The reconstructed case-study layouts: structure, fit and the shipped grasp files."""

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.grasp_file import load_grasp_file
from synergrasp.layouts import (
    LAYOUT_NAMES,
    SPECS,
    ObjectShape,
    fit_ashtray,
    fit_cherry,
    layout_path,
    layout_structure,
    load_layout,
)

# Paper Sections 5.3 and 5.4.
PAPER_STRUCTURE = {
    "cherry": {"c": 9, "rank_G": 6, "h": 3, "e": 3, "p": 0},
    "ashtray": {"c": 18, "rank_G": 6, "h": 12, "e": 12, "p": 0},
}


@pytest.fixture(scope="module")
def fits():
    return {"cherry": fit_cherry(), "ashtray": fit_ashtray()}


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_structure_matches_paper(name):
    r = layout_structure(load_layout(name))
    assert {k: r[k] for k in PAPER_STRUCTURE[name]} == PAPER_STRUCTURE[name]
    assert r["n"] == 15 and r["s"] == 15 and r["e_s"] == r["e"] and r["p_s"] == 0


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_shipped_file_is_the_fit(name, fits):
    fit = fits[name]
    gf = load_grasp_file(layout_path(name))
    assert gf.posture.base == "synergy_mean"
    # to 1e-6 rad and 0.1 micrometre: the fit is re-run here, possibly on other floating point
    np.testing.assert_allclose(gf.posture.synergies, fit.sigma0, atol=1e-6)
    np.testing.assert_allclose(gf.object.centre, fit.p_PE, atol=1e-7)
    assert dict(gf.posture.adjust) == pytest.approx(fit.delta, abs=1e-6)
    procedure = fit.fit_note().split("Residuals reached")[0]
    assert gf.posture.fit_note.startswith(procedure)
    # every contact by the paper's nearest-point rule
    assert all(c.point is None for c in gf.contacts)
    assert [(c.finger, c.link) for c in gf.contacts] == list(SPECS[name].contacts)
    grasp = load_layout(name)
    np.testing.assert_allclose(grasp.posture, fit.posture, atol=1e-6)


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_fit_touches_and_does_not_penetrate(name, fits):
    fit = fits[name]
    spec = SPECS[name]
    assert fit.success
    assert np.max(np.abs(fit.touch)) < 1e-4  # every contact limb within 0.1 mm of the surface
    assert fit.penetration < 1e-5
    assert np.all(fit.t >= spec.t_pad - 1e-6)
    # independent recomputation: the nearest-rule contact points lie on the object's surface
    grasp = load_layout(name)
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


def test_grasp_from_fit_is_the_shipped_grasp(fits):
    from synergrasp.layouts import grasp_from_fit

    for name in LAYOUT_NAMES:
        g1, g2 = grasp_from_fit(fits[name]), load_layout(name)
        np.testing.assert_allclose(g1.posture, g2.posture, atol=1e-12)
        np.testing.assert_allclose(g1.p_PE, g2.p_PE, atol=1e-15)
        np.testing.assert_allclose(g1.G, g2.G, atol=1e-12)


def test_reconstruction_sensitivity_row_of_the_shipped_layout():
    from synergrasp.studies import CaseModel, reconstruction_sensitivity

    df = reconstruction_sensitivity("cherry", [("shipped", SPECS["cherry"])])
    row = df.iloc[0]
    case = CaseModel.of(load_layout("cherry"))
    single = [i for i in range(1, 16) if case.evaluate([i], ())[0]["closure"] == "force_closure"]
    assert row["single_fc"] == (",".join(f"S{i}" for i in single) or "none")
    first = next(
        s for s in range(1, 16)
        if case.evaluate(list(range(1, s + 1)), ())[0]["closure"] == "force_closure"
    )  # fmt: skip
    assert row["first_fc_s"] == first
    assert (row["c"], row["rank_G"], row["h"], row["e"], row["p"]) == (9, 6, 3, 3, 0)
