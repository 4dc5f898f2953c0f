"""The barrier V (35)-(42): derivatives, smoothness, Newton's optimum, invariances, Nelder-Mead."""

import dataclasses

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.forces.barrier import (
    BarrierStatus,
    _phi,
    barrier_function,
    barrier_quality,
    barrier_quality_arrays,
    nelder_mead_minimize,
    newton_minimize,
    strictly_feasible_start,
)
from synergrasp.forces.optimize import optimize_forces
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model.contacts import ContactType
from synergrasp.model.grasp import ContactSpec
from synergrasp.model.hand import Hand
from synergrasp.model.random import random_rotation

from ._scenes import random_mixed_grasp, ring_scene

HF, SF, PC = ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS
NOMINAL = dict(mu=0.5, f_min=1.0, f_max=30.0)  # the paper's Section 5.4 values


def _power():
    return load_grasp(builtin_grasp_path("power_six_contacts"))


def _sphere():
    return dataclasses.replace(load_grasp(builtin_grasp_path("precision_sphere")), **NOMINAL)


def test_table2_coefficients_make_V_C2_across_minus_eps():
    for eps in (1e-3, 1e-5, 1e-7):
        d = 1e-9 * eps
        v, d1, d2 = _phi(np.array([-eps - d, -eps + d]), eps)
        # value 1/(2 eps^2), slope 1/eps^3, curvature 3/eps^4 on both sides
        np.testing.assert_allclose(v, 0.5 / eps**2, rtol=1e-8)
        np.testing.assert_allclose(d1, 1.0 / eps**3, rtol=1e-8)
        np.testing.assert_allclose(d2, 3.0 / eps**4, rtol=1e-8)
        # and each branch's derivatives are those of its value (finite differences)
        for p in (-3 * eps, -0.5 * eps, 2 * eps):
            h = 1e-4 * eps
            vm, vp = _phi(np.array([p - h, p + h]), eps)[0]
            _, g1, g2 = _phi(np.array([p]), eps)
            assert (vp - vm) / (2 * h) == pytest.approx(g1[0], rel=1e-6)
            gm, gp = _phi(np.array([p - h, p + h]), eps)[1]
            assert (gp - gm) / (2 * h) == pytest.approx(g2[0], rel=1e-6)
    # the third derivative jumps: V is C^2, not C^3 (the formula is not a single polynomial)
    eps = 1e-3
    h = 1e-6 * eps
    d2 = _phi(np.array([-eps - 2 * h, -eps - h, -eps + h, -eps + 2 * h]), eps)[2]
    assert abs((d2[1] - d2[0]) / h - (d2[3] - d2[2]) / h) > 1.0 / eps**5


def _fd(B, y, h):
    g = np.array([(B.value(y + h * e) - B.value(y - h * e)) / (2 * h) for e in np.eye(y.size)])
    H = np.array(
        [
            (B.value_grad_hess(y + h * e)[1] - B.value_grad_hess(y - h * e)[1]) / (2 * h)
            for e in np.eye(y.size)
        ]
    )
    return g, H


@pytest.mark.parametrize("seed", range(8))
def test_gradient_and_hessian_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    g, mu, mu_t = random_mixed_grasp(rng, n_synergies=(3, 10))
    model = g.internal_forces()
    f0 = model.G_KR @ rng.normal(scale=0.2, size=6)
    eps = float(rng.choice([1e-1, 1e-3]))
    B = barrier_function(model.E_s, g.contact_types, mu, mu_t, 0.5, 20.0, eps, f0)
    for scale in (0.5, 3.0, 10.0):  # small forces put psi in both branches of (41)
        y = rng.normal(scale=scale, size=model.e_s)
        V, grad, H = B.value_grad_hess(y)
        assert V == pytest.approx(B.value(y), rel=1e-13)
        g_fd, H_fd = _fd(B, y, 1e-6 * max(1.0, np.abs(y).max()))
        np.testing.assert_allclose(grad, g_fd, rtol=1e-5, atol=1e-6 * np.abs(grad).max())
        np.testing.assert_allclose(H, H_fd, rtol=1e-4, atol=1e-5 * np.abs(H).max())
        np.testing.assert_allclose(H, H.T, atol=1e-12 * np.abs(H).max())


