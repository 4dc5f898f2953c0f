"""Forward kinematics of a :class:`~synergrasp.model.tree.KinematicTree` over many postures at once.

The same product as :meth:`KinematicTree.kinematics <synergrasp.model.tree.KinematicTree.kinematics>`
(see :mod:`synergrasp.model.tree`)::

    X_PL(q) = X_P,parent(q) · X_pre · M_1(q_1) · … · M_k(q_k) · X_post

evaluated for B joint vectors ``Q`` (B, n_joints) together. Each joint's motion is written as a
turn about (or a shift along) the z axis between two constants,
``M = Trans(pos) Rot(axis, u) Trans(-pos) = (Trans(pos) A) Rot_z(u) (A^T Trans(-pos))`` with A a
rotation taking z to the axis, so that a link's pose is ``X_P,parent C_0 Z_1 C_1 … Z_k C_k``
with constant ``C_i``: right-multiplying by ``Rot_z(u)`` only turns the first two columns
(``c col_0 + s col_1``, ``c col_1 - s col_0``, elementwise over all postures), and a shift along z
adds ``u col_2`` to the origin. The links are evaluated one *depth level* at a time (every link
whose parent is already placed: a (B, L, 4, 4) stacked product with the constants per level),
so a hand of 5 fingers of 4 links costs about 5 stacked products, whatever B. DH hands are trees
(:func:`~synergrasp.model.kinematics.dh_links`), so the one evaluation serves both.

The joint axes ``z_j`` and points ``o_j`` (in P, the Jacobian's ingredients) are read off the
same pass: before joint j's turn the frame ``X_P,parent C_0 … C_{j-1}`` has its z axis on the
joint's axis and its origin at ``pos_j``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np

from .tree import JointType, KinematicTree


@dataclass(frozen=True, eq=False)
class _Slot:
    """Joint ``s`` of the links of a level that have one: their positions ``where`` in the
    level, the joints ``jts``, which are ``prismatic``, and the constant ``after`` (m, 4, 4) that
    follows the joint's motion (None: all the identity)."""

    where: np.ndarray
    jts: np.ndarray
    prismatic: np.ndarray
    after: np.ndarray | None
    cols: slice | np.ndarray = field(init=False, repr=False)  # jts, as _index gives it
    shift: bool = field(init=False, repr=False)  # any prismatic joint

    def __post_init__(self):  # the index forms the evaluation uses (:func:`_index`)
        object.__setattr__(self, "cols", _index(self.jts))
        object.__setattr__(self, "shift", bool(self.prismatic.any()))


@dataclass(frozen=True, eq=False)
class _Level:
    """Links of one depth: ``links`` (L,) indices, ``parents`` (L,) (-1: the root), the constant
    ``before`` (L, 4, 4) that precedes the first joint (None: all the identity), the slots."""

    links: np.ndarray
    parents: np.ndarray
    before: np.ndarray | None
    slots: tuple[_Slot, ...]
    #: (1, L, 4, 4) the level's poses before its joints when every parent is a root without
    #: joints (its pose the same at every posture): ``X_P,root · before``, computed once
    fixed: np.ndarray | None = None
    #: each parent the previous level's link in its place (a chain: every DH finger), so the
    #: level starts from the previous level's poses themselves
    chain: bool = False
    at: slice | np.ndarray = field(init=False, repr=False)  # links, as _index gives it
    src: slice | np.ndarray = field(init=False, repr=False)  # parents, as _index gives it

    def __post_init__(self):  # the index forms the evaluation uses (:func:`_index`)
        object.__setattr__(self, "at", _index(self.links))
        object.__setattr__(self, "src", _index(self.parents))


