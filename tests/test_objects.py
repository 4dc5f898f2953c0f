"""Objects and contacts from geometry: analytic cases, a mesh against its primitive, closing the hand."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("coal")
trimesh = pytest.importorskip("trimesh")

from synergrasp import Grasp, force_closure, optimize_forces, paradigmatic_hand  # noqa: E402
from synergrasp.errors import InputError  # noqa: E402
from synergrasp.model.contacts import nearest_point_on_segment  # noqa: E402
from synergrasp.model.geometry import Geom, GeomKind  # noqa: E402
from synergrasp.model.synergies import santello_synergies  # noqa: E402
from synergrasp.objects import (  # noqa: E402
    TOLERANCE,
    CapsuleLinks,
    GraspObject,
    LinkShape,
    ModelLinks,
    box,
    capsule_between,
    close_hand,
    contacts_from_geometry,
    cylinder,
    link_shapes,
    mesh_geom,
    proximity,
    sphere,
)

R_LINK = 0.008


def _rotation(rng) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def _link(a, b, r=R_LINK, finger="index", link=4):
    return LinkShape(f"{finger} link {link}", finger, link, capsule_between(a, b, r))


def test_capsule_against_a_box_face_tilted_and_flat():
    rng = np.random.default_rng(3)
    R = _rotation(rng)
    p0 = np.array([0.01, -0.02, 0.03])
    obj = box([0.06, 0.08, 0.10], p0, R)  # face z = +0.05 in O
    to_P = lambda v: R @ np.asarray(v) + p0  # noqa: E731
    # tilted: the end at x = 0.01 is 2 mm (plus the radius) above the face, the other end higher
    a, b = [0.01, 0.01, 0.05 + R_LINK + 0.002], [-0.02, 0.0, 0.05 + R_LINK + 0.012]
    res = contacts_from_geometry([_link(to_P(a), to_P(b))], obj, tolerance=0.003)
    (c,) = res.contacts
    assert res.links[0].distance == pytest.approx(0.002, abs=1e-12)
    np.testing.assert_allclose(c.p_PC, to_P([0.01, 0.01, 0.05]), atol=1e-12)
    np.testing.assert_allclose(c.normal, R @ [0, 0, -1.0], atol=1e-12)  # into the box
    # flat on the face, 1 mm into it: a patch; the one contact lies on the face under the axis
    a, b = [0.02, -0.01, 0.05 + R_LINK - 0.001], [-0.02, 0.01, 0.05 + R_LINK - 0.001]
    res = contacts_from_geometry([_link(to_P(a), to_P(b))], obj)
    (c,) = res.contacts
    assert res.links[0].distance == pytest.approx(-0.001, abs=1e-9)
    p_O = R.T @ (c.p_PC - p0)
    assert p_O[2] == pytest.approx(0.05, abs=1e-9)
    t = (p_O[0] - 0.02) / -0.04
    assert -1e-9 <= t <= 1 + 1e-9 and p_O[1] == pytest.approx(-0.01 + 0.02 * t, abs=1e-9)
    np.testing.assert_allclose(c.normal, R @ [0, 0, -1.0], atol=1e-9)


def test_sphere_contacts_are_radial_with_the_analytic_distance():
    rng = np.random.default_rng(7)
    c0, Rs = np.array([0.0, 0.07, -0.05]), 0.035
    obj = sphere(Rs, c0)
    for _ in range(20):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        mid = c0 + u * (Rs + R_LINK + rng.uniform(-0.004, 0.004))
        axis = np.cross(u, rng.normal(size=3))
        axis /= np.linalg.norm(axis)
        a, b = mid - 0.01 * axis + 0.003 * u, mid + 0.01 * axis
        q, _ = nearest_point_on_segment(a, b, c0)  # independent: the axis point nearest c0
        gap = np.linalg.norm(q - c0) - Rs - R_LINK
        pr = proximity(capsule_between(a, b, R_LINK), obj.geom)
        assert pr.distance == pytest.approx(gap, abs=1e-9)
        radial = (q - c0) / np.linalg.norm(q - c0)
        np.testing.assert_allclose(pr.p_B, c0 + Rs * radial, atol=1e-9)
        np.testing.assert_allclose(pr.n, -radial, atol=1e-7)  # inward normal: radial


def test_cylinder_normal_is_perpendicular_to_the_axis():
    rng = np.random.default_rng(11)
    R = _rotation(rng)
    p0 = np.array([0.0, 0.06, -0.05])
    Rc = 0.025
    obj = cylinder(Rc, 0.12, p0, R)
    for y, z in [(0.040, 0.01), (0.031, -0.03), (0.0335, 0.045)]:  # sides, away from the caps
        a, b = R @ [-0.015, y, z] + p0, R @ [0.015, y, z] + p0  # axis along x at y from the axis
        pr = proximity(capsule_between(a, b, R_LINK), obj.geom)
        assert pr.distance == pytest.approx(y - Rc - R_LINK, abs=1e-9)
        assert abs(pr.n @ R[:, 2]) < 1e-9  # perpendicular to the cylinder's axis
        np.testing.assert_allclose(pr.n, -R[:, 1], atol=1e-9)
        np.testing.assert_allclose(pr.p_B, R @ [0.0, Rc, z] + p0, atol=1e-9)


def test_mesh_icosphere_agrees_with_the_sphere_to_its_chordal_error():
    Rs, c0 = 0.03, np.array([0.01, 0.0, -0.02])
    ico = trimesh.creation.icosphere(subdivisions=3, radius=Rs)
    V, F = np.asarray(ico.vertices), np.asarray(ico.faces)
    n_f = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n_f /= np.linalg.norm(n_f, axis=1)[:, None]
    chord = Rs - float(np.min(np.abs(np.sum(n_f * V[F[:, 0]], axis=1))))  # sagitta, ~0.5 mm
    assert 1e-4 < chord < 1e-3
    mesh = GraspObject(
        Geom(GeomKind.MESH, [], np.eye(4) + np.pad(c0[:, None], ((0, 1), (3, 0))), V, F)
    )
    exact = sphere(Rs, c0)
    rng = np.random.default_rng(5)
    for _ in range(25):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        for gap in (0.003, -0.0002):  # apart, and touching within the tolerance
            mid = c0 + u * (Rs + R_LINK + gap)
            t = np.cross(u, [0.3, 0.5, 0.7])
            t /= np.linalg.norm(t)
            link = capsule_between(mid - 0.008 * t, mid + 0.008 * t, R_LINK)
            pm, pe = proximity(link, mesh.geom), proximity(link, exact.geom)
            # the mesh lies between the spheres of radii Rs - chord and Rs
            assert pe.distance - 1e-9 <= pm.distance <= pe.distance + chord + 1e-9
            assert np.linalg.norm(pm.p_B - pe.p_B) <= 2 * np.sqrt(2 * Rs * chord)
            assert np.degrees(np.arccos(min(1.0, pm.n @ pe.n))) < 12.0


def test_penetration_is_reported_beyond_the_tolerance():
    obj = sphere(0.03, [0, 0, 0])
    inside = _link([0.035, -0.01, 0], [0.035, 0.01, 0])  # axis 5 mm out: 3 mm inside
    res = contacts_from_geometry([inside], obj, tolerance=TOLERANCE)
    assert res.max_penetration == pytest.approx(0.003, abs=1e-9)
    assert [ld.name for ld in res.penetrating] == ["index link 4"]
    assert res.describe_penetration() == "index link 4 by 3 mm"
    palm = LinkShape("palm", None, None, Geom(GeomKind.BOX, [0.04, 0.05, 0.01], np.eye(4)))
    res = contacts_from_geometry([palm], obj)
    assert res.contacts == () and res.penetrating[0].name == "palm"  # reported, no contact


def test_object_mass_gives_gravity_and_the_centre_of_mass():
    obj = box([0.04, 0.04, 0.04], [0.0, 0.05, -0.06], mass=0.2, p_OCoM=[0.01, 0, 0])
    np.testing.assert_allclose(obj.centre, [0.01, 0.05, -0.06])
    np.testing.assert_allclose(obj.w_E(), [0, 0, 0.2 * 9.80665, 0, 0, 0], atol=1e-15)
    off = GraspObject(obj.geom, 0.2, np.array([0.01, 0, 0]), np.array([0.0, 0.05, -0.06]))
    # weight at x = +10 mm from E: the contacts must add the moment -(0.01 x_hat) × (-m g z_hat)
    np.testing.assert_allclose(off.w_E()[3:], [0.0, -0.2 * 9.80665 * 0.01, 0.0], atol=1e-15)
    assert np.all(sphere(0.01).w_E() == 0)
    np.testing.assert_allclose(obj.w_E([9.81, 0, 0])[:3], [-0.2 * 9.81, 0, 0])


def test_mesh_files_read_by_trimesh(tmp_path):
    m = trimesh.creation.box(extents=[20.0, 30.0, 40.0])  # mm
    m.apply_translation([5.0, 0.0, 0.0])
    for ext in ("stl", "obj", "ply"):
        path = tmp_path / f"block.{ext}"
        m.export(path)
        g = mesh_geom(path, scale=1e-3)
        np.testing.assert_allclose(g.vertices.min(0), [-0.005, -0.015, -0.02], atol=1e-9)
        obj = GraspObject(g)
        np.testing.assert_allclose(obj.centre, [0.005, 0, 0], atol=1e-12)  # volume centroid
        link = capsule_between([0.05, 0.0, -0.01], [0.05, 0.0, 0.01], R_LINK)
        assert proximity(link, g).distance == pytest.approx(0.05 - 0.015 - R_LINK, abs=1e-12)
    with pytest.raises(InputError, match=r"object mesh: file '.*nope.stl' not found"):
        mesh_geom(tmp_path / "nope.stl")


class _GeomHand:
    """A hand exposing link_poses / link_geoms (the model-file interface), built from a DH hand:
    each limb's capsule fixed in its link frame."""

    def __init__(self, hand, radius):
        self.hand, x0 = hand, np.zeros(hand.n)
        self.link_geoms, self.contact_links = {}, {}
        frames = hand.finger_frames(x0)
        for s in CapsuleLinks(hand, radius)(x0):
            T = frames[s.finger][s.link]
            self.link_geoms[s.name] = (s.geom.placed(np.linalg.inv(T)),)
            self.contact_links[s.name] = (s.finger, s.link)

    def link_poses(self, x):
        frames = self.hand.finger_frames(x)
        return {n: frames[f][k] for n, (f, k) in self.contact_links.items()}


