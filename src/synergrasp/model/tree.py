"""Kinematic trees: links joined by revolute, prismatic and fixed joints, about any axis.

A :class:`KinematicTree` is a set of :class:`Link` values, the root first and every parent
before its children. Each link's frame L in its parent's frame at joint values ``q`` is::

    X_parent_L(q) = X_pre · M_1(q_1) · … · M_k(q_k) · X_post

``X_pre`` (4, 4) places the link's joint frame J in its parent (m); each of the link's joints
(none for a fixed joint, one usually, several as MJCF allows) moves J by ``M_j``:

- revolute: rotation by ``q_j - ref_j`` (rad) about the unit ``axis_j`` through ``pos_j`` (both
  in the current frame J): ``M = Trans(pos) · Rot(axis, q - ref) · Trans(-pos)``;
- prismatic: ``M = Trans(axis · (q - ref))`` (m);

and ``X_post`` (4, 4) places L in the moved frame. This one form holds MuJoCo's body kinematics
(``X_pre`` = the compiled ``body_pos``/``body_quat``, joints at ``jnt_pos`` about ``jnt_axis``,
``ref`` = ``qpos0``, ``X_post = I``), URDF's (``X_pre`` = the joint origin, ``pos = 0``) and
Denavit–Hartenberg rows (:func:`dh_links`: a standard row is ``X_pre = I``, a rotation about z,
``X_post = A_i(q = 0)``; a modified row ``X_pre = Rot_x(alpha) Trans_x(a)``,
``X_post = Rot_z(theta) Trans_z(d)``), so DH hands are one way to build the same tree.

The palm frame P is the root link's frame; every pose here is in P.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_transform, check_unit_vector, check_vector
from ..errors import InputError
from .geometry import Geom


class JointType(enum.Enum):
    """Kind of a moving joint; ``value`` is the name used in reports and JSON."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


@dataclass(frozen=True, eq=False)
class Joint:
    """One moving joint of a link (see the module docstring for ``M(q)``).

    Attributes
    ----------
    name : str
    type : JointType
    axis : ndarray (3,)
        Unit axis in the link's joint frame J.
    pos : ndarray (3,)
        A point of the axis in J (m); MuJoCo's ``jnt_pos``; irrelevant for prismatic joints.
    ref : float
        Joint value at which ``M = I`` (rad or m); MuJoCo's ``qpos0``, 0 for URDF and DH.
    limits : ndarray (2,)
        ``[lower, upper]`` (rad or m); ``[-inf, inf]`` when the file gives none.
    effort : float
        Largest actuator torque (N·m) or force (N) the file allows; ``inf`` when it gives none.
    """

    name: str
    type: JointType = JointType.REVOLUTE
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ref: float = 0.0
    limits: np.ndarray = field(default_factory=lambda: np.array([-np.inf, np.inf]))
    effort: float = np.inf

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("type", JointType(self.type))
        set_("axis", check_unit_vector(self.axis, f"joint {self.name!r} axis"))
        set_("pos", check_vector(self.pos, f"joint {self.name!r} pos", 3))
        lim = np.asarray(self.limits, dtype=float)
        if lim.shape != (2,) or np.isnan(lim).any() or lim[0] > lim[1]:
            raise InputError(
                f"joint {self.name!r} limits: expected [lower, upper] with lower <= upper, "
                f"got {lim.tolist()}"
            )
        set_("limits", lim)
        set_("ref", float(self.ref))
        effort = float(self.effort)
        if not effort > 0:
            raise InputError(f"joint {self.name!r} effort: expected a limit > 0, got {effort}")
        set_("effort", effort)

    def motion(self, q: float) -> np.ndarray:
        """``M(q)`` (4, 4): the motion of the joint frame at joint value ``q`` (rad or m)."""
        M = np.eye(4)
        s = q - self.ref
        if self.type is JointType.PRISMATIC:
            M[:3, 3] = self.axis * s
            return M
        R = axis_angle(self.axis, s)
        M[:3, :3] = R
        M[:3, 3] = self.pos - R @ self.pos
        return M


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation (3, 3) by ``angle`` (rad) about the unit ``axis`` (3,) (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return c * np.eye(3) + s * K + (1.0 - c) * np.outer(axis, axis)


@dataclass(frozen=True, eq=False)
class Link:
    """A rigid body of the tree.

    Attributes
    ----------
    name : str
        Unique in the tree (the model file's link / body name).
    parent : str or None
        The parent link's name; ``None`` for the root (the palm).
    X_pre, X_post : ndarray (4, 4)
        See the module docstring (m).
    joints : tuple of Joint
        The link's moving joints, applied in order; empty for a fixed joint.
    geoms : tuple of Geom
        Collision shapes, each placed by ``X_LG`` in this link's frame L.
    """

    name: str
    parent: str | None = None
    X_pre: np.ndarray = field(default_factory=lambda: np.eye(4))
    joints: tuple[Joint, ...] = ()
    X_post: np.ndarray = field(default_factory=lambda: np.eye(4))
    geoms: tuple[Geom, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "X_pre", check_transform(self.X_pre, f"link {self.name!r} X_pre"))
        object.__setattr__(
            self, "X_post", check_transform(self.X_post, f"link {self.name!r} X_post")
        )
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "geoms", tuple(self.geoms))