def _index(a: np.ndarray):
    """``a`` (k,) int as a slice where it is an increasing arithmetic progression (basic
    indexing: a view, and an assignment without a scatter), else ``a`` itself."""
    if a.size == 0 or a[0] < 0:
        return a
    step = int(a[1] - a[0]) if a.size > 1 else 1
    if step <= 0 or not np.array_equal(a, a[0] + step * np.arange(a.size)):
        return a
    return slice(int(a[0]), int(a[-1]) + 1, step)


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation (4, 4) whose z axis is the unit ``axis`` (the identity for z itself)."""
    T = np.eye(4)
    if np.array_equal(axis, [0.0, 0.0, 1.0]):
        return T
    k = int(np.argmin(np.abs(axis)))
    e = np.zeros(3)
    e[k] = 1.0
    t1 = e - (e @ axis) * axis
    t1 /= np.linalg.norm(t1)
    T[:3, :3] = np.column_stack([t1, np.cross(axis, t1), axis])
    return T


def _trans(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _link_constants(lk) -> list[np.ndarray]:
    """``C_0 .. C_k`` (each (4, 4)) with ``X_pre M_1 … M_k X_post = C_0 Z_1 C_1 … Z_k C_k``, each
    ``Z_j`` a rotation about z by ``q_j - ref_j`` (revolute) or a shift along z (prismatic):
    ``M = Trans(pos) Rot(axis, .) Trans(-pos) = (Trans(pos) A) Rot_z(.) (A^T Trans(-pos))`` with
    A the rotation taking z to the axis (:func:`_z_to`)."""
    if not lk.joints:
        return [lk.X_pre @ lk.X_post]
    C = [lk.X_pre]
    for j in lk.joints:
        pos = j.pos if j.type is JointType.REVOLUTE else np.zeros(3)
        A = _z_to(j.axis)
        C[-1] = C[-1] @ _trans(pos) @ A
        C.append(A.T @ _trans(-pos))
    C[-1] = C[-1] @ lk.X_post
    return C


def _stack(Cs: list[np.ndarray]) -> np.ndarray | None:
    A = np.array(Cs)
    return None if np.all(A == np.eye(4)) else A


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
    consts = [_link_constants(lk) for lk in links]
    levels = []
    for d in range(int(depth.max()) + 1):
        idx = np.flatnonzero(depth == d)
        n_j = np.array([len(links[i].joints) for i in idx], dtype=int)
        slots = []
        for s in range(int(n_j.max()) if n_j.size else 0):
            where = np.flatnonzero(n_j > s)
            jts = first[idx[where]] + s
            slots.append(
                _Slot(
                    where, jts, ~tree._revolute[jts], _stack([consts[i][s + 1] for i in idx[where]])
                )
            )
        before = _stack([consts[i][0] for i in idx])
        if d == 0 and before is None:
            before = np.eye(4)[None]
        parents, fixed = tree._parent[idx], None
        if d > 0 and np.all(parents == 0) and not levels[0].slots:  # a root without joints:
            # its children's poses before their joints are the same at every posture
            root = np.empty((1, len(links), 4, 4))
            root[:, 0] = levels[0].before[0]
            fixed = root[:, parents] if before is None else root[:, parents] @ before
        chain = d > 0 and np.array_equal(parents, levels[-1].links)
        levels.append(_Level(idx, parents, before, tuple(slots), fixed, chain))
    plan = tuple(levels)
    object.__setattr__(tree, "_batch_plan", plan)
    return plan


def tree_kinematics_batch(
    tree: KinematicTree, Q: np.ndarray, axes: bool = True
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Every link's pose and every joint's axis in P for B joint vectors.

    Parameters
    ----------
    tree : KinematicTree
    Q : ndarray, shape (B, n_joints)
        Joint values (rad, m for prismatic joints), already checked (finite floats).
    axes : bool
        Whether to read off the joint axes (``False``: ``z`` and ``o`` are None, the link
        poses alone, as the closing asks for them).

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
    nq = tree.n_joints
    u = Q - tree._ref  # rad (revolute) or m (prismatic)
    cos, sin = np.cos(u), np.sin(u)
    X_PL = np.empty((B, len(tree.links), 4, 4))
    z = np.empty((B, nq, 3)) if axes else None
    o = np.empty((B, nq, 3)) if axes else None
    last = X_PL  # the previous level's poses (set by the root level, always the first)
    for lv in _plan(tree):
        # a chain: the previous level's poses themselves, X_PL holds their copy
        chain = last if lv.chain else None
        if lv.parents[0] < 0:  # the root level (one link)
            root = cast(np.ndarray, lv.before)  # never None for the root (see _plan)
            X = np.empty((B,) + root.shape)
            X[:] = root
        elif lv.fixed is not None:  # the root's children: X_P,root · before, the same products
            X = np.empty((B,) + lv.fixed.shape[1:])
            X[:] = lv.fixed
        elif lv.before is None:
            # a copy: the level's links are written in place
            X = chain if chain is not None else np.array(X_PL[:, lv.src])
        else:
            X = (chain if chain is not None else X_PL[:, lv.src]) @ lv.before
        for sl in lv.slots:
            whole = len(sl.where) == len(lv.links)  # every link of the level: no gather
            Y = X if whole else X[:, sl.where]
            if z is not None and o is not None:
                z[:, sl.cols] = Y[..., :3, 2]
                o[:, sl.cols] = Y[..., :3, 3]
            c, s = cos[:, sl.cols, None], sin[:, sl.cols, None]
            # a pose's last row is (0, 0, 0, 1): its rotation columns' zeros stay zeros, so
            # only rows 0..2 turn
            a, b = Y[..., :3, 0].copy(), Y[..., :3, 1]
            if sl.shift:  # Z = Trans_z(u): the origin moves along the z column
                rev = ~sl.prismatic[:, None]
                Y[..., :, 3] += np.where(rev, 0.0, u[:, sl.jts, None] * Y[..., :, 2])
                c, s = np.where(rev, c, 1.0), np.where(rev, s, 0.0)
            Y[..., :3, 0] = c * a + s * b  # Y Rot_z(u): columns 0 and 1 turn
            Y[..., :3, 1] = c * b - s * a
            if whole:
                X = Y if sl.after is None else Y @ sl.after
            else:
                X[:, sl.where] = Y if sl.after is None else Y @ sl.after
        X_PL[:, lv.at] = X
        last = X
    return X_PL, z, o
