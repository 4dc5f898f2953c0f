"""Force closure by the margin program: hand-known margins, statuses, and ECOS cross-checks."""

import itertools

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.forces.closure import (
    MARGIN_TOL,
    ClosureStatus,
    force_closure,
    force_closure_arrays,
)
from synergrasp.forces.cones import contact_cones
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model.contacts import ContactType

from ._cvx_reference import cvx_margin
from ._scenes import random_mixed_grasp, ring_scene

HF, SF, PC = ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS


def test_three_fingertips_at_120_degrees_have_margin_one_third():
    *_, E, r = ring_scene(3, [HF] * 3)
    assert r == 6 and E.shape[1] == 3
    res = force_closure_arrays(E, [HF] * 3, 0.5, 1.0, r)
    assert res.status is ClosureStatus.FORCE_CLOSURE
    # the symmetric squeeze f_n = 1/3, f_t = 0 attains the bound t* <= 1/k
    assert res.margin == pytest.approx(1 / 3, abs=1e-7)
    f = res.f.reshape(3, 3)
    np.testing.assert_allclose(f[:, 2], 1 / 3, atol=1e-6)
    np.testing.assert_allclose(f[:, :2], 0.0, atol=1e-6)
    np.testing.assert_allclose(res.cone_residuals, -1 / 3, atol=1e-6)
    # strong duality: the dual of the normalisation is the margin
    assert res.dual_normalisation == pytest.approx(res.margin, abs=1e-7)


def test_two_opposed_soft_fingers_have_margin_one_half():
    _, _G, E, r = ring_scene(2, [SF, SF])
    assert r == 6 and E.shape[1] == 2
    res = force_closure_arrays(E, [SF, SF], 0.3, 0.01, r)
    assert res.status is ClosureStatus.FORCE_CLOSURE
    assert res.margin == pytest.approx(0.5, abs=1e-7)


def test_two_opposed_hard_fingers_lack_rank_and_skip_the_solver():
    _, _G, E, r = ring_scene(2, [HF, HF])
    assert r == 5
    res = force_closure_arrays(E, [HF, HF], 1.0, 1.0, r)
    assert res.status is ClosureStatus.NOT_FORCE_CLOSURE
    assert res.reason.startswith("rank G = 5 < 6")
    assert res.solver_status == "not called" and res.margin is None


def test_no_synergy_controlled_internal_force():
    _, _G, _E, r = ring_scene(3, [HF] * 3)
    res = force_closure_arrays(np.zeros((9, 0)), [HF] * 3, 1.0, 1.0, r)
    assert res.status is ClosureStatus.NOT_FORCE_CLOSURE
    assert res.reason.startswith("e_s = 0")


def test_normals_tilted_one_way_are_not_force_closure_with_a_negative_margin():
    # every normal leans towards +z by 70 degrees: with mu = 0.1 no cone reaches below the
    # x-y plane, so the contact forces cannot cancel (rank G = 6 nonetheless)
    *_, E, r = ring_scene(3, [HF] * 3, tilt=np.deg2rad(70))
    assert r == 6
    res = force_closure_arrays(E, [HF] * 3, 0.1, 1.0, r)
    assert res.status is ClosureStatus.NOT_FORCE_CLOSURE
    assert res.margin is not None and res.margin < -MARGIN_TOL
    assert "no controllable internal force lies strictly inside" in res.reason
    assert np.all(np.isfinite(res.f))
    status, t_ref = cvx_margin(E, [HF] * 3, 0.1, 1.0)
    assert status == "optimal" and res.margin == pytest.approx(t_ref, rel=1e-6, abs=1e-9)


def test_witness_and_duals_certify_the_margin():
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    res = force_closure(g, first=3)
    assert res.status is ClosureStatus.FORCE_CLOSURE
    model = g.internal_forces(first=3)
    cones = contact_cones(g.contact_types, g.mu, g.mu_t)
    # the witness is an internal force with sum f_n = 1, every residual <= -margin
    np.testing.assert_allclose(model.G @ res.f, 0.0, atol=1e-9)
    assert cones.normal_forces(res.f).sum() == pytest.approx(1.0, abs=1e-8)
    assert np.max(res.cone_residuals) <= -res.margin + 1e-7
    # duals in the (self-dual) Lorentz cones, complementary to the shifted cone vectors
    u = cones.cone_vector(res.f)
    u[cones.offsets[:-1]] -= res.margin
    for a, b in zip(cones.offsets[:-1], cones.offsets[1:], strict=True):
        z = res.dual_cone[a:b]
        assert z[0] >= np.linalg.norm(z[1:]) - 1e-9
        assert abs(z @ u[a:b]) < 1e-7


def _random_closure(seed):
    g, mu, mu_t = random_mixed_grasp(np.random.default_rng(seed))
    model = g.internal_forces()
    return (
        g,
        model,
        mu,
        mu_t,
        force_closure_arrays(model.E_s, g.contact_types, mu, mu_t, model.rank_G),
    )


@pytest.mark.parametrize("seed", range(24))
def test_margin_agrees_with_ecos_on_random_grasps(seed):
    g, model, mu, mu_t, res = _random_closure(seed)
    assert res.status is not ClosureStatus.SOLVER_FAILURE
    if model.rank_G < 6 or model.e_s == 0:
        assert res.solver_status == "not called"
        return
    status, t_ref = cvx_margin(model.E_s, g.contact_types, mu, mu_t)
    # ECOS at 1e-10 tolerances sometimes flags "inaccurate"; the value must agree regardless
    assert status in ("optimal", "optimal_inaccurate")
    assert res.margin == pytest.approx(t_ref, rel=1e-6, abs=1e-8)
    assert res.is_force_closure == (t_ref > MARGIN_TOL)


def test_random_grasps_cover_both_outcomes():
    # the seeded sample above must exercise both answers, else the comparison proves little
    seen = set()
    for seed in range(24):
        *_, res = _random_closure(seed)
        seen.add((res.status, res.solver_status == "not called"))
    assert (ClosureStatus.FORCE_CLOSURE, False) in seen
    assert (ClosureStatus.NOT_FORCE_CLOSURE, False) in seen


def test_more_synergies_never_shrink_the_margin():
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    margins = [force_closure(g, first=s).margin for s in range(1, 16)]
    assert all(b >= a - 1e-8 for a, b in itertools.pairwise(margins))
    assert margins[-1] <= 1 / 3 + 1e-9


def test_bad_input_is_an_error_not_a_status():
    *_, E, r = ring_scene(3, [HF] * 3)
    with pytest.raises(InputError, match=r"^mu: expected a number > 0, got -1.0$"):
        force_closure_arrays(E, [HF] * 3, -1.0, 1.0, r)
    with pytest.raises(InputError, match=r"^E_s: expected"):
        force_closure_arrays(E[:5], [HF] * 3, 1.0, 1.0, r)
    with pytest.raises(InputError, match=r"^contact type: expected one of"):
        force_closure_arrays(E, [HF, HF, "sticky"], 1.0, 1.0, r)
