"""The hand's collision shapes at a posture: what the contact search collides with the object.

The search needs only a sequence of :class:`LinkShape` (a link's name, the finger and limb a
contact on it moves with, and a :class:`~synergrasp.model.geometry.Geom` placed in the palm frame
P) for a posture ``x``. A *link-shape source* is any callable ``shapes(x) -> tuple[LinkShape,
...]``. Two are built here:

- :class:`CapsuleLinks` for a DH hand, whose limbs have no geometry of their own: each limb
  segment (:func:`~synergrasp.model.kinematics.limb_segment`) becomes a capsule of radius
  ``radius`` (the grasp file's ``[hand] link_radius``, default :data:`LINK_RADIUS`, 9 mm: a
  human finger's half thickness, close to the paradigmatic hand's proportions). A limb of zero
  length (an abduction joint's DH row with ``a = d = 0``) has no capsule: the next limb's
  hemispherical end cap already covers its point.
- :class:`ModelLinks` for a hand whose links carry their own shapes (URDF ``<collision>``,
  MJCF ``<geom>``): it asks the hand for ``link_poses(x) -> {link: X_PL}`` and reads
  ``link_geoms -> {link: (Geom, ...)}`` (each in its link frame L), and places each shape in P.
  Every link's shapes are collided. For a model-file :class:`Hand` (a kinematic tree) a contact
  on a link is named by the link itself: finger ``""`` and ``link`` the link's name, as
  :class:`~synergrasp.model.grasp.ContactSpec` takes it. The *palm* is every link that no joint
  moves (the root, and links fixed to it): it is collided and reported, and gives a contact
  only with ``palm_contacts=True`` (a power grasp leans the object on the palm; the palm's
  contact has a zero hand Jacobian: it is fixed in P, and carries force through the contact
  stiffness only). A hand that is not a tree (a duck-typed one) may give ``links`` (or
  ``hand.contact_links``): a map from link name to the DH ``(finger, limb)`` a contact on it
  uses; a link not in that map is collided and gives no contact.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_positive
from ..model.geometry import Geom, GeomKind
from ..model.hand import Hand
from ..model.kinematics import DHConvention, dh_link_name, forward_kinematics, limb_segment

#: Default capsule radius (m) of a DH hand's limbs.
LINK_RADIUS = 0.009

#: Limbs shorter than this (m) get no capsule (see the module docstring).
MIN_LIMB = 1e-9


@dataclass(frozen=True, eq=False)
class LinkShape:
    """One collision shape of a hand at a posture.

    Attributes
    ----------
    name : str
        The link's name (``"index link 4"`` for a DH limb, the model file's link name otherwise).
    finger : str or None
        The DH finger whose Jacobian a contact on this shape uses, ``""`` for a tree link
        (named by ``link``), ``None`` for a shape that gives no contact (the palm).
    link : int, str or None
        The limb 1..m of DH ``finger``, or the tree link's name; ``None`` for the palm.
    geom : Geom
        The shape, placed in P (``geom.X_FG`` is its pose in P, m).
    """

    name: str
    finger: str | None
    link: int | str | None
    geom: Geom


def _cross(u, v) -> np.ndarray:
    """``u × v`` for (3,) vectors (np.cross's axis handling costs 10x this in the closing loop)."""
    return np.array(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def capsule_between(a, b, radius: float, name: str = "", trusted: bool = False) -> Geom:
    """A capsule :class:`Geom` of ``radius`` (m) whose axis runs from ``a`` to ``b`` (3,) in P.

    ``trusted=True`` (for :class:`CapsuleLinks`, whose radius is checked once and whose limbs
    are longer than :data:`MIN_LIMB`) skips the :class:`Geom` checks.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    L = float(np.linalg.norm(ab))
    z = ab / L
    k = int(np.argmin(np.abs(z)))
    e = np.zeros(3)
    e[k] = 1.0
    x = _cross(e, z)
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, _cross(z, x), z])
    X[:3, 3] = (a + b) / 2
    if not trusted:
        return Geom(GeomKind.CAPSULE, np.array([radius, L / 2]), X, name=name)
    # the closing loop builds ~15 of these per posture; Geom's checks (a rotation test per
    # frame) cost more than the collision query. X is orthonormal and right-handed by
    # construction and radius, L > 0 were checked by the caller, so the value is built unchecked.
    g = object.__new__(Geom)
    for k, v in (
        ("kind", GeomKind.CAPSULE),
        ("size", np.array([radius, L / 2])),
        ("X_FG", X),
        ("vertices", None),
        ("faces", None),
        ("name", name),
    ):
        object.__setattr__(g, k, v)
    return g


@dataclass(frozen=True, eq=False)
class CapsuleLinks:
    """Link shapes of a DH :class:`Hand`: a capsule of ``radius`` (m) around each limb segment."""

    hand: Hand
    radius: float = LINK_RADIUS

    def __post_init__(self):
        object.__setattr__(self, "radius", check_positive(self.radius, "link_radius"))

    def __call__(self, x) -> tuple[LinkShape, ...]:
        """The capsules (in P, m) at coordinates ``x`` (n,) (rad)."""
        out = []
        for name, T_P in self.hand.finger_frames(x).items():
            f = self.hand.finger(name)
            for link in range(1, f.n_joints + 1):
                a, b = limb_segment(f, T_P, link)
                if np.linalg.norm(b - a) < MIN_LIMB:
                    continue
                label = f"{name} link {link}"
                geom = capsule_between(a, b, self.radius, label, trusted=True)
                out.append(LinkShape(label, name, link, geom))
        return tuple(out)

    def labels(self) -> tuple[tuple[str, str, int], ...]:
        """``(name, finger, limb)`` of each capsule, in the order of :meth:`__call__` (a limb's
        length does not depend on the posture, so the same limbs have capsules at every one)."""
        cached = self.__dict__.get("_labels")
        if cached is not None:
            return cached
        out = []
        for f in self.hand.fingers:
            T = forward_kinematics(f, np.zeros(f.n_joints))
            for link in range(1, f.n_joints + 1):
                a, b = limb_segment(f, T, link)
                if np.linalg.norm(b - a) >= MIN_LIMB:
                    out.append((f"{f.name} link {link}", f.name, link))
        object.__setattr__(self, "_labels", tuple(out))
        return self.__dict__["_labels"]

    def reach(self) -> np.ndarray:
        """``R`` (S, n_joints) (m): a bound on the distance of any point of capsule s from the
        axis of joint j, 0 for a joint that does not move s. A move of the joints by ``dq``
        moves no point of capsule s by more than ``sum_j |dq_j| R[s, j]`` (revolute joints).

        Joint j turns about the axis through the origin of frame ``j`` (``STANDARD``; frame
        ``j + 1`` with ``MODIFIED``, 0-based j), and each DH row moves the next frame's origin
        by ``sqrt(a^2 + d^2)`` (its ``x`` and ``z`` offsets are orthogonal), so the capsule's
        end frame ``e`` (:func:`~synergrasp.model.kinematics.limb_segment`) is within the sum
        of those lengths of the rows from the axis to ``e`` (plus ``|tip|`` for the last limb,
        which ends at the tip); its start is nearer, and the distance to an axis is convex
        along the capsule's axis, so its ends bound every point of it."""
        cached = self.__dict__.get("_reach")
        if cached is not None:
            return cached
        hand = self.hand
        R = np.zeros((len(self.labels()), hand.n_joints))
        for k, (_, finger, link) in enumerate(self.labels()):
            f = hand.finger(finger)
            m = f.n_joints
            lengths = np.hypot(f.dh[:, 1], f.dh[:, 3])
            off = 0 if f.convention is DHConvention.STANDARD else 1
            e = min(link + off, m)  # the end frame (the last limb: frame m and the tip)
            tip = float(np.linalg.norm(f.tip)) if link == m else 0.0
            start = hand.joint_slice(finger).start
            for j in range(link):  # joints 0 .. link - 1 (0-based) move limb `link`
                R[k, start + j] = lengths[j + off : e].sum() + tip
        object.__setattr__(self, "_reach", R)
        return R

    def segments(self, X) -> tuple[np.ndarray, np.ndarray]:
        """The capsules' axis end points ``a``, ``b`` (B, S, 3) in P (m) at postures ``X``
        (B, n) (rad), capsules in :meth:`labels` order (:func:`limb_segment`'s rule)."""
        poses = link_poses_batch(self.hand, X)
        start, s_base, end, tip = self._segment_plan()
        based, far = self._segment_masks()
        o = poses[:, :, :3, 3]
        A = o[:, start]
        A[:, based] = s_base[based]  # a finger's first limb starts at its base
        B = o[:, end]  # a limb's end: its end link's origin, plus the tip for the last limbs
        if len(far):
            T = poses[:, end[far]]
            B[:, far] += (T[..., :3, :3] @ tip[far, :, None])[..., 0]
        return A, B

    def _segment_masks(self) -> tuple[np.ndarray, np.ndarray]:
        """The capsules that start at a finger's base (S,) bool and those whose end carries a
        tip offset (indices), from :meth:`_segment_plan`."""
        masks = self.__dict__.get("_masks")
        if masks is None:
            _, s_base, _, tip = self._segment_plan()
            based = ~np.any(np.isnan(s_base), axis=1)
            masks = (np.asarray(based, bool), np.flatnonzero(np.any(tip != 0, axis=1)))
            object.__setattr__(self, "_masks", masks)
        return masks

    def _segment_plan(self):
        """Where each capsule's ends come from in the link poses: the start's link index
        (S,), the start point where it is a finger's base (S, 3; NaN otherwise), the end's
        link index (S,) and the point in that link's frame (S, 3) (the tip, or its origin)."""
        plan = self.__dict__.get("_plan")
        if plan is not None:
            return plan
        hand = self.hand
        index = {name: i for i, name in enumerate(hand.link_names)}
        start, s_base, end, tip = [], [], [], []
        for _, finger, link in self.labels():
            f = hand.finger(finger)
            i, j = (link - 1, link) if f.convention is DHConvention.STANDARD else (link, link + 1)
            start.append(index[dh_link_name(f.name, i)] if i > 0 else 0)
            s_base.append(f.base[:3, 3] if i == 0 else np.full(3, np.nan))
            last = link == f.n_joints
            end.append(index[dh_link_name(f.name, f.n_joints if last else j)])
            tip.append(f.tip if last else np.zeros(3))
        plan = (  # (S,) and (S, 3) also without capsules
            np.array(start, int),
            np.array(s_base, float).reshape(-1, 3),
            np.array(end, int),
            np.array(tip, float).reshape(-1, 3),
        )
        object.__setattr__(self, "_plan", plan)
        return plan


def link_poses_batch(hand, X) -> np.ndarray:
    """Every link's pose ``X_PL`` (B, n_links, 4, 4) in P (m) at postures ``X`` (B, n), links
    in ``hand.link_names`` order: :meth:`Hand.link_poses_batch` (every synergrasp hand), else
    ``hand.link_poses`` posture by posture (a duck-typed hand, see :class:`ModelLinks`)."""
    batch = getattr(hand, "link_poses_batch", None)
    if batch is not None:
        return np.asarray(batch(X))
    names = hand.link_names
    return np.array([[P[n] for n in names] for P in map(hand.link_poses, np.atleast_2d(X))])


@dataclass(frozen=True, eq=False)
class ModelLinks:
    """Link shapes of a hand that carries its own (``link_poses(x)``, ``link_geoms``).

    Parameters
    ----------
    hand : Hand or object
        A model-file :class:`Hand`, or any object with ``link_poses`` and ``link_geoms``.
    links : mapping, optional
        Link name -> ``(finger, limb)`` of the contact on it; default ``hand.contact_links``
        if the hand has one, else (a tree :class:`Hand`) every moving link named by itself,
        ``("", link)`` (see the module docstring).
    palm_contacts : bool
        With the tree rule, whether the palm's links (moved by no joint) give contacts too.
        Default ``False``: the palm is collided and reported only.
    """

    hand: Hand
    links: Mapping[str, tuple[str, int | str]] | None = None
    palm_contacts: bool = False
    _map: dict = field(init=False, repr=False, compare=False)  # set in __post_init__

    def __post_init__(self):
        links = self.links if self.links is not None else getattr(self.hand, "contact_links", None)
        if links is None:
            links = tree_contact_links(self.hand, self.palm_contacts)
        object.__setattr__(self, "_map", dict(links))

    def __call__(self, x) -> tuple[LinkShape, ...]:
        """The link shapes (in P, m) at coordinates ``x`` (n,) (rad)."""
        poses = self.hand.link_poses(x)
        out = []
        for name, geoms in self.hand.link_geoms.items():
            finger, link = self._map.get(name, (None, None))
            for g in geoms:
                out.append(LinkShape(name, finger, link, g.placed(poses[name])))
        return tuple(out)


def tree_contact_links(hand: Hand, palm_contacts: bool = False) -> dict[str, tuple[str, str]]:
    """``{link: ("", link)}`` for every link of a tree :class:`Hand` that a joint moves, and
    for the palm's links (moved by no joint) too if ``palm_contacts``."""
    tree = getattr(hand, "tree", None)
    if tree is None:
        return {}
    return {
        name: ("", name)
        for name in tree.link_names
        if palm_contacts or bool(np.any(tree.moving_joints(name)))
    }


def link_shapes(hand, radius: float = LINK_RADIUS, palm_contacts: bool = False):
    """The link-shape source of ``hand``: :class:`ModelLinks` if it carries its own shapes
    (``link_poses`` and ``link_geoms``; ``palm_contacts`` says whether its palm gives
    contacts), else :class:`CapsuleLinks` of ``radius`` (m) around its DH limbs."""
    geoms = getattr(hand, "link_geoms", None)
    if geoms and any(geoms.values()) and hasattr(hand, "link_poses"):
        return ModelLinks(hand, palm_contacts=palm_contacts)
    return CapsuleLinks(hand, radius)