def test_psi_values_follow_table2():
    g = _sphere()
    model = g.internal_forces(first=3)
    B = barrier_function(model.E_s, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max)
    y = np.array([0.3, -1.0, 2.0])
    f = B.forces(y).reshape(3, 3)
    psi = B.psi(y)
    nrm = np.linalg.norm(f, axis=1)
    np.testing.assert_allclose(psi["f"], nrm / np.sqrt(1 + g.mu**2) - f[:, 2], rtol=1e-14)
    np.testing.assert_allclose(psi["m"], g.f_min - f[:, 2], rtol=1e-14)
    np.testing.assert_allclose(psi["M"], nrm - g.f_max, rtol=1e-14)
    # psi_f < 0 exactly when the force is strictly inside the friction cone
    inside = np.linalg.norm(f[:, :2], axis=1) < g.mu * f[:, 2]
    np.testing.assert_array_equal(psi["f"] < 0, inside)
    assert sum(B.parts(y).values()) == pytest.approx(B.value(y), rel=1e-14)


def test_frictionless_contacts_have_no_friction_term():
    *_, E, r = ring_scene(3, [PC, PC, PC])
    B = barrier_function(E, [PC] * 3, 0.5, 1.0, 0.1, 5.0)
    y = np.ones(E.shape[1])
    f = B.forces(y)
    p = B.psi(y)
    assert p["f"].size == 0 and B.friction_contacts == ()
    np.testing.assert_allclose(p["M"], np.abs(f) - 5.0, rtol=1e-14)
    V, grad, H = B.value_grad_hess(y)
    assert V == pytest.approx(B.value(y), rel=1e-14)
    g_fd, H_fd = _fd(B, y, 1e-6)
    np.testing.assert_allclose(grad, g_fd, rtol=1e-5)
    np.testing.assert_allclose(H, H_fd, rtol=1e-4, atol=1e-6 * np.abs(H).max())
    # three coplanar frictionless contacts: rank G < 6, reported as such
    res = barrier_quality_arrays(E, [PC] * 3, 0.5, 1.0, r, 0.1, 5.0)
    assert res.status is BarrierStatus.NOT_FORCE_CLOSURE


def test_soft_finger_friction_term_is_the_elliptic_cone():
    *_, E, _r = ring_scene(2, [SF, SF])
    B = barrier_function(E, [SF, SF], 0.8, 0.01, 0.1, 5.0)
    rng = np.random.default_rng(3)
    for _ in range(50):
        y = rng.normal(size=2)
        f = B.forces(y).reshape(2, 4)
        ell = np.sqrt((f[:, 0] ** 2 + f[:, 1] ** 2) / 0.8**2 + f[:, 3] ** 2 / 0.01**2)
        np.testing.assert_array_equal(B.psi(y)["f"] < 0, ell < f[:, 2])


def test_newton_optimum_has_zero_gradient_and_does_not_depend_on_the_start():
    g = _power()
    model = g.internal_forces()
    B = barrier_function(model.E_s, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, 1e-6)
    y_p1, s, _ = strictly_feasible_start(B)
    assert s > 0.5
    y_f2 = optimize_forces(g, "f2").y
    starts = [y_p1, 0.5 * (y_p1 + y_f2), 0.1 * y_p1 + 0.9 * y_f2, 0.5 * y_p1, 2.0 * y_p1]
    reps = [newton_minimize(B, y0) for y0 in starts]
    ref = reps[0]
    H = B.value_grad_hess(ref.y)[2]
    for rep in reps:
        assert rep.converged
        # zero gradient, relative to the curvature scale
        assert rep.grad_norm <= 1e-7 * np.linalg.norm(H, 2) * max(1.0, np.abs(rep.y).max())
        assert rep.value == pytest.approx(ref.value, rel=1e-12)
        np.testing.assert_allclose(rep.y, ref.y, rtol=0, atol=1e-7 * np.abs(ref.y).max())
    # 2 y_p1 pushes some forces past f_max (psi > 0, quadratic branch); Newton still gets back
    assert max(v.max() for v in B.psi(starts[-1]).values()) > 0
    # and the optimum is strictly feasible, away from the switch point
    assert max(v.max() for v in B.psi(ref.y).values()) < -B.eps