def test_model_link_shapes_agree_with_the_dh_capsules():
    hand, syn = paradigmatic_hand(), santello_synergies()
    x = syn.q_mean + 0.3 * syn.S[:, 1]
    obj = sphere(0.03, [-0.01, 0.075, -0.06])
    model_hand = _GeomHand(hand, 0.009)
    assert isinstance(link_shapes(model_hand), ModelLinks)  # its own shapes are used
    assert isinstance(link_shapes(hand, 0.009), CapsuleLinks)  # a DH hand gets capsules
    a = contacts_from_geometry(CapsuleLinks(hand, 0.009)(x), obj, tolerance=0.05)
    b = contacts_from_geometry(link_shapes(model_hand)(x), obj, tolerance=0.05)
    assert [c.finger for c in a.contacts] == [c.finger for c in b.contacts] and len(a.contacts) > 5
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        np.testing.assert_allclose(ca.p_PC, cb.p_PC, atol=1e-9)
        np.testing.assert_allclose(ca.normal, cb.normal, atol=1e-7)


@pytest.fixture(scope="module")
def closed_sphere():
    hand, syn = paradigmatic_hand(), santello_synergies()
    obj = sphere(0.035, [-0.01, 0.075, -0.06], mass=0.1)
    res = close_hand(hand, CapsuleLinks(hand), obj, syn.q_mean, syn.S[:, 0])
    return hand, syn, obj, res


