"""Synergies for another hand: object-based mapping (Gioioso et al. 2013) and a joint table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.hands.paradigmatic import paradigmatic_hand
from synergrasp.linalg import pinv
from synergrasp.model.hand import Hand
from synergrasp.model.random import random_finger
from synergrasp.model.synergies import santello_synergies
from synergrasp.model.synergy_mapping import (
    fingertip_jacobian,
    fingertips,
    joint_correspondence_mapping,
    object_based_mapping,
    virtual_object_matrix,
    virtual_sphere,
)

FINGERS = ("thumb", "index", "middle", "ring", "little")


def _scaled(hand: Hand, s: float) -> Hand:
    fingers = []
    for f in hand.fingers:
        dh = f.dh.copy()
        dh[:, [1, 3]] *= s
        base = f.base.copy()
        base[:3, 3] *= s
        fingers.append(dataclasses.replace(f, dh=dh, base=base, tip=f.tip * s))
    return Hand(tuple(fingers), hand.coupling, hand.coordinate_names, name=f"{hand.name} x{s}")


def test_virtual_sphere_motion_is_read_back_exactly():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(5, 3)) * 0.04
    o, r = virtual_sphere(P)
    A = virtual_object_matrix(P)
    nu = rng.normal(size=7)
    v = np.array([nu[:3] + np.cross(nu[3:6], p - o) + nu[6] * (p - o) / r for p in P]).ravel()
    np.testing.assert_allclose(A @ nu, v, atol=1e-15)
    np.testing.assert_allclose(pinv(A) @ v, nu, atol=1e-12)


def test_mapping_onto_a_scaled_paradigmatic_hand():
    human = paradigmatic_hand()
    syn = santello_synergies()
    x, S = syn.q_mean, syn.S[:, :4]
    s = 1.3
    robot = _scaled(human, s)
    np.testing.assert_allclose(fingertips(robot, x, FINGERS), s * fingertips(human, x, FINGERS))
    m = object_based_mapping(human, x, S, robot, x, FINGERS, FINGERS)
    assert m.scale == pytest.approx(s, rel=1e-12)
    # the paradigmatic middle finger has 2 coordinates (MM, MP): its fingertip cannot follow
    # every virtual-object motion, so even the hand mapped onto itself has a residual -- the
    # scaled copy has exactly the same one
    same = object_based_mapping(human, x, S, human, x, FINGERS, FINGERS)
    assert 0.0 < m.residual == pytest.approx(same.residual, rel=1e-6)
    # a similar hand needs the same joint motions: mapping onto the scaled copy equals mapping
    # onto the hand itself, J^+ P_A J S (the synergies' virtual-object-compatible part)
    np.testing.assert_allclose(m.S_r, same.S_r, atol=1e-9 * np.abs(same.S_r).max())
    J = fingertip_jacobian(human, x, FINGERS)
    A = virtual_object_matrix(fingertips(human, x, FINGERS))
    np.testing.assert_allclose(same.S_r, pinv(J) @ A @ pinv(A) @ J @ S, atol=1e-12)
    # the virtual-object motion of the robot's synergy is the hand's own, translations and
    # radius change x s, rotation kept
    A_r = virtual_object_matrix(fingertips(robot, x, FINGERS))
    nu_r = pinv(A_r) @ fingertip_jacobian(robot, x, FINGERS) @ m.S_r
    nu_same = pinv(A) @ J @ same.S_r
    np.testing.assert_allclose(nu_r, np.diag([s, s, s, 1, 1, 1, s]) @ nu_same, atol=1e-10)


def test_mapping_onto_a_random_dh_hand():
    rng = np.random.default_rng(12)
    human = paradigmatic_hand()
    syn = santello_synergies()
    robot = Hand(tuple(random_finger(rng, f"r{i}", 3) for i in range(5)), name="random")
    x_r = rng.uniform(-1, 1, robot.n)
    m = object_based_mapping(
        human, syn.q_mean, syn.S[:, :3], robot, x_r, FINGERS, [f.name for f in robot.fingers]
    )
    assert m.S_r.shape == (15, 3)
    assert m.residual < 1e-8  # 15 joints for 15 fingertip coordinates: reproduced exactly
    assert m.radius_r != pytest.approx(m.radius_h, rel=0.05)
    with pytest.raises(InputError, match="paired fingers"):
        object_based_mapping(human, syn.q_mean, syn.S, robot, x_r, FINGERS, ["r0"])


def test_joint_correspondence_table():
    S = santello_synergies().S[:, :3]
    names = santello_synergies().coordinate_names
    S_r = joint_correspondence_mapping(S, {"a": ("IM", 0.5), "b": "MM"}, names, ("a", "b", "c"))
    np.testing.assert_array_equal(S_r[0], 0.5 * S[names.index("IM")])
    np.testing.assert_array_equal(S_r[1], S[names.index("MM")])
    np.testing.assert_array_equal(S_r[2], 0.0)
    with pytest.raises(InputError, match="unknown human coordinate 'XX'"):
        joint_correspondence_mapping(S, {"a": "XX"}, names, ("a",))
