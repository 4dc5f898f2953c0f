"""Batched forward kinematics: ``Hand.link_poses_batch`` / ``Hand.kinematics_batch`` equal the
per-posture ``Hand.link_poses`` / ``Hand.kinematics`` (DH products for DH hands, the generic tree
walk for trees; joint axis points up to a shift along the axis) to 1e-13 absolute (poses in m, hands of ~0.1 m), on seeded random hands of both
DH conventions, coupled hands, a tree with a prismatic joint, a two-joint link and a moving root,
and the real Shadow hand against MuJoCo's ``mj_kinematics`` (1e-10 relative, as tests/test_hands.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.errors import InputError
from synergrasp.hands import paradigmatic_hand
from synergrasp.model.hand import Hand
from synergrasp.model.kinematics import DHConvention
from synergrasp.model.random import random_hand, random_transform
from synergrasp.model.tree import Joint, JointType, KinematicTree, Link

ATOL = 1e-13


def _axis(rng):
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def _tree_hand(rng) -> Hand:
    """A root with a joint, a two-joint link (revolute + prismatic), fixed links, branches."""
    tree = KinematicTree(
        (
            Link("palm", None, random_transform(rng), (Joint("r", axis=_axis(rng), ref=0.2),)),
            Link("a", "palm", random_transform(rng), (Joint("a1", axis=_axis(rng)),)),
            Link(
                "b",
                "a",
                random_transform(rng),
                (
                    Joint("b1", axis=_axis(rng), pos=rng.normal(size=3) * 0.01),
                    Joint("b2", JointType.PRISMATIC, _axis(rng), ref=-0.01),
                ),
                random_transform(rng),
            ),
            Link("tip", "b", random_transform(rng)),
            Link("c", "a", random_transform(rng), (Joint("c1", axis=_axis(rng)),)),
            Link("d", "palm", random_transform(rng), (Joint("d1", axis=_axis(rng)),)),
            # a prismatic joint at the depth of b and c: one slot mixing both joint types
            Link("e", "d", random_transform(rng), (Joint("e1", JointType.PRISMATIC, _axis(rng)),)),
        )
    )
    C = rng.normal(size=(tree.n_joints, 4))
    return Hand(tree=tree, coupling=C, offset=rng.normal(size=tree.n_joints) * 0.1)


def _check_against_single(hand: Hand, X: np.ndarray) -> None:
    X_PL, z, o = hand.kinematics_batch(X)
    assert X_PL.shape == (len(X), len(hand.link_names), 4, 4)
    np.testing.assert_array_equal(hand.link_poses_batch(X), X_PL)
    for b, x in enumerate(X):
        kin = hand.kinematics(x)
        np.testing.assert_allclose(X_PL[b], kin.X_PL, rtol=0, atol=ATOL)
        np.testing.assert_allclose(z[b], kin.z, rtol=0, atol=ATOL)
        # o: a point of each axis (a modified DH row's is o_i, the tree's the point before
        # Trans_z(d)): the same axis line, so the offset is along z
        np.testing.assert_allclose(np.cross(o[b] - kin.o, kin.z), 0.0, rtol=0, atol=ATOL)
        poses = hand.link_poses(x)
        for i, name in enumerate(hand.link_names):
            np.testing.assert_allclose(X_PL[b, i], poses[name], rtol=0, atol=ATOL)


@pytest.mark.parametrize("convention", list(DHConvention))
@pytest.mark.parametrize("seed", range(3))
def test_batched_fk_of_dh_hands_equals_the_dh_products(convention, seed):
    rng = np.random.default_rng(seed)
    hand = random_hand(rng, n_fingers=4, coupled=seed % 2 == 1, convention=convention)
    _check_against_single(hand, rng.uniform(-2.0, 2.0, (7, hand.n)))


def test_batched_fk_of_the_paradigmatic_hand():
    rng = np.random.default_rng(5)
    hand = paradigmatic_hand()
    _check_against_single(hand, rng.uniform(-1.0, 1.0, (9, hand.n)))


@pytest.mark.parametrize("seed", range(3))
def test_batched_fk_of_a_general_tree(seed):
    rng = np.random.default_rng(100 + seed)
    hand = _tree_hand(rng)
    _check_against_single(hand, rng.uniform(-1.5, 1.5, (6, hand.n)))


def test_evenly_spaced_levels_are_read_and_written_by_slices_bit_for_bit(monkeypatch):
    """The plan's evenly spaced link, parent and joint indices become slices (views, no
    gather or scatter); the poses and axes are those of the index arrays bit for bit, on the
    paradigmatic hand (every level evenly spaced) and general trees (some not)."""
    from synergrasp.model import kinematics_batch as kb

    assert kb._index(np.array([1, 5, 9])) == slice(1, 10, 4)
    assert kb._index(np.array([3])) == slice(3, 4, 1)
    for a in ([1, 2, 4], [-1], [4, 2], []):
        assert not isinstance(kb._index(np.array(a, int)), slice)
    rng = np.random.default_rng(7)
    for hand in (paradigmatic_hand(), _tree_hand(rng), _tree_hand(rng)):
        tree = hand.tree
        Q = rng.uniform(-1.5, 1.5, (11, tree.n_joints))
        tree.__dict__.pop("_batch_plan", None)
        fast = kb.tree_kinematics_batch(tree, Q)
        sliced = sum(isinstance(lv.at, slice) for lv in kb._plan(tree))
        tree.__dict__.pop("_batch_plan", None)
        with monkeypatch.context() as m:
            m.setattr(kb, "_index", lambda a: a)  # index arrays everywhere
            plain = kb.tree_kinematics_batch(tree, Q)
            tree.__dict__.pop("_batch_plan", None)
        assert sliced >= 1
        for u, w in zip(fast, plain, strict=True):
            np.testing.assert_array_equal(u, w)


def test_batched_fk_input_errors_and_empty_batch():
    hand = paradigmatic_hand()
    with pytest.raises(InputError, match=r"postures: expected shape \(any, 15\), got \(3, 14\)"):
        hand.link_poses_batch(np.zeros((3, 14)))
    with pytest.raises(InputError, match="postures: expected finite numbers"):
        hand.link_poses_batch(np.full((2, 15), np.nan))
    assert hand.link_poses_batch(np.zeros((0, 15))).shape == (0, len(hand.link_names), 4, 4)


def test_batched_fk_of_the_shadow_hand_equals_mujoco():
    mujoco = pytest.importorskip("mujoco")
    from synergrasp.hands.model_file import compile_model, load_hand, resolve_model_path

    file = "pkg://gymnasium-robotics/gymnasium_robotics/envs/assets/hand/reach.xml"
    model = compile_model(resolve_model_path(file))
    hand = load_hand(file, root="robot0:palm")
    rng = np.random.default_rng(11)
    lim = hand.coordinate_limits
    X = rng.uniform(lim[:, 0], lim[:, 1], (8, hand.n))
    X_PL = hand.link_poses_batch(X)
    r = model.body(hand.tree.root).id
    ids = [model.body(name).id for name in hand.link_names]
    for b, x in enumerate(X):
        data = mujoco.MjData(model)
        for name, q in zip(hand.joint_names, hand.joint_angles(x), strict=True):
            data.qpos[model.joint(name).qposadr[0]] = q
        mujoco.mj_kinematics(model, data)
        X_W = np.tile(np.eye(4), (model.nbody, 1, 1))
        X_W[:, :3, :3] = data.xmat.reshape(-1, 3, 3)
        X_W[:, :3, 3] = data.xpos
        expect = np.linalg.inv(X_W[r]) @ X_W[ids]
        np.testing.assert_allclose(X_PL[b], expect, rtol=1e-10, atol=1e-10)
    _check_against_single(hand, X[:3])