def test_closing_along_s1_around_a_sphere_touches_with_the_fingertips(closed_sphere):
    hand, syn, obj, res = closed_sphere
    tips = [c for c in res.contacts.contacts if c.link == hand.finger(c.finger).n_joints]
    assert len(tips) >= 3
    assert res.contacts.max_penetration <= TOLERANCE
    assert not res.limited  # every coordinate stopped on a contact
    for ld in res.contacts.touching:
        assert abs(ld.distance) <= TOLERANCE
        assert np.linalg.norm(ld.p_object - obj.centre) == pytest.approx(0.035, abs=1e-9)
        radial = (obj.centre - ld.p_object) / 0.035
        np.testing.assert_allclose(ld.n, radial, atol=1e-7)
    # each touching link really is stopped by the object: going on along S1 pushes it inside
    shapes = CapsuleLinks(hand)
    ahead = contacts_from_geometry(shapes(res.posture + 0.05 * res.sign * syn.S[:, 0]), obj)
    for ld in res.contacts.touching:
        d = next(a.distance for a in ahead.links if a.name == ld.name)
        assert d < min(ld.distance, 0.0) - 1e-4


def test_closed_grasp_force_closure_and_forces(closed_sphere):
    hand, syn, obj, res = closed_sphere
    g = Grasp(
        hand,
        res.posture,
        obj.centre,
        res.contacts.contacts,
        syn,
        k_stru=1000.0,
        k_ss=0.1,
        w_E=obj.w_E(),
    )
    fc = force_closure(g)
    assert fc.rank_G == 6 and fc.e_s >= 1 and fc.is_force_closure
    fo = optimize_forces(g, "f2")
    assert fo.status.has_solution
    # the forces hold the object's weight: G f = w_E = (0, 0, m g0, 0, 0, 0)
    np.testing.assert_allclose(g.G @ fo.f, [0, 0, 0.1 * 9.80665, 0, 0, 0], atol=1e-6)
    assert float(np.linalg.norm(fo.f)) >= 0.1 * 9.80665 / len(res.contacts.contacts)


