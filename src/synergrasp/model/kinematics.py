"""Serial chains of revolute joints described by Denavit–Hartenberg tables.

A :class:`Finger` is one chain: a base transform ``T_P0`` from the palm frame P to the chain's
frame 0, and one DH row ``[alpha, a, theta, d]`` per joint (m, rad). Joint ``i`` adds its angle
``q_i`` to the row's ``theta`` offset.

Conventions (:class:`DHConvention`):

- ``STANDARD`` (distal, Denavit & Hartenberg 1955; SynGrasp, the paper's Table 3)::

      A_i = Rot_z(theta_i + q_i) · Trans_z(d_i) · Trans_x(a_i) · Rot_x(alpha_i)
      T_Pi = T_P0 · A_1 · … · A_i

  joint ``i`` turns about ``z_{i-1}`` through ``o_{i-1}``; link ``i`` spans ``o_{i-1} → o_i``.
- ``MODIFIED`` (proximal, Craig 1986), the row holds ``[alpha_{i-1}, a_{i-1}, theta_i, d_i]``::

      A_i = Rot_x(alpha_{i-1}) · Trans_x(a_{i-1}) · Rot_z(theta_i + q_i) · Trans_z(d_i)

  joint ``i`` turns about ``z_i`` through ``o_i``; link ``i`` spans ``o_i → o_{i+1}`` and the last
  link spans ``o_m → tip`` (``tip``: a point in frame m, default its origin).

Links are numbered 1..m: link ``l`` is the body moved by joints 1..l, with frame ``T_Pl``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_array, check_transform, check_vector
from ..errors import InputError


class DHConvention(enum.Enum):
    """Which Denavit–Hartenberg product a DH table uses (see the module docstring)."""

    STANDARD = "standard"
    MODIFIED = "modified"


def dh_transform(alpha: float, a: float, theta: float, d: float, convention=DHConvention.STANDARD):
    """Homogeneous transform (4, 4) of one DH row (m, rad) in the given convention."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    if DHConvention(convention) is DHConvention.STANDARD:
        return np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True, eq=False)
class Finger:
    """One serial chain of revolute joints.

    Attributes
    ----------
    name : str
        Finger name, unique within a hand.
    dh : ndarray, shape (m, 4)
        One row ``[alpha (rad), a (m), theta offset (rad), d (m)]`` per joint.
    base : ndarray, shape (4, 4)
        ``T_P0``: the chain's frame 0 in the palm frame P (m).
    joint_names : tuple of str, length m
        Names of the joints, unique within a hand.
    convention : DHConvention
        The DH product the table uses.
    tip : ndarray, shape (3,)
        A point in the last link's frame (m) where the last limb ends (used by the
        ``MODIFIED`` convention; with ``STANDARD`` the limb ends at ``o_m`` plus ``tip``).
    """

    name: str
    dh: np.ndarray
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    joint_names: tuple[str, ...] = ()
    convention: DHConvention = DHConvention.STANDARD
    tip: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        dh = check_array(self.dh, f"finger {self.name!r} dh", (None, 4))
        if dh.shape[0] == 0:
            raise InputError(f"finger {self.name!r} dh: expected at least one joint row, got 0")
        object.__setattr__(self, "dh", dh)
        object.__setattr__(self, "base", check_transform(self.base, f"finger {self.name!r} base"))
        object.__setattr__(self, "tip", check_vector(self.tip, f"finger {self.name!r} tip", 3))
        names = tuple(self.joint_names) or tuple(f"{self.name}{i + 1}" for i in range(dh.shape[0]))
        if len(names) != dh.shape[0]:
            raise InputError(
                f"finger {self.name!r} joint_names: expected {dh.shape[0]} names (one per DH row), "
                f"got {len(names)}"
            )
        object.__setattr__(self, "joint_names", names)
        try:
            object.__setattr__(self, "convention", DHConvention(self.convention))
        except ValueError:
            raise InputError(
                f"finger {self.name!r} convention: expected 'standard' or 'modified', "
                f"got {self.convention!r}"
            ) from None

    @property
    def n_joints(self) -> int:
        """Number of joints m."""
        return self.dh.shape[0]

    def check_link(self, link: int) -> int:
        """Return ``link`` after checking it is a link of this finger (1..m)."""
        if (
            isinstance(link, bool)
            or not isinstance(link, int | np.integer)
            or not 1 <= link <= self.n_joints
        ):
            raise InputError(
                f"finger {self.name!r} link: expected an integer 1..{self.n_joints}, got {link!r}"
            )
        return int(link)


def forward_kinematics(finger: Finger, q) -> np.ndarray:
    """Palm-frame transforms of every frame of the chain.

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (m,)
        Joint angles (rad).

    Returns
    -------
    T_P : ndarray, shape (m + 1, 4, 4)
        ``T_P[0] = T_P0`` (the base) and ``T_P[l]`` the frame of link ``l`` in P (m).
    """
    q = check_vector(q, f"finger {finger.name!r} q", finger.n_joints)
    T = np.empty((finger.n_joints + 1, 4, 4))
    T[0] = finger.base
    for i, (alpha, a, theta, d) in enumerate(finger.dh):
        T[i + 1] = T[i] @ dh_transform(alpha, a, theta + q[i], d, finger.convention)
    return T


