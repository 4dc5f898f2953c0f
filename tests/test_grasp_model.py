"""G, J and K against independent routes: finite differences, duality, rigid motions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

from synergrasp import ContactType, Grasp, hand_jacobian
from synergrasp.linalg import skew
from synergrasp.model.contacts import Contact, contact_offsets
from synergrasp.model.grasp import ContactSpec
from synergrasp.model.hand import Hand
from synergrasp.model.kinematics import Finger
from synergrasp.model.random import random_transform


def test_grasp_matrix_transpose_is_contact_velocity(random_grasps):
    """G^T xi_E equals the finite-difference velocity, in each contact frame, of the contact
    points moved rigidly with the object (and the spin about n for soft fingers)."""
    rng = np.random.default_rng(7)
    for g in random_grasps:
        xi = rng.normal(size=6)
        v, omega = xi[:3], xi[3:]
        pred = g.G.T @ xi
        off = contact_offsets(g.resolved_contacts)
        h = 1e-6
        for i, c in enumerate(g.resolved_contacts):
            r = c.p_PC - g.p_PE

            def moved(t, r=r, p_PE=g.p_PE, v=v, omega=omega):
                return p_PE + t * v + expm(t * skew(omega)) @ r

            vel = (moved(h) - moved(-h)) / (2 * h)
            comp = c.R_PC.T @ vel
            if c.type is ContactType.FRICTIONLESS:
                want = comp[2:3]
            elif c.type is ContactType.SOFT_FINGER:
                want = np.concatenate([comp, [c.normal @ omega]])
            else:
                want = comp
            np.testing.assert_allclose(pred[off[i] : off[i + 1]], want, atol=1e-8)


def test_grasp_matrix_power_duality(random_grasps):
    """w_E . xi_E = f . (G^T xi_E): the wrench of f does the same work as f on the contacts."""
    rng = np.random.default_rng(3)
    for g in random_grasps:
        f, xi = rng.normal(size=g.c), rng.normal(size=6)
        assert (g.G @ f) @ xi == pytest.approx(f @ (g.G.T @ xi), rel=1e-12, abs=1e-12)


def _contact_point_fd_jacobian(g: Grasp) -> np.ndarray:
    """J by finite differences of forward kinematics, point fixed to its link, coupling applied."""
    hand, x = g.hand, g.posture
    rows = []
    frames0 = hand.finger_frames(x)
    h = 1e-6
    for c in g.resolved_contacts:
        T0 = frames0[c.finger][c.link]
        p_local = T0[:3, :3].T @ (c.p_PC - T0[:3, 3])
        cols_v, cols_w = [], []
        for j in range(hand.n):
            dx = np.zeros(hand.n)
            dx[j] = h
            Tp = hand.finger_frames(x + dx)[c.finger][c.link]
            Tm = hand.finger_frames(x - dx)[c.finger][c.link]
            vp = Tp[:3, :3] @ p_local + Tp[:3, 3]
            vm = Tm[:3, :3] @ p_local + Tm[:3, 3]
            cols_v.append((vp - vm) / (2 * h))
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
            cols_w.append(np.array([W[2, 1], W[0, 2], W[1, 0]]))
        Jv, Jw = np.array(cols_v).T, np.array(cols_w).T
        R = c.R_PC
        if c.type is ContactType.FRICTIONLESS:
            rows.append(R[:, 2:3].T @ Jv)
        elif c.type is ContactType.SOFT_FINGER:
            rows.append(np.vstack([R.T @ Jv, R[:, 2] @ Jw]))
        else:
            rows.append(R.T @ Jv)
    return np.vstack(rows)


def test_hand_jacobian_against_finite_differences(random_grasps, precision_grasp):
    for g in [*random_grasps, precision_grasp]:
        np.testing.assert_allclose(g.J, _contact_point_fd_jacobian(g), atol=2e-8)


def test_stiffness_symmetric_positive_definite(random_grasps):
    for g in random_grasps:
        K = g.K
        np.testing.assert_allclose(K, K.T, atol=1e-9 * np.abs(K).max())
        assert np.linalg.eigvalsh(K)[0] > 0
        # K^-1 = C_s + J C_q J^T, computed here independently
        np.testing.assert_allclose(
            np.linalg.inv(K), g.C_s_matrix + g.J @ g.C_q_matrix @ g.J.T, rtol=1e-9, atol=1e-15
        )


def _moved_scene(g: Grasp, T: np.ndarray) -> Grasp:
    """The same grasp with hand, contacts and object moved by the rigid transform T."""
    R, t = T[:3, :3], T[:3, 3]
    fingers = tuple(
        Finger(f.name, f.dh, T @ f.base, f.joint_names, f.convention, f.tip) for f in g.hand.fingers
    )
    hand = Hand(fingers, g.hand.coupling, g.hand.coordinate_names)
    contacts = []
    for c in g.resolved_contacts:
        contacts.append(Contact(c.finger, c.link, R @ c.p_PC + t, R @ c.R_PC, c.type))
    return dataclasses.replace(g, hand=hand, contacts=tuple(contacts), p_PE=R @ g.p_PE + t)


def _tangents_rotated(g: Grasp, rng) -> Grasp:
    contacts = []
    for c in g.resolved_contacts:
        a = rng.uniform(-np.pi, np.pi)
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        contacts.append(Contact(c.finger, c.link, c.p_PC, c.R_PC @ Rz, c.type))
    return dataclasses.replace(g, contacts=tuple(contacts))


def _frame_free(g: Grasp, s: int) -> dict:
    m = g.internal_forces(first=s)
    return {
        "ranks": m.ranks(),
        "sv_GKGt": np.linalg.svd(m.G @ m.K @ m.G.T, compute_uv=False),
        "eig_JtKJ": np.linalg.eigvalsh(m.J.T @ m.K @ m.J),
        # internal-force energy landscape: eigenvalues of E_s^T K^-1 E_s are basis-free
        "sv_Fs": np.linalg.svd(m.F_s, compute_uv=False),
    }


@pytest.mark.filterwarnings("ignore::synergrasp.UnitsWarning")  # scenes moved far from P
def test_rigid_motion_and_tangent_choice_leave_frame_free_quantities(random_grasps):
    rng = np.random.default_rng(11)
    for g in random_grasps:
        s = max(1, g.n // 2)
        ref = _frame_free(g, s)
        for other in (_moved_scene(g, random_transform(rng, 0.2)), _tangents_rotated(g, rng)):
            got = _frame_free(other, s)
            assert got["ranks"] == ref["ranks"]
            for k in ("sv_GKGt", "eig_JtKJ", "sv_Fs"):
                np.testing.assert_allclose(got[k], ref[k], rtol=1e-8, atol=1e-10 * ref[k].max())


def test_nearest_rule_contacts_follow_the_object(precision_grasp):
    """Moving the centre recomputes nearest-rule contacts; explicit contacts stay put."""
    g = precision_grasp
    g2 = dataclasses.replace(g, p_PE=g.p_PE + [0.005, 0, 0])
    for c1, c2 in zip(g.resolved_contacts, g2.resolved_contacts, strict=True):
        assert not np.allclose(c1.p_PC, c2.p_PC) or not np.allclose(c1.normal, c2.normal)
        np.testing.assert_allclose(
            c2.normal, (g2.p_PE - c2.p_PC) / np.linalg.norm(g2.p_PE - c2.p_PC)
        )
    c = g.resolved_contacts[0]
    spec = ContactSpec(c.finger, c.link, "hard_finger", c.p_PC, normal=c.normal)
    g3 = dataclasses.replace(g, contacts=(spec, *g.contacts[1:]))
    g4 = dataclasses.replace(g3, p_PE=g3.p_PE + 0.01)
    np.testing.assert_array_equal(g4.resolved_contacts[0].p_PC, c.p_PC)


def test_jacobian_coupling_is_joint_jacobian_times_C(precision_grasp):
    g = precision_grasp
    hand20 = Hand(g.hand.fingers)  # same fingers, every joint independent
    J20 = hand_jacobian(hand20, g.hand.joint_angles(g.posture), g.resolved_contacts)
    np.testing.assert_allclose(g.J, J20 @ g.hand.coupling, atol=1e-15)
