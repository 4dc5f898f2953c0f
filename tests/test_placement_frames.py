"""Contacts by (finger, link, fraction along the link) and palm-frame components."""

from __future__ import annotations

import json

import numpy as np
import pytest

import synergrasp
from synergrasp.cli.app import main
from synergrasp.errors import GraspFileError, InputError
from synergrasp.io.grasp_file import load_grasp
from synergrasp.linalg import skew
from synergrasp.model.contacts import contact_at_fraction, contact_frame
from synergrasp.model.frames import palm_components, palm_transform
from synergrasp.model.grasp import ContactSpec, Grasp
from synergrasp.model.kinematics import limb_segment
from synergrasp.model.random import random_grasp
from synergrasp.model.stiffness import contact_stiffness

from .conftest import EXAMPLES


def test_contact_at_fraction_is_on_the_link_and_moves_with_it():
    g = load_grasp(EXAMPLES / "precision_sphere.toml")
    hand, x = g.hand, g.posture
    f = hand.finger("index")
    for t in (0.0, 0.3, 1.0):
        c = contact_at_fraction(hand, x, "index", 3, t, g.p_PE)
        a, b = limb_segment(f, hand.finger_frames(x)["index"], 3)
        np.testing.assert_allclose(c.p_PC, a + t * (b - a), atol=1e-15)
        n = (g.p_PE - c.p_PC) / np.linalg.norm(g.p_PE - c.p_PC)
        np.testing.assert_allclose(c.normal, n, atol=1e-15)
    # fraction 1 of a link is fraction 0 of the next one (the joint between them)
    end = contact_at_fraction(hand, x, "index", 3, 1.0, g.p_PE).p_PC
    start = contact_at_fraction(hand, x, "index", 4, 0.0, g.p_PE).p_PC
    np.testing.assert_allclose(end, start, atol=1e-15)
    # its velocity is the point Jacobian's: the contact moves with joints 1..link
    spec = ContactSpec("index", 3, fraction=0.4)
    gr = Grasp(hand, x, g.p_PE, (spec,), synergies=g.synergies)
    c = gr.resolved_contacts[0]
    h = 1e-7
    dx = np.zeros(hand.n)
    dx[hand.coordinate_names.index("IM")] = h
    moved = Grasp(hand, x + dx, g.p_PE, (spec,)).resolved_contacts[0]
    v_fd = (moved.p_PC - c.p_PC) / h
    v_J = c.R_PC @ gr.J[:, hand.coordinate_names.index("IM")]
    np.testing.assert_allclose(v_J, v_fd, atol=1e-6)
    with pytest.raises(InputError, match=r"fraction: expected a number in \[0, 1\]"):
        ContactSpec("index", 3, fraction=1.5)


def test_fraction_in_a_grasp_file(tmp_path):
    text = (EXAMPLES / "precision_sphere.toml").read_text()
    g0 = load_grasp(EXAMPLES / "precision_sphere.toml")
    n_fixed = [0.0, 0.0, 1.0]
    text = text.replace(
        '[[contacts]]\nfinger = "index"\nlink = 4',
        '[[contacts]]\nfinger = "index"\nlink = 4\nfraction = 0.5\nnormal = [0.0, 0.0, 1.0]',
        1,
    )
    assert "fraction = 0.5" in text
    (tmp_path / "g.toml").write_text(text)
    # +z points away from this object's centre: the given normal is kept, and the sanity check
    # says so (it covers contacts placed by fraction too)
    with pytest.warns(synergrasp.ContactGeometryWarning, match="contact on 'index' link 4: the"):
        g = load_grasp(tmp_path / "g.toml")
    c = next(c for c in g.resolved_contacts if c.finger == "index")
    a, b = limb_segment(g.hand.finger("index"), g.hand.finger_frames(g.posture)["index"], 4)
    np.testing.assert_allclose(c.p_PC, 0.5 * (a + b), atol=1e-15)
    np.testing.assert_allclose(c.R_PC, contact_frame(n_fixed), atol=1e-15)
    assert len(g.resolved_contacts) == len(g0.resolved_contacts)
    (tmp_path / "g.toml").write_text(
        text.replace("fraction = 0.5", "fraction = 0.5\npoint = [0, 0, 0]")
    )
    with pytest.raises(GraspFileError) as exc:
        load_grasp(tmp_path / "g.toml")
    assert str(exc.value) == (
        "g.toml: contacts[1]: 'fraction' goes with placement 'fraction', not 'explicit'"
    )


def test_palm_frame_components():
    rng = np.random.default_rng(4)
    g = random_grasp(rng, n_contacts=3, types=["hf", "sf", "pc"], n_synergies=5)
    cs = g.resolved_contacts
    model = g.internal_forces()
    P = palm_components(cs, g.G, g.J, g.K, E_s=model.E_s)
    T = palm_transform(cs)
    np.testing.assert_allclose(T @ T.T, np.eye(g.c), atol=1e-14)
    # hard finger: SynGrasp's G block [I ; [p - e]x] and the point Jacobian in P
    np.testing.assert_allclose(
        P["G"][:, :3], np.vstack([np.eye(3), skew(cs[0].p_PC - g.p_PE)]), atol=1e-14
    )
    v = P["J"][:3]  # palm-frame velocity of contact 0 per coordinate
    np.testing.assert_allclose(v, cs[0].R_PC @ g.J[:3], atol=1e-14)
    # the same physics in both: wrenches, internal forces, K from palm-frame compliances
    f = rng.normal(size=g.c)
    np.testing.assert_allclose(P["G"] @ (T @ f), g.G @ f, atol=1e-14)
    np.testing.assert_allclose(P["G"] @ P["E_s"], 0, atol=1e-12)
    K_P = contact_stiffness(P["J"], T @ g.C_s_matrix @ T.T, g.C_q_matrix)
    np.testing.assert_allclose(K_P, P["K"], rtol=1e-10, atol=1e-10 * np.abs(g.K).max())


def test_analyze_json_has_palm_components(capsys):
    path = str(EXAMPLES / "precision_sphere.toml")
    assert main(["analyze", path, "--json", "--synergies", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    G_P, E_P = np.array(out["palm"]["G"]), np.array(out["palm"]["E_s"])
    np.testing.assert_allclose(G_P @ E_P, 0, atol=1e-12)
    g = load_grasp(path)
    c0 = g.resolved_contacts[0]
    np.testing.assert_allclose(
        G_P[:, :3], np.vstack([np.eye(3), skew(c0.p_PC - g.p_PE)]), atol=1e-12
    )