def test_newton_is_a_minimum_along_random_directions():
    g = _sphere()
    res = barrier_quality(g, first=3)
    model = g.internal_forces(first=3)
    B = barrier_function(model.E_s, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max)
    rng = np.random.default_rng(0)
    for _ in range(20):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        assert B.value(res.y + 1e-3 * d) > res.V
        assert B.value(res.y - 1e-3 * d) > res.V


def test_result_diagnostics():
    g = _power()
    res = barrier_quality(g)
    assert res.status is BarrierStatus.OPTIMAL
    assert res.quality == pytest.approx(1.0 / res.V, rel=1e-15)
    assert res.V_f + res.V_m + res.V_M == pytest.approx(res.V, rel=1e-12)
    f = res.f.reshape(6, 3)
    theta = np.arccos(f[:, 2] / np.linalg.norm(f, axis=1))
    np.testing.assert_allclose(res.theta, theta, rtol=1e-12)
    assert res.Theta == pytest.approx(theta.sum(), rel=1e-12)
    # inside the cones: every angle below the friction half-angle atan(mu)
    assert np.all(res.theta < np.arctan(g.mu))
    assert res.psi_f.shape == (6,) and res.psi_m.shape == (6,) and res.psi_M.shape == (6,)
    assert res.friction_contacts == tuple(range(6))


def _rotate_tangents(grasp, rng):
    specs = []
    for spec, ct in zip(grasp.contacts, grasp.resolved_contacts, strict=True):
        a = rng.uniform(0, 2 * np.pi)
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        specs.append(ContactSpec(spec.finger, spec.link, spec.type, ct.p_PC, ct.R_PC @ Rz))
    return dataclasses.replace(grasp, contacts=tuple(specs))