def joint_axes(finger: Finger, T_P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axes ``z`` (m, 3) and origins ``o`` (m, 3) in P of the joints, from :func:`forward_kinematics`."""
    if finger.convention is DHConvention.STANDARD:
        frames = T_P[:-1]
    else:
        frames = T_P[1:]
    return frames[:, :3, 2].copy(), frames[:, :3, 3].copy()


def limb_segment(finger: Finger, T_P: np.ndarray, link: int) -> tuple[np.ndarray, np.ndarray]:
    """End points (3,), (3,) in P (m) of the segment of limb ``link`` (see the module docstring)."""
    link = finger.check_link(link)
    m = finger.n_joints
    if finger.convention is DHConvention.STANDARD:
        start = T_P[link - 1, :3, 3]
        end = T_P[link, :3, 3] if link < m else T_P[m, :3, :3] @ finger.tip + T_P[m, :3, 3]
    else:
        start = T_P[link, :3, 3]
        end = T_P[link + 1, :3, 3] if link < m else T_P[m, :3, :3] @ finger.tip + T_P[m, :3, 3]
    return start.copy(), end.copy()


def point_jacobian(finger: Finger, q, link: int, p_P) -> tuple[np.ndarray, np.ndarray]:
    """Velocity Jacobians of a point fixed to a link.

    Parameters
    ----------
    finger : Finger
    q : array_like, shape (m,)
        Joint angles (rad).
    link : int
        Link 1..m the point is fixed to; joints after it do not move it.
    p_P : array_like, shape (3,)
        The point in the palm frame P (m), at posture ``q``.

    Returns
    -------
    Jv : ndarray, shape (3, m)
        Linear velocity of the point in P per joint rate (m/rad): column ``j <= link`` is
        ``z_j × (p - o_j)`` (axis and origin of joint j), zero after ``link``.
    Jw : ndarray, shape (3, m)
        Angular velocity of the link in P per joint rate (rad/rad): ``z_j`` for ``j <= link``.
    """
    link = finger.check_link(link)
    p_P = check_vector(p_P, "p_P", 3)
    z, o = joint_axes(finger, forward_kinematics(finger, q))
    return point_jacobian_from_axes(z, o, link, p_P)


def point_jacobian_from_axes(z: np.ndarray, o: np.ndarray, link: int, p_P: np.ndarray):
    """:func:`point_jacobian` from joint axes ``z`` (m, 3) and origins ``o`` (m, 3) in P."""
    m = z.shape[0]
    Jv = np.zeros((3, m))
    Jw = np.zeros((3, m))
    Jw[:, :link] = z[:link].T
    Jv[:, :link] = np.cross(z[:link], p_P - o[:link]).T
    return Jv, Jw


def _rot_x_trans_x(alpha: float, a: float) -> np.ndarray:
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, 0.0], [0, 0, 0, 1.0]])


def _rot_z_trans_z(theta: float, d: float) -> np.ndarray:
    ct, st = np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0.0, 0.0], [st, ct, 0.0, 0.0], [0.0, 0.0, 1.0, d], [0, 0, 0, 1.0]])


def dh_link_name(finger: str, link: int) -> str:
    """Tree name of link ``link`` (1..m) of DH finger ``finger``: ``"<finger>/<link>"``."""
    return f"{finger}/{link}"


def dh_links(finger: Finger, parent: str = "palm") -> tuple:
    """The finger's links as :class:`~synergrasp.model.tree.Link` values (see
    :mod:`synergrasp.model.tree`), named :func:`dh_link_name`, link 1 a child of ``parent``.

    Each row becomes one revolute joint about the z axis of its joint frame: ``STANDARD``
    ``X_pre = I`` (``T_P0`` for link 1), ``X_post = A_i(q = 0)``; ``MODIFIED``
    ``X_pre = Rot_x(alpha) Trans_x(a)`` (after ``T_P0`` for link 1),
    ``X_post = Rot_z(theta) Trans_z(d)``. Link l's frame is then ``T_Pl`` of
    :func:`forward_kinematics` and its joints' axes and origins those of :func:`joint_axes`.
    """
    from .tree import Joint, Link

    links = []
    for i, (alpha, a, theta, d) in enumerate(finger.dh):
        if finger.convention is DHConvention.STANDARD:
            pre, post = np.eye(4), dh_transform(alpha, a, theta, d)
        else:
            pre, post = _rot_x_trans_x(alpha, a), _rot_z_trans_z(theta, d)
        if i == 0:
            pre = finger.base @ pre
        links.append(
            Link(
                dh_link_name(finger.name, i + 1),
                parent if i == 0 else dh_link_name(finger.name, i),
                pre,
                (Joint(finger.joint_names[i]),),
                post,
            )
        )
    return tuple(links)
