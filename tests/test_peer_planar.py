"""SoftGrasp's planar two-finger demo (shipped in data/) rebuilt as DH chains: structure checks.

The demo gives the fingers in product-of-exponentials form (axes z through the given points, tool
frames at the fingertips) and a disc of radius R = 1 m whose centre lies midway between the
fingertips. Two hard-finger contacts cannot resist a moment about the line joining them, so
rank G = 5; the one internal force is the squeeze along that line, and the fingers control it.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from synergrasp import ContactSpec, Finger, Grasp, Hand, UnitsWarning
from synergrasp._data import load_json


def _rz(angle, p):
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = p
    return T


def _peer_grasp(synergies=None):
    d = load_json("softgrasp_ijrr1_two_finger_planar.json")
    fingers = []
    for fd in d["fingers"]:
        o1, o2 = np.array(fd["joint_origins_P"], dtype=float)
        tip = np.array(fd["tool_g_st0_translation"], dtype=float)
        l1, l2 = o2 - o1, tip - o2
        a1 = np.arctan2(l1[1], l1[0])
        a2 = np.arctan2(l2[1], l2[0])
        dh = [[0.0, np.linalg.norm(l1), 0.0, 0.0], [0.0, np.linalg.norm(l2), a2 - a1, 0.0]]
        fingers.append(Finger(fd["name"], dh, _rz(a1, o1)))
    hand = Hand(tuple(fingers))
    centre = np.array(d["object"]["centre_inferred"])
    contacts = [ContactSpec(f.name, 2) for f in fingers]
    p = d["parameters"]
    with warnings.catch_warnings():  # a planar model of unit link lengths, not a human hand
        warnings.simplefilter("ignore", UnitsWarning)
        grasp = Grasp(
            hand,
            np.zeros(4),
            centre,
            contacts,
            synergies,
            k_stru=p["k_c_contact"],
            k_ss=p["k_q_joint"],
        )
    return d, grasp


def test_dh_rebuild_matches_the_tool_frames():
    d, g = _peer_grasp()
    frames = g.hand.finger_frames(np.zeros(4))
    for fd in d["fingers"]:
        np.testing.assert_allclose(
            frames[fd["name"]][-1, :3, 3], fd["tool_g_st0_translation"], atol=1e-12
        )
    # the nearest-point rule puts the contacts at the fingertips, normals along the squeeze line
    c1, c2 = g.resolved_contacts
    np.testing.assert_allclose(c1.normal, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(c2.normal, [-1, 0, 0], atol=1e-12)
    assert np.linalg.norm(c1.p_PC - g.p_PE) == pytest.approx(d["object"]["radius"])


def test_two_finger_squeeze_structure():
    _, g = _peer_grasp()
    m = g.internal_forces()
    assert m.ranks() == {
        "c": 6,
        "n": 4,
        "s": 4,
        "rank_G": 5,
        "h": 1,
        "e": 1,
        "e_s": 1,
        "p": 0,
        "p_s": 0,
    }
    # the internal force is the squeeze: equal normal components, no tangential ones
    E = m.E_s[:, 0] * np.sign(m.E_s[2, 0])
    np.testing.assert_allclose(E, [0, 0, 1 / np.sqrt(2), 0, 0, 1 / np.sqrt(2)], atol=1e-12)


def test_one_symmetric_closing_synergy_controls_the_squeeze():
    S = np.array([[1.0], [0.0], [-1.0], [0.0]]) / np.sqrt(2)  # both proximal joints close
    _, g = _peer_grasp(S)
    assert g.internal_forces(first=1).e_s == 1
    S_bad = np.array([[0.0], [0.0], [0.0], [0.0]])
    _, g = _peer_grasp(np.hstack([S_bad, S]))
    assert g.internal_forces(first=1).e_s == 0
