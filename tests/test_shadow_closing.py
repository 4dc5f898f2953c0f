"""Closing the real Shadow hand (MJCF, gymnasium-robotics wheel) on a cylinder: a power grasp.

examples/grasps/shadow_cylinder_power.toml closes the open hand along a direction in the
coordinates that flexes every finger's two flexion coordinates (J2, J1; J0 follows J1) and
lifts, rotates and curls the thumb (THJ4, THJ3, THJ1, THJ0), around a 40 mm cylinder across
the palm 0.2 mm in front of its face, with palm contacts on. The identity "synergies" of this
hand carry no closing meaning, hence a direction, not ``synergy = 1``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("coal")
pytest.importorskip("trimesh")

from synergrasp import force_closure
from synergrasp.hands.paradigmatic import paradigmatic_hand
from synergrasp.io.grasp_file import load_grasp_setup
from synergrasp.model.kinematics import dh_link_name
from synergrasp.objects import TOLERANCE, CapsuleLinks, ModelLinks, close_hand
from synergrasp.objects.closing import _drivers

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "shadow_cylinder_power.toml"
R, L, AXIS, POINT = 0.02, 0.08, np.array([1.0, 0.0, 0.0]), np.array([-0.01, -0.0313, 0.08])


@pytest.fixture(scope="module")
def power():
    try:
        return load_grasp_setup(EXAMPLE)
    except Exception as exc:  # the wheel with the model file is not installed
        if "gymnasium-robotics" in str(exc) or "gymnasium_robotics" in str(exc):
            pytest.skip(str(exc))
        raise


def test_closing_the_shadow_hand_on_a_cylinder_gives_a_power_grasp(power):
    g, closing = power.grasp, power.search.result
    hand = g.hand
    contacts = g.resolved_contacts
    chains = {hand.chain_of(c.link) for c in contacts}
    # 10 links touch: the palm and the little finger's metacarpal (palm_contacts = true), the
    # proximal phalanges of the index, ring and little fingers and the thumb's, and the
    # distal phalanges of all four fingers
    assert sorted(c.link for c in contacts) == sorted(
        f"robot0:{n}"
        for n in (
            "palm lfmetacarpal ffproximal rfproximal lfproximal thproximal "
            "ffdistal mfdistal rfdistal lfdistal"
        ).split()
    )
    assert all(c.finger == "" for c in contacts)  # tree links are named by themselves
    assert len(contacts) >= 4 and len(chains - {None}) == 5 and None in chains  # palm: root
    assert closing.contacts.max_penetration <= TOLERANCE
    assert hand.limit_violations(closing.posture) == []  # the MJCF joint limits hold
    rims = []
    for c in contacts:  # on the cylinder: 20 mm from its axis, normal radial inward on its side
        a = (c.p_PC - POINT) @ AXIS
        r_vec = (c.p_PC - POINT) - a * AXIS
        assert np.linalg.norm(r_vec) == pytest.approx(R, abs=1e-6) and abs(a) <= L / 2 + 1e-9
        n_r = c.normal - (c.normal @ AXIS) * AXIS  # the normal's radial part: along -r_vec
        # GJK's distance tolerance (1e-10 m) fixes a witness point's angle on the circle only to
        # about sqrt(2e-10 / R) = 1e-4 rad where the link's surface nearly follows the cylinder's
        # (the flat palm along a line of it; measured largest: 1.7e-4 rad), hence 5e-4
        np.testing.assert_allclose(
            n_r / np.linalg.norm(n_r), -r_vec / np.linalg.norm(r_vec), atol=5e-4
        )
        if abs(a) < L / 2 - 1e-9:  # on the side: radial
            assert abs(c.normal @ AXIS) < 5e-4
        else:  # on the rim of its end: tilted into the object
            rims.append(c.link)
            assert np.sign(c.normal @ AXIS) == -np.sign(a)
    # the bar ends at x = 30 mm; the index finger (x = 33 mm) and the thumb close on its rim
    assert sorted(rims) == ["robot0:ffdistal", "robot0:ffproximal", "robot0:thproximal"]


def test_each_coordinate_stops_on_a_link_it_moves_or_at_its_joint_limit(power):
    hand, closing = power.grasp.hand, power.search.result
    lim = hand.coordinate_limits
    d = np.array([0, 1, 1, 0, 1, 1, 0, 1, 1, 0, 0, 1, 1, 0.5, 1, 0, 0.5, -1], float)
    shapes = {s.name: s for s in ModelLinks(hand, palm_contacts=True)(closing.posture)}
    for j, why in enumerate(closing.stopped_by):
        if d[j] == 0:
            assert why == "" and closing.travel[j] == 0.0
        elif why == "limit":  # THJ1 at its joint limit 0.524, THJ0 at max_travel -pi/2
            assert min(abs(closing.posture[j] - lim[j])) < 1e-12 or abs(
                closing.travel[j]
            ) == pytest.approx(np.pi / 2, abs=1e-12)
        else:
            assert _drivers(hand, shapes[why])[j] and why in closing.touched
    assert [hand.coordinate_names[j] for j in closing.limited] == ["robot0:THJ1", "robot0:THJ0"]


def test_ranks_and_force_closure_of_the_power_grasp(power):
    g = power.grasp
    m = g.internal_forces()
    r = m.ranks()
    # c = 3 k for k = 10 hard-finger contacts; rank G = 6 (contacts around the cylinder and on
    # the palm, not on one line); h = c - rank G; S is the identity (s = n = 18), so e_s = e.
    assert (r["c"], r["rank_G"], r["h"], r["e"], r["e_s"]) == (30, 6, 24, 15, 15)
    assert np.linalg.svd(g.G, compute_uv=False)[-1] > 0.05  # rank 6 far from singular
    # independent: the active internal forces K J dq off range(K G^T), with K invertible, have
    # dimension rank [J, G^T] - rank G (18 hand coordinates, 3 of whose motions the object
    # follows rigidly)
    assert np.linalg.matrix_rank(np.hstack([g.J, g.G.T]), tol=1e-9) - 6 == r["e"]
    fc = force_closure(g)
    assert fc.is_force_closure and fc.rank_G == 6 and fc.e_s == 15
    assert fc.margin == pytest.approx(0.02915, rel=2e-3)  # CLI closure: t* = 0.0291502


def test_without_palm_contacts_the_palm_is_reported_and_gives_no_contact(power):
    hand, closing = power.grasp.hand, power.search.result
    plain = ModelLinks(hand)(closing.posture)
    palm = [s for s in plain if s.name in ("robot0:palm", "robot0:lfmetacarpal")]
    assert palm and all(s.finger is None for s in palm if s.name == "robot0:palm")
    from synergrasp.objects import contacts_from_geometry

    gc = contacts_from_geometry(plain, power.object)
    names = [c.link for c in gc.contacts]
    assert "robot0:palm" not in names and len(names) == 9  # lfmetacarpal moves (LFJ4)
    assert "robot0:palm" in [ld.name for ld in gc.touching]


def test_tree_rule_for_drivers_equals_the_dh_rule_on_the_paradigmatic_hand():
    hand = paradigmatic_hand()
    for s in CapsuleLinks(hand)(np.zeros(hand.n)):
        tree = replace(s, finger="", link=dh_link_name(s.finger, s.link))
        np.testing.assert_array_equal(_drivers(hand, s), _drivers(hand, tree))


def test_closing_respects_the_model_files_joint_limits(power):
    hand = power.grasp.hand
    obj = power.object
    d = np.zeros(hand.n)
    j = list(hand.coordinate_names).index("robot0:THJ1")
    d[j] = 1.0  # bend the thumb's middle joint only: it reaches its MJCF limit 0.524 rad
    res = close_hand(hand, ModelLinks(hand), obj, np.zeros(hand.n), d, sign=1)
    assert res.stopped_by[j] == "limit" and res.touched == ("robot0:palm", "robot0:lfmetacarpal")
    assert res.posture[j] == pytest.approx(0.524, abs=1e-12)  # below max_travel pi/2
    np.testing.assert_array_equal(np.delete(res.posture, j), 0.0)
    wide = close_hand(
        hand,
        ModelLinks(hand),
        obj,
        np.zeros(hand.n),
        d,
        sign=1,
        limits=np.tile([-np.pi, np.pi], (hand.n, 1)),
    )  # without the file's limits: max_travel
    assert wide.posture[j] == pytest.approx(np.pi / 2, abs=1e-12)


def test_the_planner_accepts_the_shadow_hand(power, tmp_path):
    """Before, the planner's template contact named a DH finger and a tree hand raised; now each
    candidate is closed with the hand's own shapes and gets a status (identity synergies give
    pre-shapes of no grasping meaning, so no candidate need be force-closure)."""
    import warnings

    from synergrasp.plan import plan_grasps

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pre-shapes outside the joint limits are warned of
        res = plan_grasps(EXAMPLE, None, 2, "f2", budget=4, method="random", out=tmp_path / "p")
    assert res.evaluated == 4 and res.accepted + sum(res.reasons.values()) == 4
    assert res.problem.direction == (0, 1, 1, 0, 1, 1, 0, 1, 1, 0, 0, 1, 1, 0.5, 1, 0, 0.5, -1)
    assert res.problem.shapes.palm_contacts  # [contact_search] palm_contacts = true
