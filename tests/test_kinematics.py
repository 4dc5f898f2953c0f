"""Forward kinematics and point Jacobians: reference fingertips and finite differences."""

from __future__ import annotations

import json

import numpy as np
import pytest

from synergrasp import DHConvention, Finger, forward_kinematics, paradigmatic_hand, point_jacobian
from synergrasp._data import load_json
from synergrasp.linalg import skew
from synergrasp.model.kinematics import dh_transform, limb_segment
from synergrasp.model.random import random_finger
from synergrasp.model.synergies import santello_synergies


def test_dh_products_written_in_docstring():
    alpha, a, theta, d = 0.3, 0.02, -0.7, 0.01

    def rz(t):
        T = np.eye(4)
        T[:2, :2] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
        return T

    def rx(t):
        T = np.eye(4)
        T[1:3, 1:3] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
        return T

    def tr(v):
        T = np.eye(4)
        T[:3, 3] = v
        return T

    std = rz(theta) @ tr([0, 0, d]) @ tr([a, 0, 0]) @ rx(alpha)
    mod = rx(alpha) @ tr([a, 0, 0]) @ rz(theta) @ tr([0, 0, d])
    np.testing.assert_allclose(
        dh_transform(alpha, a, theta, d, DHConvention.STANDARD), std, atol=1e-15
    )
    np.testing.assert_allclose(
        dh_transform(alpha, a, theta, d, DHConvention.MODIFIED), mod, atol=1e-15
    )


@pytest.mark.parametrize("key", ["q_zero", "q_mean_qm20"])
def test_paradigmatic_fingertips_match_reference(key):
    """Fingertips of the 20-joint hand against the data file's reference (given to 1 µm)."""
    ref = load_json("paradigmatic_hand_syngrasp20.json")["reference_fingertips_mm"][key]
    hand = paradigmatic_hand("syngrasp20")
    x = np.zeros(15) if key == "q_zero" else santello_synergies().q_mean
    frames = hand.finger_frames(x)
    for name, T in frames.items():
        np.testing.assert_allclose(T[-1, :3, 3], np.array(ref[name]) * 1e-3, atol=6e-7)


def test_coupling_reproduces_syngrasp_posture():
    """C x_mean = qm20 and C S15 = S20 exactly (the data file's claim, checked here)."""
    d = load_json("santello_synergies.json")
    hand = paradigmatic_hand("syngrasp20")
    sb = santello_synergies()
    np.testing.assert_array_equal(hand.joint_angles(sb.q_mean), d["qm20_mean_posture"]["data"])
    np.testing.assert_allclose(hand.coupling @ sb.S, d["S20x15_syngrasp"]["data"], atol=1e-15)
    assert np.max(np.abs(sb.S.T @ sb.S - np.eye(15))) < 3e-15


def test_table3_variant_structure():
    hand = paradigmatic_hand("table3")
    assert hand.n_joints == 15 and hand.n == 15
    assert [f.n_joints for f in hand.fingers] == [4, 3, 2, 3, 3]
    np.testing.assert_array_equal(hand.fingers[0].dh[:, 0], [-np.pi / 2, 0, 0, 0])
    x = santello_synergies().q_mean
    # moving LA (relative) turns the little finger only; moving RA turns ring and little
    T0 = hand.finger_frames(x)
    dx = np.zeros(15)
    dx[hand.coordinate_names.index("LA")] = 0.1
    T1 = hand.finger_frames(x + dx)
    np.testing.assert_allclose(T1["ring"], T0["ring"])
    assert not np.allclose(T1["little"], T0["little"])
    q = hand.joint_angles(x + dx)
    qr = hand.joint_angles(x + 0.1 * np.eye(15)[hand.coordinate_names.index("RA")])
    j_la = hand.joint_names.index("LA_abs")
    assert q[j_la] == pytest.approx(x[9] + x[12] + 0.1)
    assert qr[j_la] == pytest.approx(x[9] + x[12] + 0.1)
    # merged PIP+DIP limb: its length is a_PIP + a_DIP of the 20-joint hand
    idx = hand.finger("index")
    a, b = limb_segment(idx, T0["index"], 3)
    assert np.linalg.norm(b - a) == pytest.approx(0.030 + 0.015, abs=1e-12)
    # thumb chosen as SynGrasp's: same thumb tip as the 20-joint hand
    h3s = paradigmatic_hand("table3", thumb="syngrasp")
    h20 = paradigmatic_hand()
    np.testing.assert_allclose(
        h3s.finger_frames(x)["thumb"][-1], h20.finger_frames(x)["thumb"][-1], atol=1e-15
    )


def _point_on_link(finger, q, link, p_local):
    T = forward_kinematics(finger, q)[link]
    return T[:3, :3] @ p_local + T[:3, 3], T[:3, :3]


@pytest.mark.parametrize("convention", list(DHConvention))
@pytest.mark.parametrize("seed", range(5))
def test_point_jacobian_against_finite_differences(convention, seed):
    rng = np.random.default_rng(seed)
    finger = random_finger(rng, "f", int(rng.integers(2, 6)), convention)
    q = rng.uniform(-np.pi, np.pi, finger.n_joints)
    for link in range(1, finger.n_joints + 1):
        p_local = rng.normal(scale=0.02, size=3)
        p, R = _point_on_link(finger, q, link, p_local)
        Jv, Jw = point_jacobian(finger, q, link, p)
        h = 1e-6
        for j in range(finger.n_joints):
            dq = np.zeros(finger.n_joints)
            dq[j] = h
            pp, Rp = _point_on_link(finger, q + dq, link, p_local)
            pm, Rm = _point_on_link(finger, q - dq, link, p_local)
            np.testing.assert_allclose(Jv[:, j], (pp - pm) / (2 * h), atol=1e-9)
            W = (Rp - Rm) / (2 * h) @ R.T  # = [omega]x
            np.testing.assert_allclose(skew(Jw[:, j]), W, atol=1e-8)
        if link < finger.n_joints:
            assert np.all(Jv[:, link:] == 0.0) and np.all(Jw[:, link:] == 0.0)


def test_finger_validation_messages():
    with pytest.raises(ValueError, match=r"finger 'f' dh: expected shape \(any, 4\), got \(2, 3\)"):
        Finger("f", np.zeros((2, 3)))
    with pytest.raises(
        ValueError, match=r"finger 'f' dh: expected finite numbers, got nan at index \(0, 1\)"
    ):
        Finger("f", [[0.0, np.nan, 0.0, 0.0]])
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(
        ValueError, match=r"finger 'f' base\[:3, :3\]: expected an orthonormal 3x3 rotation"
    ):
        Finger("f", [[0.0, 0.01, 0.0, 0.0]], bad)
    with pytest.raises(
        ValueError, match=r"finger 'f' joint_names: expected 1 names \(one per DH row\), got 2"
    ):
        Finger("f", [[0.0, 0.01, 0.0, 0.0]], joint_names=("a", "b"))
    f = Finger("f", [[0.0, 0.01, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"finger 'f' link: expected an integer 1..1, got 2"):
        f.check_link(2)
    with pytest.raises(ValueError, match=r"finger 'f' q: expected shape \(1\), got \(2,\)"):
        forward_kinematics(f, [0.0, 1.0])
    assert json.dumps(f.joint_names) == '["f1"]'
