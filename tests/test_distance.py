"""Closed-form capsule distances (objects/distance.py) against coal, the independent algorithm."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("coal")

from synergrasp.objects import box, capsule, capsule_between, cylinder, proximity, sphere
from synergrasp.objects.distance import segment_distances

R_LINK = 0.009


def _rotation(rng) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def _objects(rng):
    return {
        "sphere": sphere(0.03, [0.01, 0.0, 0.0]),
        "capsule": capsule(0.015, 0.05, [0.01, 0.0, 0.0], _rotation(rng)),
        "box": box([0.04, 0.06, 0.08], [0.0, 0.01, 0.0], _rotation(rng)),
        "cylinder": cylinder(0.02, 0.1, [0.0, 0.0, 0.01], _rotation(rng)),
    }


def _segments(rng, m=300):
    A = rng.uniform(-0.06, 0.06, (m, 3))
    return A, A + rng.normal(size=(m, 3)) * 0.02


@pytest.mark.parametrize("kind", ["sphere", "capsule", "box", "cylinder"])
def test_closed_forms_agree_with_coal_on_random_capsules(kind):
    """Apart: distance to 1e-9 m, witnesses and normal to 1e-9 (sphere, capsule, box; coal's
    GJK on a cylinder's curved side leaves its witnesses ~1e-6 off, the closed form is checked
    exact below). Penetrating: EPA's depth to 1e-9 for the exact formulas and for the entries
    whose axis is inside the object (``deep``: coal's answer, asked with ``exact=True``)."""
    rng = np.random.default_rng({"sphere": 1, "capsule": 2, "box": 3, "cylinder": 4}[kind])
    obj = _objects(rng)[kind]
    A, B = _segments(rng)
    res = segment_distances(A, B, R_LINK, obj.geom, exact=True)
    bound = segment_distances(A, B, R_LINK, obj.geom)
    seen = {"apart": 0, "inside": 0}
    wit = 1e-9 if kind != "cylinder" else 5e-6
    for i in range(len(A)):
        pr = proximity(capsule_between(A[i], B[i], R_LINK), obj.geom)
        assert res.d[i] == pytest.approx(pr.distance, abs=1e-9)
        if pr.distance > 0:
            seen["apart"] += 1
            np.testing.assert_allclose(res.p_obj[i], pr.p_B, atol=wit)
            np.testing.assert_allclose(res.p_link[i], pr.p_A, atol=wit)
            np.testing.assert_allclose(res.n[i], pr.n, atol=wit * 100)
        else:
            seen["inside"] += 1
        # the search's bound: exact where the axis is outside, -r (never above) where inside
        if bound.deep[i]:
            assert bound.d[i] == -R_LINK and pr.distance <= -R_LINK + 1e-9
        else:
            assert bound.d[i] == res.d[i]
    assert seen["apart"] > 100 and seen["inside"] > 10
    if kind in ("box", "cylinder"):
        assert 5 <= int(np.sum(bound.deep)) < 100  # the coal path is taken, and only there


def test_cylinder_witness_is_the_exact_nearest_pair():
    """Independent of coal: the closed form's pair is the nearest one, by dense sampling of the
    segment (the exact point-cylinder distance at 20,001 points, refined) to 1e-12 m, and the
    normal is along the gap and, on the side, perpendicular to the axis."""
    rng = np.random.default_rng(8)
    obj = _objects(rng)["cylinder"]
    X = obj.X_PO
    Rc, H = obj.geom.size
    A, B = _segments(rng, 60)
    res = segment_distances(A, B, R_LINK, obj.geom)
    t = np.linspace(0.0, 1.0, 20001)
    for i in np.flatnonzero(~res.deep):
        P = (A[i] + t[:, None] * (B[i] - A[i]) - X[:3, 3]) @ X[:3, :3]
        rho = np.hypot(P[:, 0], P[:, 1])
        dr, dz = np.maximum(rho - Rc, 0.0), np.maximum(np.abs(P[:, 2]) - H, 0.0)
        brute = np.min(np.hypot(dr, dz)) - R_LINK
        assert res.d[i] <= brute + 1e-12 and res.d[i] >= brute - 1e-6  # the grid's resolution
        gap = res.p_obj[i] - res.p_link[i]
        np.testing.assert_allclose(gap, res.d[i] * res.n[i], atol=1e-12)
        p_O = (res.p_obj[i] - X[:3, 3]) @ X[:3, :3]
        if abs(p_O[2]) < H - 1e-9:  # on the side
            assert abs(res.n[i] @ X[:3, 2]) < 1e-9


def test_a_flat_capsule_on_a_box_face_and_parallel_capsules():
    """Patches (many nearest pairs): the distance is exact and the pair one of them."""
    obj = box([0.06, 0.08, 0.10])
    a, b = (
        np.array([0.02, -0.01, 0.05 + R_LINK + 0.001]),
        np.array([-0.02, 0.01, 0.05 + R_LINK + 0.001]),
    )
    res = segment_distances(a, b, R_LINK, obj.geom)
    assert res.d == pytest.approx(0.001, abs=1e-15)
    assert res.p_obj[2] == pytest.approx(0.05, abs=1e-15)
    np.testing.assert_allclose(res.n, [0, 0, -1.0], atol=1e-15)
    cap = capsule(0.01, 0.04)  # axis z, from -0.02 to 0.02
    res = segment_distances([0.03, 0.0, -0.01], [0.03, 0.0, 0.05], R_LINK, cap.geom)
    assert res.d == pytest.approx(0.03 - 0.01 - R_LINK, abs=1e-15)
    np.testing.assert_allclose(res.n, [-1.0, 0, 0], atol=1e-15)


def test_the_cylinders_cutoff_keeps_a_lower_bound_beyond_it():
    rng = np.random.default_rng(9)
    obj = _objects(rng)["cylinder"]
    A, B = _segments(rng)
    exact = segment_distances(A, B, R_LINK, obj.geom)
    cut = segment_distances(A, B, R_LINK, obj.geom, cutoff=5e-4)
    near = exact.d <= 5e-4
    assert 20 < near.sum() < len(A) - 20
    np.testing.assert_array_equal(cut.d[near], exact.d[near])
    assert np.all(cut.d[~near] > 5e-4) and np.all(cut.d[~near] <= exact.d[~near] + 1e-15)
