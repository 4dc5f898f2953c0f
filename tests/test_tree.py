"""Kinematic trees without any simulator: DH fingers built as trees agree with the DH products,
tree Jacobians agree with finite differences of the tree's own forward kinematics (revolute
and prismatic joints, several joints on one link, off-axis joint points, reference values),
and the posture checks and limb rule of tree links."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.errors import InputError, ModelError
from synergrasp.model.contacts import Contact, contact_frame
from synergrasp.model.geometry import Geom, GeomKind
from synergrasp.model.hand import Hand
from synergrasp.model.hand_jacobian import hand_jacobian, joint_jacobian
from synergrasp.model.kinematics import (
    DHConvention,
    dh_link_name,
    forward_kinematics,
    joint_axes,
    point_jacobian,
)
from synergrasp.model.random import random_hand, random_transform
from synergrasp.model.tree import Joint, JointType, KinematicTree, Link


@pytest.mark.parametrize("convention", list(DHConvention))
@pytest.mark.parametrize("seed", range(4))
def test_dh_tree_equals_dh_products(convention, seed):
    """Two algorithms: the DH product T_P0 A_1 ... A_l and the tree X_pre M(q) X_post."""
    rng = np.random.default_rng(seed)
    hand = random_hand(rng, n_fingers=3, convention=convention)
    x = rng.uniform(-1.5, 1.5, hand.n)
    q = hand.joint_angles(x)
    kin = hand.tree.kinematics(q)  # the generic evaluation, not the hand's DH shortcut
    poses = dict(zip(hand.link_names, kin.X_PL, strict=True))
    np.testing.assert_allclose(np.stack(list(hand.link_poses(x).values())), kin.X_PL, atol=1e-14)
    for f in hand.fingers:
        T = forward_kinematics(f, q[hand.joint_slice(f.name)])
        z, o = joint_axes(f, T)
        sl = hand.joint_slice(f.name)
        for link in range(1, f.n_joints + 1):
            np.testing.assert_allclose(poses[dh_link_name(f.name, link)], T[link], atol=1e-14)
        np.testing.assert_allclose(kin.z[sl], z, atol=1e-14)
        # the tree's joint points lie on the DH joint axes
        np.testing.assert_allclose(np.cross(z, kin.o[sl] - o), 0.0, atol=1e-14)
        link = f.n_joints
        p = T[link, :3, 3] + rng.normal(scale=0.02, size=3)
        Jv, Jw = point_jacobian(f, q[sl], link, p)
        Jv_t, Jw_t = hand.tree.point_jacobian(kin, dh_link_name(f.name, link), p)
        np.testing.assert_allclose(Jv_t[:, sl], Jv, atol=1e-14)
        np.testing.assert_allclose(Jw_t[:, sl], Jw, atol=1e-14)
        assert not np.delete(Jv_t, np.arange(hand.n_joints)[sl], axis=1).any()


def _tree(rng) -> KinematicTree:
    """Palm + a chain with a 2-joint link (revolute then prismatic) + a branch, random axes."""

    def axis():
        a = rng.normal(size=3)
        return a / np.linalg.norm(a)

    geom = Geom(GeomKind.CAPSULE, [0.005, 0.01], random_transform(rng, 0.01), name="cap")
    return KinematicTree(
        (
            Link("palm"),
            Link(
                "a",
                "palm",
                random_transform(rng),
                (Joint("a1", pos=rng.normal(size=3) * 0.01, axis=axis(), ref=0.3),),
            ),
            Link(
                "b",
                "a",
                random_transform(rng),
                (
                    Joint("b1", axis=axis(), pos=rng.normal(size=3) * 0.01),
                    Joint("b2", JointType.PRISMATIC, axis(), ref=-0.01),
                ),
                random_transform(rng),
            ),
            Link("tip", "b", random_transform(rng), (), np.eye(4), (geom,)),
            Link("c", "a", random_transform(rng), (Joint("c1", axis=axis()),)),
        )
    )


@pytest.mark.parametrize("seed", range(5))
def test_tree_jacobian_against_finite_differences(seed):
    rng = np.random.default_rng(seed)
    tree = _tree(rng)
    q = rng.uniform(-1, 1, tree.n_joints)
    kin = tree.kinematics(q)
    h = 1e-6
    for link in ("a", "b", "tip", "c"):
        i = tree.link_index(link)
        p_L = rng.normal(scale=0.03, size=3)
        p_P = kin.X_PL[i, :3, :3] @ p_L + kin.X_PL[i, :3, 3]
        Jv, Jw = tree.point_jacobian(kin, link, p_P)
        for j in range(tree.n_joints):
            dq = np.zeros(tree.n_joints)
            dq[j] = h
            Xp, Xm = tree.kinematics(q + dq).X_PL[i], tree.kinematics(q - dq).X_PL[i]
            dp = ((Xp[:3, :3] - Xm[:3, :3]) @ p_L + Xp[:3, 3] - Xm[:3, 3]) / (2 * h)
            dR = (Xp[:3, :3] - Xm[:3, :3]) / (2 * h) @ kin.X_PL[i, :3, :3].T
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            np.testing.assert_allclose(Jv[:, j], dp, atol=1e-8)
            np.testing.assert_allclose(Jw[:, j], w, atol=1e-8)
    assert not tree.point_jacobian(kin, "palm", [0.1, 0, 0])[0].any()
    # joints of the other branch do not move a link
    assert not tree.point_jacobian(kin, "c", kin.X_PL[4, :3, 3])[0][:, 1:3].any()


def test_affine_coupling_and_coordinate_jacobian():
    rng = np.random.default_rng(3)
    tree = _tree(rng)
    C = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0.5, 0], [0, 0, 1.0]])  # b2 = 0.5 b1 + 0.002
    q0 = np.array([0.0, 0.0, 0.002, 0.0])
    hand = Hand(coupling=C, coordinate_names=("a1", "b1", "c1"), tree=tree, offset=q0)
    x = np.array([0.2, -0.4, 0.7])
    np.testing.assert_allclose(hand.joint_angles(x), C @ x + q0)
    p = hand.link_poses(x)["tip"][:3, 3]
    contact = Contact("", "tip", p, contact_frame(np.array([0.0, 0.0, 1.0])))
    np.testing.assert_allclose(
        hand_jacobian(hand, x, [contact]), joint_jacobian(hand, x, [contact]) @ C, atol=1e-15
    )
    assert hand.finger_names == ("a",)
    assert hand.chains["a"] == ("a", "b", "tip", "c")


def test_limits_and_limb_rule():
    tree = KinematicTree(
        (
            Link("palm"),
            Link("p", "palm", np.eye(4), (Joint("j1", axis=[1.0, 0, 0], limits=[0.0, 1.0]),)),
            Link(
                "d",
                "p",
                random_transform(np.random.default_rng(0)),
                (Joint("j2", axis=[1.0, 0, 0], limits=[-0.5, 2.0]),),
                np.eye(4),
                (Geom(GeomKind.CAPSULE, [0.005, 0.01], _trans(0, 0, 0.012)),),
            ),
        )
    )
    hand = Hand(coupling=np.array([[1.0], [2.0]]), coordinate_names=("x",), tree=tree)
    np.testing.assert_allclose(hand.coordinate_limits, [[0.0, 1.0]])  # j2 = 2 x <= 2
    assert hand.limit_violations([0.5]) == []
    assert hand.limit_violations([1.2]) == [
        "joint 'j1' at 1.2 is outside its limits [0, 1]",
        "joint 'j2' at 2.4 is outside its limits [-0.5, 2]",
    ]
    a, b = hand.limb_segment([0.3], "", "p")  # one child: origin to the child's origin
    np.testing.assert_allclose(b, hand.link_poses([0.3])["d"][:3, 3])
    a, b = hand.limb_segment([0.3], "", "d")  # a leaf: to the capsule's far axis end
    X = hand.link_poses([0.3])["d"]
    np.testing.assert_allclose(a, X[:3, 3], atol=1e-15)
    np.testing.assert_allclose(b, X[:3, :3] @ [0, 0, 0.022] + X[:3, 3], atol=1e-15)
    bare = KinematicTree((Link("palm"), Link("q", "palm", np.eye(4), (Joint("j"),))))
    with pytest.raises(ModelError, match=r"contact on link 'q': the link has 0 child links and no"):
        Hand(tree=bare).limb_segment([0.0], "", "q")
    with pytest.raises(InputError, match=r"link: expected one of 'palm', 'p', 'd', got 'nope'"):
        hand.resolve_link("", "nope")
    with pytest.raises(InputError, match=r"finger: hand 'hand' has no DH fingers"):
        hand.resolve_link("index", 2)


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T