def _move_scene(grasp, R, t):
    """The whole scene (hand base, contacts, object) moved by the rigid motion (R, t)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    hand = grasp.hand
    fingers = tuple(dataclasses.replace(f, base=T @ f.base) for f in hand.fingers)
    hand = Hand(fingers, hand.coupling, hand.coordinate_names, hand.name)
    specs = tuple(
        ContactSpec(s.finger, s.link, s.type, R @ ct.p_PC + t, R @ ct.R_PC)
        for s, ct in zip(grasp.contacts, grasp.resolved_contacts, strict=True)
    )
    return dataclasses.replace(grasp, hand=hand, contacts=specs, p_PE=R @ grasp.p_PE + t)


@pytest.mark.parametrize("name", ["sphere", "power"])
def test_quality_is_invariant_to_tangent_choice_and_rigid_motion(name):
    g = _sphere() if name == "sphere" else _power()
    rng = np.random.default_rng(7)
    ref = barrier_quality(g)
    assert ref.status is BarrierStatus.OPTIMAL
    rotated = barrier_quality(_rotate_tangents(g, rng))
    moved_grasp = _move_scene(g, random_rotation(rng), np.array([0.1, -0.05, 0.2]))
    moved = barrier_quality(moved_grasp)
    for other in (rotated, moved):
        assert other.status is BarrierStatus.OPTIMAL
        assert other.quality == pytest.approx(ref.quality, rel=1e-8)
        assert other.Theta == pytest.approx(ref.Theta, rel=1e-6)
        np.testing.assert_allclose(np.sort(other.psi_m), np.sort(ref.psi_m), atol=1e-6)
    # the moved scene really is different data
    assert np.abs(moved_grasp.G - g.G).max() > 1e-2


def test_nelder_mead_with_fminsearch_budget_falls_short_on_the_power_grasp():
    g = _power()
    model = g.internal_forces()
    assert model.e_s == 12
    B = barrier_function(model.E_s, g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, 1e-6)
    y_p1, _, _ = strictly_feasible_start(B)
    y0 = 0.5 * (y_p1 + optimize_forces(g, "f2").y)  # strictly feasible, not near the optimum
    newton = newton_minimize(B, y0)
    nm = nelder_mead_minimize(B, y0)
    assert newton.converged and not nm.converged
    assert nm.evaluations >= 200 * 12  # the whole fminsearch budget spent
    assert (nm.value - newton.value) / newton.value > 1e-2  # more than 1 % above the minimum
    # through the public entry point, the same start
    res = barrier_quality(g, method="nelder-mead", y0=y0)
    assert res.status is BarrierStatus.MAX_ITERATIONS
    assert res.V == pytest.approx(nm.value, rel=1e-12)


def test_nelder_mead_agrees_on_the_small_precision_grasp():
    g = _sphere()
    a = barrier_quality(g, first=3)
    b = barrier_quality(g, first=3, method="nelder-mead")
    assert b.status is BarrierStatus.OPTIMAL
    assert b.V == pytest.approx(a.V, rel=1e-6) and b.V >= a.V * (1 - 1e-12)


def test_statuses_instead_of_exceptions():
    g = _sphere()
    res = barrier_quality(g, first=1)  # one synergy cannot squeeze within these cones
    assert res.status is BarrierStatus.NO_STRICTLY_FEASIBLE_START
    assert res.start_margin is not None and res.start_margin <= 0
    assert res.V is None and res.quality is None and "no y makes every psi < 0" in res.reason
    *_, E, r = ring_scene(2, [HF, HF])
    res = barrier_quality_arrays(E, [HF, HF], 0.5, 1.0, r, 1.0, 30.0)
    assert res.status is BarrierStatus.NOT_FORCE_CLOSURE and res.reason.startswith("rank G = 5")
    # a given start must be strictly feasible
    *_, E, r = ring_scene(3, [HF] * 3)
    res = barrier_quality_arrays(E, [HF] * 3, 0.5, 1.0, r, 1.0, 30.0, y0=np.zeros(3))
    assert res.status is BarrierStatus.NO_STRICTLY_FEASIBLE_START
    # f_max barely above f_min: the feasible set is thin but not empty
    res = barrier_quality_arrays(E, [HF] * 3, 0.5, 1.0, r, 1.0, 1.01)
    assert res.status is BarrierStatus.OPTIMAL and np.isfinite(res.V)


def test_three_fingertips_optimum_is_the_symmetric_squeeze():
    *_, E, r = ring_scene(3, [HF] * 3)
    res = barrier_quality_arrays(E, [HF] * 3, 0.5, 1.0, r, 1.0, 30.0)
    assert res.status is BarrierStatus.OPTIMAL
    f = res.f.reshape(3, 3)
    np.testing.assert_allclose(f[:, :2], 0.0, atol=1e-8)
    fn = f[0, 2]
    np.testing.assert_allclose(f[:, 2], fn, rtol=1e-10)
    # with zero tangential force, per contact V = 1/(2 (a fn)^2) + 1/(2 (1 - fn)^2)
    # + 1/(2 (fn - 30)^2), a = 1/sqrt(1 + mu^2) - 1; stationary in fn:
    a = 1 / np.sqrt(1.25) - 1
    terms = np.array([-1 / (a**2 * fn**3), 1 / (1 - fn) ** 3, -1 / (fn - 30.0) ** 3])
    assert abs(terms.sum()) < 1e-8 * np.abs(terms).max()


def test_bad_input_messages():
    *_, E, _r = ring_scene(3, [HF] * 3)
    with pytest.raises(InputError, match=r"^f_max: expected a finite largest contact force"):
        barrier_function(E, [HF] * 3, 0.5, 1.0, 1.0, np.inf)
    with pytest.raises(InputError, match=r"^eps: expected a number > 0, got 0.0$"):
        barrier_function(E, [HF] * 3, 0.5, 1.0, 1.0, 30.0, eps=0.0)
    with pytest.raises(InputError, match=r"^f_min, f_max: expected f_min < f_max"):
        barrier_function(E, [HF] * 3, 0.5, 1.0, 5.0, 5.0)


def test_unknown_method_is_an_input_error():
    g = dataclasses.replace(load_grasp(builtin_grasp_path("precision_sphere")), f_max=30.0)
    with pytest.raises(InputError) as exc:
        barrier_quality(g, method="bfgs")
    assert str(exc.value) == "method: expected one of newton, nelder-mead, got 'bfgs'"
    # a name in another case is the same method
    assert barrier_quality(g, method="NEWTON").method == "newton"
