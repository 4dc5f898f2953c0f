"""A hand: a kinematic tree of links and an affine coupling from independent coordinates to joints.

The hand's *coordinates* ``x`` (n,) are what synergies, joint stiffness and the paper's
Jacobian J refer to; its *joints* ``q`` (n_joints,) are what the tree's joints turn. They are
related by a constant affine coupling ``q = C x + q_0`` (C: (n_joints, n), q_0: (n_joints,),
zero unless a model file's mimic / equality offsets give one).

A hand is built either from DH fingers (:class:`~synergrasp.model.kinematics.Finger`; the tree
is then made by :func:`~synergrasp.model.kinematics.dh_links`, link l of finger f named
``"f/l"``, the root ``"palm"``) or from a :class:`~synergrasp.model.tree.KinematicTree` (the
model-file loaders in :mod:`synergrasp.hands`). Either way its *fingers* (chains) are the
subtrees below the root. With ``C = I`` every joint is independent; the
paradigmatic hand uses ``C`` to tie each DIP joint at 2/3 of its PIP joint, lock the middle
abduction and measure little-finger abduction relative to the ring finger, so that it has the 15
coordinates of Santello's data. The Jacobian in coordinates is ``J_x = J_q C``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import cast

import numpy as np

from ..checks import check_array, check_vector
from ..errors import InputError, ModelError
from .geometry import Geom, GeomKind
from .kinematics import (
    Finger,
    dh_link_name,
    dh_links,
    forward_kinematics,
    joint_axes,
    limb_segment,
)
from .kinematics_batch import tree_kinematics_batch
from .tree import KinematicTree, Link, TreeKinematics


@dataclass(frozen=True, eq=False)
class Coupling:
    """One coupled joint of a model file: ``q_joint = multiplier · q_of + offset``."""

    joint: str
    of: str
    multiplier: float
    offset: float
    source: str


@dataclass(frozen=True, eq=False)
class HandInfo:
    """What a model file said beyond the tree, and where each value came from.

    Attributes
    ----------
    source : str
        The model file (or ``"DH tables"``).
    couplings : tuple of Coupling
    effort_limits : ndarray (n,) or None
        Per coordinate: the effort limit (N·m; N for a prismatic joint) of the joint the
        coordinate is; ``inf`` where the file gives none; ``None`` if it gives none at all.
    joint_stiffness : ndarray (n, n) or None
        Joint stiffness in coordinates (N·m/rad), ``C^T K_q C`` from the file's actuators.
    stiffness_source : str
        Where ``joint_stiffness`` came from, or why there is none.
    notes : tuple of str
        What the loader left out or assumed, one sentence each.
    """

    source: str = "DH tables"
    couplings: tuple[Coupling, ...] = ()
    effort_limits: np.ndarray | None = None
    joint_stiffness: np.ndarray | None = None
    stiffness_source: str = "none in the hand; the grasp's k_ss or C_q is used"
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Hand:
    """A kinematic tree and a coupling ``q = C x + q_0`` from n coordinates to its joints.

    Attributes
    ----------
    fingers : tuple of Finger
        DH chains; their joints, in this order, make up ``q``. Empty when ``tree`` is given.
    coupling : ndarray, shape (n_joints, n)
        ``C`` (rad/rad). Identity if not given.
    coordinate_names : tuple of str, length n
        Names of the coordinates ``x``; the joint names if no coupling is given.
    name : str
        A label for reports.
    tree : KinematicTree, optional
        The links and joints (model-file hands); built from ``fingers`` if not given.
    offset : ndarray (n_joints,), optional
        ``q_0`` (rad or m); zero if not given.
    info : HandInfo
        Limits, stiffness and provenance from a model file.
    """

    fingers: tuple[Finger, ...] = ()
    coupling: np.ndarray | None = None
    coordinate_names: tuple[str, ...] = ()
    name: str = "hand"
    tree: KinematicTree | None = None
    offset: np.ndarray | None = None
    info: HandInfo = field(default_factory=HandInfo)
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)  # set in __post_init__
    _chains: tuple[tuple[str, tuple[str, ...]], ...] = field(init=False, repr=False, compare=False)
    _chain_of: dict[str, str] = field(init=False, repr=False, compare=False)
    _dh_of: dict[str, tuple[str, int]] = field(init=False, repr=False, compare=False)  # DH hands

    def __post_init__(self):
        fingers = tuple(self.fingers)
        # A DH hand's tree is derived from its fingers (marked ``_from_dh``); it comes back in
        # with ``dataclasses.replace(hand, fingers=...)`` and is then rebuilt from the fingers.
        if self.tree is not None and not (fingers and getattr(self.tree, "_from_dh", False)):
            if fingers:
                raise InputError("hand: give DH fingers or a kinematic tree, not both")
            self._init_tree(self.tree)
            return
        if not fingers:
            raise InputError("hand fingers: expected at least one finger, got none")
        for f in fingers:
            if not isinstance(f, Finger):
                raise InputError(f"hand fingers: expected Finger objects, got {type(f).__name__}")
        names = [f.name for f in fingers]
        if len(set(names)) != len(names):
            raise InputError(f"hand fingers: expected unique finger names, got {names}")
        joints = [j for f in fingers for j in f.joint_names]
        if len(set(joints)) != len(joints):
            raise InputError(f"hand joint names: expected unique names, got {joints}")
        object.__setattr__(self, "fingers", fingers)
        links = [Link("palm")] + [lk for f in fingers for lk in dh_links(f)]
        tree = KinematicTree(tuple(links))
        object.__setattr__(tree, "_from_dh", True)
        dh_of = {
            dh_link_name(f.name, i + 1): (f.name, i + 1) for f in fingers for i in range(f.n_joints)
        }
        object.__setattr__(self, "_dh_of", dh_of)
        offsets = np.cumsum([0] + [f.n_joints for f in fingers])
        object.__setattr__(self, "_offsets", offsets)
        self._init_tree(tree)

    def _init_tree(self, tree: KinematicTree):
        if not isinstance(tree, KinematicTree):
            raise InputError(f"hand tree: expected a KinematicTree, got {type(tree).__name__}")
        object.__setattr__(self, "tree", tree)
        joints = list(tree.joint_names)
        nq = len(joints)
        if self.coupling is None:
            C = np.eye(nq)
            coord = tuple(self.coordinate_names) or tuple(joints)
        else:
            C = check_array(self.coupling, "hand coupling", (nq, None))
            coord = tuple(self.coordinate_names) or tuple(f"x{i + 1}" for i in range(C.shape[1]))
        if len(coord) != C.shape[1]:
            raise InputError(
                f"hand coordinate_names: expected {C.shape[1]} names (columns of the coupling), "
                f"got {len(coord)}"
            )
        if len(set(coord)) != len(coord):
            raise InputError(f"hand coordinate_names: expected unique names, got {list(coord)}")
        object.__setattr__(self, "coupling", C)
        object.__setattr__(self, "coordinate_names", coord)
        q0 = np.zeros(nq) if self.offset is None else check_vector(self.offset, "hand offset", nq)
        object.__setattr__(self, "offset", q0)
        chains = tuple((c, tree.subtree(c)) for c in tree.children(tree.root))
        object.__setattr__(self, "_chains", chains)
        object.__setattr__(self, "_chain_of", {lk: c for c, sub in chains for lk in sub})

    @property
    def n(self) -> int:
        """Number of independent coordinates (the paper's n)."""
        return cast(np.ndarray, self.coupling).shape[1]  # an array after __post_init__

    @property
    def n_joints(self) -> int:
        """Number of joints of all fingers."""
        return cast(np.ndarray, self.coupling).shape[0]  # an array after __post_init__

    @property
    def joint_names(self) -> tuple[str, ...]:
        return cast(KinematicTree, self.tree).joint_names

    @property
    def finger_names(self) -> tuple[str, ...]:
        """The DH fingers' names, or the chains' (the root's child links) for a tree hand."""
        if self.fingers:
            return tuple(f.name for f in self.fingers)
        return tuple(c for c, _ in self._chains)

    @property
    def chains(self) -> dict[str, tuple[str, ...]]:
        """Each chain (a child link of the root) and the links of its subtree, in tree order."""
        return dict(self._chains)

    def finger_index(self, name: str) -> int:
        """Position of DH finger ``name``; an :class:`InputError` lists the names that exist."""
        for i, f in enumerate(self.fingers):
            if f.name == name:
                return i
        if not self.fingers:
            raise InputError(
                f"finger: hand {self.name!r} has no DH fingers, got {name!r}; name the contact's "
                'link instead (link = "<link name>")'
            )
        raise InputError(
            f"finger: expected one of {', '.join(map(repr, self.finger_names))}, got {name!r}"
        )

    def finger(self, name: str) -> Finger:
        return self.fingers[self.finger_index(name)]

    def joint_slice(self, name: str) -> slice:
        """Slice of ``q`` holding finger ``name``'s joints."""
        i = self.finger_index(name)
        return slice(int(self._offsets[i]), int(self._offsets[i + 1]))

    def check_coordinates(self, x, name: str = "posture") -> np.ndarray:
        """Return ``x`` (n,) after checking its shape and finiteness."""
        return check_vector(x, name, self.n)

    def joint_angles(self, x) -> np.ndarray:
        """Joint values ``q = C x + q_0`` (n_joints,) (rad, m for prismatic joints)."""
        return self.coupling @ self.check_coordinates(x) + self.offset

    # ---- links ---------------------------------------------------------------------------
    @property
    def link_names(self) -> tuple[str, ...]:
        return cast(KinematicTree, self.tree).link_names

    @property
    def link_geoms(self) -> dict[str, tuple[Geom, ...]]:
        """Every link's collision shapes, each placed by ``X_LG`` in the link frame L."""
        return {lk.name: lk.geoms for lk in cast(KinematicTree, self.tree).links}

    def kinematics(self, x) -> TreeKinematics:
        """The tree's poses and joint axes at coordinates ``x`` (the last posture's is kept:
        placing k contacts and J at one posture compute it once). Treat it as read-only."""
        q = self.joint_angles(x)
        key = q.tobytes()
        cached = self.__dict__.get("_last_kin")
        if cached is not None and cached[0] == key:
            return cached[1]
        kin = (
            self._dh_kinematics(q) if self.fingers else cast(KinematicTree, self.tree).kinematics(q)
        )
        for a in (kin.X_PL, kin.z, kin.o):
            a.flags.writeable = False
        object.__setattr__(self, "_last_kin", (key, kin))
        return kin

    def _dh_kinematics(self, q: np.ndarray) -> TreeKinematics:
        """A DH hand's tree evaluated by its DH products (:func:`forward_kinematics`,
        :func:`joint_axes`), so that its numbers are bit for bit those of the DH formulas
        (``tests/test_tree.py`` checks the generic tree evaluation equal to them to 1e-14)."""
        X, z, o = [np.eye(4)[None]], [], []
        for f in self.fingers:
            T = forward_kinematics(f, q[self.joint_slice(f.name)])
            zf, of = joint_axes(f, T)
            X.append(T[1:])
            z.append(zf)
            o.append(of)
        return TreeKinematics(np.concatenate(X), np.concatenate(z), np.concatenate(o))

    def link_poses(self, x) -> dict[str, np.ndarray]:
        """Every link's pose ``X_PL`` (4, 4) in the palm frame P (m) at coordinates ``x``."""
        return dict(
            zip(cast(KinematicTree, self.tree).link_names, self.kinematics(x).X_PL, strict=True)
        )

    def joint_angles_batch(self, X) -> np.ndarray:
        """Joint values ``Q = X C^T + q_0`` (B, n_joints) for postures ``X`` (B, n)."""
        X = check_array(X, "postures", (None, self.n))
        return X @ cast(np.ndarray, self.coupling).T + self.offset

    def kinematics_batch(self, X) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`kinematics` for B postures ``X`` (B, n) at once: link poses ``X_PL``
        (B, n_links, 4, 4) m, joint axes ``z`` (B, n_joints, 3) and axis points ``o``
        (B, n_joints, 3) m, in P (:func:`~synergrasp.model.kinematics_batch.tree_kinematics_batch`)."""
        Q = self.joint_angles_batch(X)
        return cast(
            tuple[np.ndarray, np.ndarray, np.ndarray],
            tree_kinematics_batch(cast(KinematicTree, self.tree), Q),
        )

    def link_poses_batch(self, X) -> np.ndarray:
        """Every link's pose ``X_PL`` (B, n_links, 4, 4) in the palm frame P (m) for postures
        ``X`` (B, n) (rad; m for prismatic coordinates); links in :attr:`link_names` order, the
        same frames as :meth:`link_poses` (equal to it to round-off, ``tests/test_model_batch.py``)."""
        return tree_kinematics_batch(
            cast(KinematicTree, self.tree), self.joint_angles_batch(X), axes=False
        )[0]

    def chain_of(self, link: str) -> str | None:
        """The chain (finger) a link belongs to; ``None`` for the root."""
        cast(KinematicTree, self.tree).link_index(link)
        return self._chain_of.get(link)

    def resolve_link(self, finger: str, link) -> str:
        """The tree link a contact names: link number ``link`` of DH finger ``finger``, or a
        link name (``finger`` then ignored); an :class:`InputError` says what exists."""
        if isinstance(link, str):
            cast(KinematicTree, self.tree).link_index(link)
            return link
        return dh_link_name(finger, self.finger(finger).check_link(link))

    @property
    def joint_limits(self) -> np.ndarray:
        """``[lower, upper]`` (n_joints, 2) of every joint (rad or m; inf where none)."""
        return np.array([j.limits for j in cast(KinematicTree, self.tree).joints]).reshape(-1, 2)

    @cached_property
    def coordinate_limits(self) -> np.ndarray:
        """``[lower, upper]`` (n, 2) per coordinate: the values for which every joint that moves
        with that coordinate alone (a row of C with one non-zero entry) stays within its limits.
        Computed once per hand (the planner reads it per candidate) and read-only."""
        lim = np.tile([-np.inf, np.inf], (self.n, 1))
        for row, q0, (lo, hi) in zip(
            cast(np.ndarray, self.coupling),
            cast(np.ndarray, self.offset),
            self.joint_limits,
            strict=True,
        ):
            nz = np.flatnonzero(row)
            if len(nz) != 1:
                continue
            i, m = nz[0], row[nz[0]]
            a, b = sorted(((lo - q0) / m, (hi - q0) / m))
            lim[i] = [max(lim[i, 0], a), min(lim[i, 1], b)]
        lim.setflags(write=False)
        return lim

    @property
    def effort_limits(self) -> np.ndarray | None:
        """Effort limit per coordinate (n,) N·m (N for prismatic), or None: see :class:`HandInfo`."""
        return self.info.effort_limits

    @property
    def joint_stiffness(self) -> np.ndarray | None:
        """Joint stiffness (n, n) N·m/rad in coordinates from the model file, or None."""
        return self.info.joint_stiffness

    def limit_violations(self, x, tol: float = 1e-9) -> list[str]:
        """One sentence per joint outside its limits at coordinates ``x`` (empty if none)."""
        q = self.joint_angles(x)
        out = []
        for j, v in zip(cast(KinematicTree, self.tree).joints, q, strict=True):
            lo, hi = j.limits
            if v < lo - tol or v > hi + tol:
                out.append(
                    f"joint {j.name!r} at {v:.4g} is outside its limits [{lo:.4g}, {hi:.4g}]"
                )
        return out

    def limb_segment(self, x, finger: str, link) -> tuple[np.ndarray, np.ndarray]:
        """End points (3,), (3,) in P (m) of the limb of a contact's link.

        A DH link's limb is :func:`~synergrasp.model.kinematics.limb_segment`. A tree link's
        runs from its origin to its only child's origin; a link with no child or several
        (a fingertip, the palm) ends at the point of its collision geometry farthest from its
        origin (a capsule's or cylinder's axis end, a sphere's or box's centre, a mesh vertex).
        """
        name = self.resolve_link(finger, link)
        if name in getattr(self, "_dh_of", {}):
            f, l = self._dh_of[name]
            return limb_segment(self.finger(f), self.finger_frames(x)[f], l)
        poses = self.link_poses(x)
        X = poses[name]
        kids = cast(KinematicTree, self.tree).children(name)
        if len(kids) == 1:
            return X[:3, 3].copy(), poses[kids[0]][:3, 3].copy()
        far = self.limb_end_point(name, len(kids))
        return X[:3, 3].copy(), X[:3, :3] @ far + X[:3, 3]

    def limb_end_point(self, name: str, n_children: int) -> np.ndarray:
        """Where the limb of tree link ``name`` without a single child ends: the point (3,) of
        its collision geometry farthest from its origin, in its frame (m); see :meth:`limb_segment`."""
        ends = [_geom_points(g) for g in self.link_geoms[name]]
        if not ends:
            raise ModelError(
                f"contact on link {name!r}: the link has {n_children} child links and no "
                "collision geometry, so it has no limb for the nearest-point rule; give the "
                "contact a point"
            )
        pts = np.vstack(ends)
        return pts[int(np.argmax(np.linalg.norm(pts, axis=1)))]

    def finger_frames(self, x) -> dict[str, np.ndarray]:
        """Every DH finger's link frames ``T_P`` (m + 1, 4, 4) in P (m) at coordinates ``x``."""
        q = self.joint_angles(x)
        return {f.name: forward_kinematics(f, q[self.joint_slice(f.name)]) for f in self.fingers}


def _geom_points(g: Geom) -> np.ndarray:
    """Candidate limb ends (k, 3) of a shape, in its link's frame (m)."""
    c, R = g.X_FG[:3, 3], g.X_FG[:3, :3]
    if g.kind in (GeomKind.CAPSULE, GeomKind.CYLINDER):
        return np.array([c + R[:, 2] * g.size[1], c - R[:, 2] * g.size[1]])
    if g.kind is GeomKind.MESH:
        return g.vertices @ R.T + c
    return c[None]
