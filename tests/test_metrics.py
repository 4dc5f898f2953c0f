"""Quality metrics: analytic cases, convergence of the linearised epsilon, invariances, units."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from synergrasp.cli.app import main
from synergrasp.io.grasp_file import load_grasp
from synergrasp.metrics import (
    characteristic_length,
    ferrari_canny_exact,
    ferrari_canny_linearised,
    force_manipulability,
    grasp_metrics,
    kinematic_manipulability,
    support_cone_program,
    support_exact,
    syngrasp_indices,
)
from synergrasp.metrics import epsilon as eps_mod
from synergrasp.model.contacts import Contact
from synergrasp.model.grasp_matrix import grasp_matrix
from synergrasp.model.random import random_grasp, random_rotation

from ._scenes import ring_scene

R = 0.02  # m


def _rotate_tangents(contacts, angles):
    out = []
    for c, a in zip(contacts, angles, strict=True):
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        out.append(Contact(c.finger, c.link, c.p_PC, c.R_PC @ Rz, c.type))
    return out


@pytest.mark.parametrize("k", [3, 4, 5])
def test_ring_singular_values_known(k):
    # G_L G_L^T = diag(k, k, k, k/2, k/2, k) for k >= 3 contacts on a ring of radius L
    _, G, _, _ = ring_scene(k, ["hf"] * k, radius=R)
    J = np.eye(3 * k)
    ind = syngrasp_indices(G, J, R)
    assert ind.sigma_min_G == pytest.approx(math.sqrt(k / 2), rel=1e-12)
    assert ind.isotropy_G == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    # raw (L = 1 m): moment rows in metres, isotropy r / sqrt(2) -- the N vs N·m problem
    assert syngrasp_indices(G, J, 1.0).isotropy_G == pytest.approx(R / math.sqrt(2), rel=1e-12)
    # J = I: H_L = (G_L^T)^+ / L has singular values 1 / (L sigma(G_L))
    sv = np.sort(1.0 / (R * ind.sv_G))
    assert ind.dist_singular == pytest.approx(sv[0], rel=1e-10)
    assert ind.unif_transf == pytest.approx(sv[-1] / sv[0], rel=1e-10)
    assert ind.ellipsoid_volume == pytest.approx(float(np.prod(sv)), rel=1e-10)


def test_two_antipodal_hard_fingers_are_not_force_closure():
    _, G, _, rank = ring_scene(2, ["hf", "hf"], radius=R)
    assert rank == 5
    ind = syngrasp_indices(G, np.eye(6), R)
    assert ind.sigma_min_G == 0.0 and ind.isotropy_G == 0.0 and ind.unif_transf == math.inf
    for e in (
        ferrari_canny_linearised(G, ["hf"] * 2, 0.5, 1.0, R, 8, "l1"),
        ferrari_canny_linearised(G, ["hf"] * 2, 0.5, 1.0, R, 8, "linf"),
        ferrari_canny_exact(G, ["hf"] * 2, 0.5, 1.0, R),
    ):
        assert e.value == 0.0 and not e.force_closure
        assert e.reason == "the wrench space is not 6-dimensional"


@pytest.mark.parametrize("mu, mu_t", [(0.5, 0.004), (1.2, 0.01)])
def test_two_antipodal_soft_fingers_known_epsilon(mu, mu_t):
    # torsion about the grasp axis is the weakest direction when rho = mu_t / L < min(1, mu):
    # L1: min_a |cos a| + rho |sin a| = rho; L-inf: 2 rho / sqrt(1 + rho^2) (at cos a = rho sin a)
    _, G, _, _ = ring_scene(2, ["sf", "sf"], radius=R)
    rho = mu_t / R
    e1 = ferrari_canny_exact(G, ["sf"] * 2, mu, mu_t, R, "l1")
    einf = ferrari_canny_exact(G, ["sf"] * 2, mu, mu_t, R, "linf")
    assert e1.value == pytest.approx(rho, rel=1e-7)
    assert einf.value == pytest.approx(2 * rho / math.sqrt(1 + rho**2), rel=1e-7)
    assert abs(e1.direction[3]) == pytest.approx(1.0, abs=1e-5)  # pure torque about x


@pytest.mark.parametrize("mu", [0.3, 0.8])
@pytest.mark.parametrize("rho", [0.5, 1.0, 2.0])
def test_planar_grasp_known_epsilon(mu, rho):
    # two antipodal hard fingers on a disk of radius r in the x-y plane, wrenches (f_x, f_y,
    # m_z / L), rho = r / L. The planar wedge is exact for m even (edges along +-t1 in the
    # plane), so linearised, exact and analytic agree. L1: the tetrahedron of the four edge
    # wrenches (1, mu, -mu rho), (1, -mu, mu rho), (-1, -mu, -mu rho), (-1, mu, mu rho) has
    # every facet at mu rho / sqrt(rho^2 (1 + mu^2) + 1); L-inf: the facet through
    # (1, mu, -mu rho), (0, 2 mu, 0), (0, 0, 2 mu rho) at 2 mu rho / sqrt(rho^2 (1 + 4 mu^2) + 1)
    _, G, _, _ = ring_scene(2, ["hf", "hf"], radius=R)
    L = R / rho
    e1 = mu * rho / math.sqrt(rho**2 * (1 + mu**2) + 1)
    einf = 2 * mu * rho / math.sqrt(rho**2 * (1 + 4 * mu**2) + 1)
    rows = (0, 1, 5)
    for m in (4, 8):
        assert ferrari_canny_linearised(G, ["hf"] * 2, mu, 1.0, L, m, "l1", rows).value == (
            pytest.approx(e1, rel=1e-12)
        )
        assert ferrari_canny_linearised(G, ["hf"] * 2, mu, 1.0, L, m, "linf", rows).value == (
            pytest.approx(einf, rel=1e-12)
        )
    assert ferrari_canny_exact(G, ["hf"] * 2, mu, 1.0, L, "l1", rows=rows).value == pytest.approx(
        e1, rel=1e-8
    )
    assert ferrari_canny_exact(G, ["hf"] * 2, mu, 1.0, L, "linf", rows=rows).value == (
        pytest.approx(einf, rel=1e-8)
    )


def test_three_fingers_linearised_converges_to_exact_inside_the_bracket():
    _, G, _, _ = ring_scene(3, ["hf"] * 3, radius=R)
    mu = 0.5
    exact = ferrari_canny_exact(G, ["hf"] * 3, mu, 1.0, R).value
    vals = []
    for m in (4, 8, 16, 32, 64):
        v = ferrari_canny_linearised(G, ["hf"] * 3, mu, 1.0, R, m, "l1").value
        lower = ferrari_canny_exact(G, ["hf"] * 3, mu * math.cos(math.pi / m), 1.0, R).value
        assert lower - 1e-9 <= v <= exact + 1e-9, m
        vals.append(v)
    # nested pyramids (m doubling): non-decreasing, error shrinking to < 1e-3 relative
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(vals))
    errs = [exact - v for v in vals]
    assert errs[-1] < 1e-3 * exact and errs[-1] < errs[0] / 20
    assert exact == pytest.approx(0.28770, abs=5e-5)  # the value this test pins


def test_support_closed_form_equals_cone_program():
    rng = np.random.default_rng(3)
    for _ in range(4):
        types = list(rng.choice(["hf", "sf", "pc"], size=4, p=[0.5, 0.3, 0.2]))
        g = random_grasp(rng, n_contacts=4, types=types)
        mu, mu_t = float(rng.uniform(0.3, 1.2)), float(rng.uniform(0.005, 0.05))
        L = characteristic_length(np.array([c.p_PC for c in g.resolved_contacts]), g.p_PE)
        for norm in ("l1", "linf"):
            u = rng.normal(size=6)
            u /= np.linalg.norm(u)
            a = support_exact(g.G, g.contact_types, mu, mu_t, L, u, norm)
            b = support_cone_program(g.G, g.contact_types, mu, mu_t, L, u, norm)
            assert a == pytest.approx(b, rel=1e-6, abs=1e-8)


def _random_fc_scene(rng):
    # four hard fingers on a sphere (randomly placed, normals to the centre): force-closure
    P = rng.normal(size=(4, 3))
    P /= np.linalg.norm(P, axis=1)[:, None]
    contacts = [Contact.from_normal(f"f{i}", 1, R * p, -p) for i, p in enumerate(P)]
    return contacts


def test_invariance_to_tangent_frames_and_rigid_motion():
    rng = np.random.default_rng(11)
    contacts = _random_fc_scene(rng)
    e_c = np.zeros(3)
    G = grasp_matrix(contacts, e_c)
    J = rng.normal(size=(12, 7)) * 0.05
    mu = 0.6
    base = syngrasp_indices(G, J, R)
    ex = ferrari_canny_exact(G, ["hf"] * 4, mu, 1.0, R)
    lin = ferrari_canny_linearised(G, ["hf"] * 4, mu, 1.0, R, 8)
    assert ex.force_closure
    # tangent frames rotated about the normals: G -> G Q, J -> Q^T J
    ang = rng.uniform(0, 2 * np.pi, 4)
    rot = _rotate_tangents(contacts, ang)
    G2 = grasp_matrix(rot, e_c)
    Q = np.kron(np.eye(4), np.eye(3))
    for i, a in enumerate(ang):
        Q[3 * i : 3 * i + 2, 3 * i : 3 * i + 2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    np.testing.assert_allclose(G @ Q, G2, atol=1e-15)
    t = syngrasp_indices(G2, Q.T @ J, R)
    for name in ("sigma_min_G", "isotropy_G", "ellipsoid_volume", "dist_singular", "unif_transf"):
        assert getattr(t, name) == pytest.approx(getattr(base, name), rel=1e-10), name
    assert ferrari_canny_exact(G2, ["hf"] * 4, mu, 1.0, R).value == pytest.approx(
        ex.value, rel=1e-6
    )
    lin2 = ferrari_canny_linearised(G2, ["hf"] * 4, mu, 1.0, R, 8).value
    lower = ferrari_canny_exact(G, ["hf"] * 4, mu * math.cos(math.pi / 8), 1.0, R).value
    assert lower - 1e-9 <= lin2 <= ex.value + 1e-9
    # a rigid motion of the whole scene (contacts, frames and centre): everything equal
    Rm, tr = random_rotation(rng), rng.normal(size=3) * 0.1
    moved = [Contact(c.finger, 1, Rm @ c.p_PC + tr, Rm @ c.R_PC, c.type) for c in contacts]
    G3 = grasp_matrix(moved, Rm @ e_c + tr)
    m = syngrasp_indices(G3, J, R)
    for name in ("sigma_min_G", "isotropy_G", "ellipsoid_volume", "dist_singular", "unif_transf"):
        assert getattr(m, name) == pytest.approx(getattr(base, name), rel=1e-10), name
    assert ferrari_canny_linearised(G3, ["hf"] * 4, mu, 1.0, R, 8).value == pytest.approx(
        lin.value, rel=1e-9
    )
    assert ferrari_canny_exact(G3, ["hf"] * 4, mu, 1.0, R).value == pytest.approx(
        ex.value, rel=1e-6
    )


def test_units_mm_and_m():
    # the same grasp in millimetres: lengths x 1000 (G's moment rows and J scale with it)
    rng = np.random.default_rng(5)
    contacts = _random_fc_scene(rng)
    J = rng.normal(size=(12, 6)) * 0.05
    s = 1000.0
    mm = [Contact(c.finger, 1, s * c.p_PC, c.R_PC, c.type) for c in contacts]
    G_m, G_mm = grasp_matrix(contacts, np.zeros(3)), grasp_matrix(mm, np.zeros(3))
    L_m = characteristic_length(np.array([c.p_PC for c in contacts]), np.zeros(3))
    L_mm = characteristic_length(np.array([c.p_PC for c in mm]), np.zeros(3))
    assert L_mm == pytest.approx(s * L_m, rel=1e-12)
    a, b = syngrasp_indices(G_m, J, L_m), syngrasp_indices(G_mm, s * J, L_mm)
    for name in ("sigma_min_G", "isotropy_G", "ellipsoid_volume", "dist_singular", "unif_transf"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9), name
    for norm in ("l1", "linf"):
        e_m = ferrari_canny_linearised(G_m, ["hf"] * 4, 0.7, 1.0, L_m, 8, norm).value
        e_mm = ferrari_canny_linearised(G_mm, ["hf"] * 4, 0.7, 1.0, L_mm, 8, norm).value
        assert e_mm == pytest.approx(e_m, rel=1e-9)
    # with a fixed L (not rescaled) the stated relation: L = 1 mm in mm equals L = 1e-3 m in m
    raw_mm = syngrasp_indices(G_mm, s * J, 1.0)
    raw_m = syngrasp_indices(G_m, J, 1e-3)
    assert raw_mm.isotropy_G == pytest.approx(raw_m.isotropy_G, rel=1e-9)
    assert raw_mm.isotropy_G != pytest.approx(a.isotropy_G, rel=1e-2)


def test_linf_local_search_equals_the_hull(monkeypatch):
    rng = np.random.default_rng(2)
    contacts = _random_fc_scene(rng)
    G = grasp_matrix(contacts, np.zeros(3))
    hull = ferrari_canny_linearised(G, ["hf"] * 4, 0.6, 1.0, R, 4, "linf")
    monkeypatch.setattr(eps_mod, "LINF_HULL_MAX", 1)
    local = ferrari_canny_linearised(G, ["hf"] * 4, 0.6, 1.0, R, 4, "linf")
    assert (hull.method, local.method) == ("qhull", "local")
    assert local.value == pytest.approx(hull.value, rel=1e-7)
    l1 = ferrari_canny_linearised(G, ["hf"] * 4, 0.6, 1.0, R, 4, "l1").value
    assert l1 <= hull.value <= 4 * l1  # W_1 ⊂ W_inf ⊂ k W_1


def test_kinematic_manipulability_axes_are_reached_by_unit_synergy_motions():
    rng = np.random.default_rng(8)
    g = random_grasp(rng, n_contacts=3, n_synergies=8)
    G, J, S = g.G, g.J, g.synergy_matrix()
    L = 0.03
    k = kinematic_manipulability(G, J, L, S)
    f = force_manipulability(G, J, L, S)
    assert k.semi_axes.size >= 1
    for i in range(k.semi_axes.size):
        dz = k.commands[:, i]
        assert np.linalg.norm(dz) == pytest.approx(1.0, rel=1e-10)
        du_hat = k.semi_axes[i] * k.directions[:, i]
        du = np.concatenate([L * du_hat[:3], du_hat[3:]])
        np.testing.assert_allclose(G.T @ du, J @ S @ dz, atol=1e-10)
    np.testing.assert_allclose(f.semi_axes * k.semi_axes, 1.0, rtol=1e-12)


def test_analyze_metrics_json(capsys):
    path = "examples/grasps/precision_sphere.toml"
    assert main(["analyze", path, "--synergies", "3", "--metrics", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["metrics"]
    keys = (
        "sigma_min_G",
        "isotropy_G",
        "ellipsoid_volume",
        "dist_singular",
        "unif_transf",
        "epsilon_l1",
        "epsilon_linf",
        "epsilon_exact",
    )
    assert set(keys) <= set(d)
    ref = grasp_metrics(load_grasp(path), first=3).to_dict()
    for key in keys + ("closure_margin", "f2_opt"):
        assert d[key] == pytest.approx(ref[key], rel=1e-9), key
    # the numbers: raw isotropy 0.010, scaled 0.286
    assert d["isotropy_G"] == pytest.approx(0.2864, abs=5e-4)
    g = load_grasp(path)
    assert syngrasp_indices(g.G, g.J, 1.0).isotropy_G == pytest.approx(0.0104, abs=5e-4)
    assert d["epsilon_l1"] <= d["epsilon_exact"] + 1e-9 and d["epsilon_exact"] > 0
    assert main(["analyze", path, "--metrics"]) == 0
    assert "epsilon exact (L1)" in capsys.readouterr().out


def test_soft_finger_lattice_converges_from_below():
    # three soft fingers (custom DH hand): the Fibonacci lattice is inscribed in the elliptic
    # cone, so every linearised value is below the exact one; it closes in as m grows (m = 128
    # needs qhull's joggle fallback: the plain hull stops with a wide-merge error there)
    g = load_grasp("examples/grasps/custom_three_finger.toml")
    L = characteristic_length(np.array([c.p_PC for c in g.resolved_contacts]), g.p_PE)
    exact = ferrari_canny_exact(g.G, g.contact_types, g.mu, g.mu_t, L).value
    vals = [
        ferrari_canny_linearised(g.G, g.contact_types, g.mu, g.mu_t, L, m).signed
        for m in (8, 16, 32, 64, 128)
    ]
    assert all(v <= exact + 1e-9 for v in vals)
    assert vals[0] < 0 < vals[1]  # m = 8 misses force closure that the exact cones have
    assert exact - vals[-1] < 0.1 * exact
    assert exact == pytest.approx(0.05779, abs=5e-5)
