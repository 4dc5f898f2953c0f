"""Forward kinematics of a :class:`~synergrasp.model.tree.KinematicTree` over many postures at once.

The same product as :meth:`KinematicTree.kinematics <synergrasp.model.tree.KinematicTree.kinematics>`
(see :mod:`synergrasp.model.tree`)::

    X_PL(q) = X_P,parent(q) · X_pre · M_1(q_1) · … · M_k(q_k) · X_post

evaluated for B joint vectors ``Q`` (B, n_joints) together: the joint motions ``M_j`` of all
joints and postures in one stacked Rodrigues formula, then the links one *depth level* at a
time (every link whose parent is already placed, a (B, L, 4, 4) stacked product per level), so
a hand of 5 fingers of 4 links costs about 5 stacked products, whatever B. DH hands are trees
(:func:`~synergrasp.model.kinematics.dh_links`), so the one evaluation serves both.

The joint axes ``z_j`` and points ``o_j`` (in P, the Jacobian's ingredients) come out of the same
pass: the joint frame J before joint j's motion, ``z_j = R_PJ axis_j``, ``o_j = X_PJ pos_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .tree import KinematicTree


@dataclass(frozen=True, eq=False)
class _Level:
    """Links of one depth: ``links`` (L,) indices, ``parents`` (L,) (-1: the root), ``pre`` and
    ``post`` (L, 4, 4), and per joint slot s the pair (positions in the level, joint indices)."""

    links: np.ndarray
    parents: np.ndarray
    pre: np.ndarray
    post: np.ndarray
    slots: tuple[tuple[np.ndarray, np.ndarray], ...]
    pre_I: bool
    post_I: bool


def _plan(tree: KinematicTree) -> tuple[_Level, ...]:
    """The levels of ``tree`` (cached on the tree: it is immutable)."""
    cached = tree.__dict__.get("_batch_plan")
    if cached is not None:
        return cached
    links = tree.links
    depth = np.zeros(len(links), dtype=int)
    first = np.zeros(len(links) + 1, dtype=int)  # first joint index of each link
    for i, lk in enumerate(links):
        if i:
            depth[i] = depth[tree.parent_index(i)] + 1
        first[i + 1] = first[i] + len(lk.joints)
    levels = []
    eye = np.eye(4)
    for d in range(int(depth.max()) + 1):
        idx = np.flatnonzero(depth == d)
        n_j = np.array([len(links[i].joints) for i in idx], dtype=int)
        slots = []
        for s in range(int(n_j.max()) if n_j.size else 0):
            where = np.flatnonzero(n_j > s)
            slots.append((where, first[idx[where]] + s))
        pre = np.array([links[i].X_pre for i in idx])
        post = np.array([links[i].X_post for i in idx])
        levels.append(
            _Level(
                idx,
                tree._parent[idx],
                pre,
                post,
                tuple(slots),
                bool(np.all(pre == eye)) and d > 0,
                bool(np.all(post == eye)),
            )
        )
    plan = tuple(levels)
    object.__setattr__(tree, "_batch_plan", plan)
    return plan


def motions_batch(tree: KinematicTree, Q: np.ndarray) -> np.ndarray:
    """``M_j(q_j)`` (B, n_joints, 4, 4) for joint values ``Q`` (B, n_joints) (rad or m)."""
    s = Q - tree._ref
    c, sn = np.cos(s)[..., None, None], np.sin(s)[..., None, None]
    R = c * np.eye(3) + sn * tree._skew + (1.0 - c) * tree._outer
    rev = tree._revolute
    M = np.zeros(Q.shape + (4, 4))
    M[..., 3, 3] = 1.0
    if rev.all():
        M[..., :3, :3] = R
        M[..., :3, 3] = tree._pos - (R @ tree._pos[:, :, None])[..., 0]
        return M
    M[..., :3, :3] = np.where(rev[:, None, None], R, np.eye(3))
    t_rev = tree._pos - (R @ tree._pos[:, :, None])[..., 0]
    M[..., :3, 3] = np.where(rev[:, None], t_rev, tree._axes * s[..., None])
    return M


def tree_kinematics_batch(
    tree: KinematicTree, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every link's pose and every joint's axis in P for B joint vectors.

    Parameters
    ----------
    tree : KinematicTree
    Q : ndarray, shape (B, n_joints)
        Joint values (rad, m for prismatic joints), already checked (finite floats).

    Returns
    -------
    X_PL : ndarray, shape (B, n_links, 4, 4)
        Link poses in the palm frame P (m), links in ``tree.link_names`` order.
    z : ndarray, shape (B, n_joints, 3)
        Unit joint axes in P.
    o : ndarray, shape (B, n_joints, 3)
        A point of each joint's axis in P (m).
    """
    B = Q.shape[0]
    M = motions_batch(tree, Q)
    X_PL = np.empty((B, len(tree.links), 4, 4))
    X_PJ = np.empty((B, tree.n_joints, 4, 4))  # each joint's frame J before its motion
    for lv in _plan(tree):
        if lv.parents[0] < 0:  # the root level (one link)
            X = np.broadcast_to(lv.pre, (B,) + lv.pre.shape).copy()
        elif lv.pre_I:
            X = X_PL[:, lv.parents]
        else:
            X = X_PL[:, lv.parents] @ lv.pre
        for where, jts in lv.slots:
            Xw = X[:, where]
            X_PJ[:, jts] = Xw
            X[:, where] = Xw @ M[:, jts]
        X_PL[:, lv.links] = X if lv.post_I else X @ lv.post
    R_PJ = X_PJ[..., :3, :3]
    z = (R_PJ @ tree._axes[:, :, None])[..., 0]
    o = (R_PJ @ tree._pos[:, :, None])[..., 0] + X_PJ[..., :3, 3]
    return X_PL, z, o