@dataclass(frozen=True, eq=False)
class TreeKinematics:
    """Poses and joint axes of a tree at one ``q``: ``X_PL`` (n_links, 4, 4) m, joint axes
    ``z`` (n_joints, 3) and points ``o`` (n_joints, 3) m, in P."""

    X_PL: np.ndarray
    z: np.ndarray
    o: np.ndarray


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """Links, root first and parents before children; the joints in link order make ``q``."""

    links: tuple[Link, ...]
    # set in __post_init__
    _index: dict[str, int] = field(init=False, repr=False, compare=False)
    _parent: np.ndarray = field(init=False, repr=False, compare=False)
    _moves: np.ndarray = field(init=False, repr=False, compare=False)
    _joints: tuple[Joint, ...] = field(init=False, repr=False, compare=False)
    _revolute: np.ndarray = field(init=False, repr=False, compare=False)
    _axes: np.ndarray = field(init=False, repr=False, compare=False)
    _skew: np.ndarray = field(init=False, repr=False, compare=False)
    _outer: np.ndarray = field(init=False, repr=False, compare=False)
    _pos: np.ndarray = field(init=False, repr=False, compare=False)
    _ref: np.ndarray = field(init=False, repr=False, compare=False)
    _pre_I: list[bool] = field(init=False, repr=False, compare=False)
    _post_I: list[bool] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        links = tuple(self.links)
        if not links:
            raise InputError("kinematic tree: expected at least one link, got none")
        index: dict[str, int] = {}
        parent = []
        for i, lk in enumerate(links):
            if lk.name in index:
                raise InputError(f"kinematic tree: link name {lk.name!r} appears twice")
            if i == 0:
                if lk.parent is not None:
                    raise InputError(f"kinematic tree: the root {lk.name!r} must have no parent")
                parent.append(-1)
            elif lk.parent not in index:
                raise InputError(
                    f"link {lk.name!r} parent: expected a link listed before it, got {lk.parent!r}"
                )
            else:
                parent.append(index[lk.parent])
            index[lk.name] = i
        joints = [(i, j) for i, lk in enumerate(links) for j in lk.joints]
        names = [j.name for _, j in joints]
        if len(set(names)) != len(names):
            raise InputError(f"kinematic tree joint names: expected unique names, got {names}")
        nq = len(joints)
        owner = np.array([i for i, _ in joints], dtype=int)
        # moves[l, j]: joint j moves link l (j belongs to l or to one of its ancestors)
        moves = np.zeros((len(links), nq), dtype=bool)
        for i in range(len(links)):
            if i:
                moves[i] = moves[parent[i]]
            moves[i, owner == i] = True
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("links", links)
        set_("_index", index)
        set_("_parent", np.array(parent, dtype=int))
        set_("_moves", moves)
        set_("_joints", tuple(j for _, j in joints))
        set_("_revolute", np.array([j.type is JointType.REVOLUTE for _, j in joints], dtype=bool))
        # per-joint constants of the batched motions (see ``motions``)
        A = np.array([j.axis for _, j in joints]).reshape(nq, 3)
        K = np.zeros((nq, 3, 3))
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -A[:, 2], A[:, 1], -A[:, 0]
        K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = A[:, 2], -A[:, 1], A[:, 0]
        set_("_axes", A)
        set_("_skew", K)
        set_("_outer", A[:, :, None] * A[:, None, :])
        set_("_pos", np.array([j.pos for _, j in joints]).reshape(nq, 3))
        set_("_ref", np.array([j.ref for _, j in joints]))
        eye = np.eye(4)
        set_("_pre_I", [bool(np.array_equal(lk.X_pre, eye)) for lk in links])
        set_("_post_I", [bool(np.array_equal(lk.X_post, eye)) for lk in links])

    @property
    def root(self) -> str:
        return self.links[0].name

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(lk.name for lk in self.links)

    @property
    def joints(self) -> tuple[Joint, ...]:
        return self._joints

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self._joints)

    @property
    def n_joints(self) -> int:
        return len(self._joints)

    def link_index(self, name: str) -> int:
        """Position of link ``name``; an :class:`InputError` lists the links that exist."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            shown = ", ".join(map(repr, self.link_names[:40]))
            more = ", ..." if len(self.link_names) > 40 else ""
            raise InputError(f"link: expected one of {shown}{more}, got {name!r}") from None

    def parent_index(self, i: int) -> int:
        return int(self._parent[i])

    def children(self, name: str) -> tuple[str, ...]:
        i = self.link_index(name)
        return tuple(lk.name for k, lk in enumerate(self.links) if self._parent[k] == i)

    def subtree(self, name: str) -> tuple[str, ...]:
        """``name`` and every link below it, in tree order."""
        i = self.link_index(name)
        inside = np.zeros(len(self.links), dtype=bool)
        inside[i] = True
        for k in range(i + 1, len(self.links)):
            inside[k] = inside[self._parent[k]]
        return tuple(lk.name for k, lk in enumerate(self.links) if inside[k])

    def moving_joints(self, name: str) -> np.ndarray:
        """Boolean mask (n_joints,) of the joints that move link ``name``."""
        return self._moves[self.link_index(name)].copy()

    def motions(self, q) -> np.ndarray:
        """``M_j(q_j)`` (n_joints, 4, 4) of every joint at once (:meth:`Joint.motion`)."""
        s = np.asarray(q, dtype=float) - self._ref
        c, sn = np.cos(s)[:, None, None], np.sin(s)[:, None, None]
        R = c * np.eye(3) + sn * self._skew + (1.0 - c) * self._outer
        rev = self._revolute
        M = np.zeros((self.n_joints, 4, 4))
        M[:, 3, 3] = 1.0
        M[rev, :3, :3] = R[rev]
        M[rev, :3, 3] = self._pos[rev] - np.einsum("kij,kj->ki", R[rev], self._pos[rev])
        M[~rev, :3, :3] = np.eye(3)
        M[~rev, :3, 3] = self._axes[~rev] * s[~rev, None]
        return M

    def kinematics(self, q) -> TreeKinematics:
        """Every link's pose and every joint's axis in P at joint values ``q`` (n_joints,)."""
        q = check_vector(q, "joint values q", self.n_joints)
        M = self.motions(q)
        nl = len(self.links)
        X_PL = np.empty((nl, 4, 4))
        z = np.empty((self.n_joints, 3))
        o = np.empty((self.n_joints, 3))
        k = 0
        for i, lk in enumerate(self.links):
            if i == 0:
                X = lk.X_pre
            else:
                X = X_PL[self._parent[i]]
                if not self._pre_I[i]:
                    X = X @ lk.X_pre
            for _ in lk.joints:
                z[k] = X[:3, :3] @ self._axes[k]
                o[k] = X[:3, :3] @ self._pos[k] + X[:3, 3]
                X = X @ M[k]
                k += 1
            X_PL[i] = X if self._post_I[i] else X @ lk.X_post
        return TreeKinematics(X_PL, z, o)

    def point_jacobian(self, kin: TreeKinematics, link: str, p_P) -> tuple[np.ndarray, np.ndarray]:
        """Velocity Jacobians (3, n_joints) of a point ``p_P`` (3,) in P fixed to ``link``.

        Column j of ``Jv`` (m/rad or m/m) is ``z_j × (p - o_j)`` for a revolute joint moving the
        link, ``z_j`` for a prismatic one; of ``Jw`` (rad/rad) ``z_j`` for a revolute one; zero
        for joints that do not move the link.
        """
        mask = self._moves[self.link_index(link)]
        p_P = np.asarray(p_P, dtype=float)
        Jv = np.zeros((3, self.n_joints))
        Jw = np.zeros((3, self.n_joints))
        rev = mask & self._revolute
        pri = mask & ~self._revolute
        Jv[:, rev] = np.cross(kin.z[rev], p_P - kin.o[rev]).T
        Jw[:, rev] = kin.z[rev].T
        Jv[:, pri] = kin.z[pri].T
        return Jv, Jw