def test_non_convex_mesh_torus_agrees_with_its_analytic_distance():
    """A torus is not convex: coal's BVH path. Distance of a small sphere (a fingertip) to the
    torus is sqrt((rho - R)^2 + z^2) - r - r_tip, to the mesh's chordal error."""
    R, r, r_tip = 0.04, 0.012, 0.006
    tor = trimesh.creation.torus(
        major_radius=R, minor_radius=r, major_sections=64, minor_sections=32
    )
    V, F = np.asarray(tor.vertices), np.asarray(tor.faces)
    # the mesh's vertices lie on the torus; its triangles deviate from it by at most the sagitta
    # of its sections (inside where the surface is convex, outside on the saddle of the hole)
    chord = R * (1 - np.cos(np.pi / 64)) + r * (1 - np.cos(np.pi / 32)) + 1e-6
    obj = GraspObject(Geom(GeomKind.MESH, [], np.eye(4), V, F))
    rng = np.random.default_rng(2)
    for _ in range(20):
        phi, theta = rng.uniform(0, 2 * np.pi, 2)
        gap = rng.uniform(0.001, 0.01)
        rho = R + (r + r_tip + gap) * np.cos(theta)
        p = np.array([rho * np.cos(phi), rho * np.sin(phi), (r + r_tip + gap) * np.sin(theta)])
        X = np.eye(4)
        X[:3, 3] = p
        pr = proximity(Geom(GeomKind.SPHERE, [r_tip], X), obj.geom)
        assert abs(pr.distance - gap) <= chord
        # the inward normal points from the tip towards the tube's centre circle
        c = R * np.array([np.cos(phi), np.sin(phi), 0.0])
        assert pr.n @ (c - p) / np.linalg.norm(c - p) > np.cos(np.radians(6))
    # the hole: a tip on the axis is nearer the inner equator, not the (absent) centre
    pr = proximity(Geom(GeomKind.SPHERE, [r_tip], np.eye(4)), obj.geom)
    assert abs(pr.distance - (R - r - r_tip)) <= chord


def test_closing_stops_at_limits_when_nothing_is_touched():
    hand, syn = paradigmatic_hand(), santello_synergies()
    far = sphere(0.02, [0.0, 0.3, -0.3])  # 40 cm away: no finger reaches it
    res = close_hand(hand, CapsuleLinks(hand), far, syn.q_mean, syn.S[:, 0], max_travel=0.3)
    assert res.contacts.contacts == () and res.touched == ()
    moved = syn.S[:, 0] != 0
    assert all(s == "limit" for s, m in zip(res.stopped_by, moved, strict=True) if m)
    assert np.max(np.abs(res.travel)) == pytest.approx(0.3, abs=1e-12)  # the largest mover
    # given limits narrower than max_travel stop the coordinates there
    lim = np.column_stack([syn.q_mean - 0.1, syn.q_mean + 0.1])
    res = close_hand(hand, CapsuleLinks(hand), far, syn.q_mean, syn.S[:, 0], limits=lim)
    assert np.max(np.abs(res.travel)) == pytest.approx(0.1, abs=1e-12)
    assert np.all(res.posture >= lim[:, 0] - 1e-12) and np.all(res.posture <= lim[:, 1] + 1e-12)
    with pytest.raises(InputError, match="closing direction: expected a nonzero direction"):
        close_hand(hand, CapsuleLinks(hand), far, syn.q_mean, np.zeros(15))


def test_open_mesh_has_no_centre_of_mass():
    box_mesh = trimesh.creation.box(extents=[0.02, 0.02, 0.02])
    F = np.asarray(box_mesh.faces)[:-2]  # drop two triangles: the mesh is open
    obj = GraspObject(Geom(GeomKind.MESH, [], np.eye(4), np.asarray(box_mesh.vertices), F))
    with pytest.raises(
        InputError,
        match="the mesh is not closed, so its centre of mass is "
        "undefined; give the object's centre_of_mass or centre",
    ):
        obj.centre  # noqa: B018


def test_dh_capsules_are_valid_geoms_around_the_limbs():
    """CapsuleLinks builds its capsules unchecked; each passes Geom's checks and spans its limb."""
    from synergrasp.model.kinematics import limb_segment

    hand, syn = paradigmatic_hand(), santello_synergies()
    x = syn.q_mean + np.random.default_rng(4).normal(0, 0.3, 15)
    frames = hand.finger_frames(x)
    shapes = CapsuleLinks(hand, 0.0085)(x)
    assert len(shapes) == 15  # 20 limbs less 5 of zero length (the abduction rows)
    for s in shapes:
        g = Geom(s.geom.kind, s.geom.size, s.geom.X_FG, name=s.geom.name)  # the checks pass
        a, b = limb_segment(hand.finger(s.finger), frames[s.finger], s.link)
        z, p = g.X_FG[:3, 2], g.X_FG[:3, 3]
        np.testing.assert_allclose([p - g.size[1] * z, p + g.size[1] * z], [a, b], atol=1e-12)
        assert g.size[0] == 0.0085
    with pytest.raises(InputError, match="link_radius"):
        CapsuleLinks(hand, 0.0)
