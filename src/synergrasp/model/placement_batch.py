"""Contacts of many grasps at once: the placement rules of :mod:`synergrasp.model.contacts` as
stacked array code.

Every limb of :meth:`Hand.limb_segment <synergrasp.model.hand.Hand.limb_segment>` runs from a
point ``a`` to a point ``b``, each fixed to one link: ``a = X_P,la p_a``, ``b = X_P,lb p_b``
(:func:`limb_anchors`). With the link poses of B postures (B, n_links, 4, 4) the limbs of all
contacts and instances are two gathers; the paper's nearest-point rule (Section 5.2), SynGrasp's
fraction rule and the deterministic frame :func:`~synergrasp.model.contacts.contact_frame`
follow as elementwise formulas over (B, k). :class:`ContactPlan` is the compiled form of a
grasp's contact list (what :meth:`ContactSpec.resolve
<synergrasp.model.grasp.ContactSpec.resolve>` does per contact, for B postures / centres).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from ..errors import ModelError
from .contacts import ON_SEGMENT_TOL, Contact, ContactType, contact_frame, contact_label
from .hand import Hand
from .kinematics import DHConvention, dh_link_name
from .tree import KinematicTree


def _link_of(hand: Hand, finger: str, link) -> int:
    """Index in ``hand.link_names`` of the link a contact names (checked), kept on the hand."""
    cache = hand.__dict__.setdefault("_contact_links", {})
    key = (finger, link)
    if key not in cache:
        cache[key] = cast(KinematicTree, hand.tree).link_index(hand.resolve_link(finger, link))
    return cache[key]


def limb_anchors(hand: Hand, finger: str, link) -> tuple[int, np.ndarray, int, np.ndarray]:
    """:func:`_limb_anchors`, kept on the (immutable) hand per ``(finger, link)``."""
    cache = hand.__dict__.setdefault("_limb_anchors", {})
    key = (finger, link)
    if key not in cache:
        cache[key] = _limb_anchors(hand, finger, link)
    return cache[key]


def _limb_anchors(hand: Hand, finger: str, link) -> tuple[int, np.ndarray, int, np.ndarray]:
    """``(la, p_a, lb, p_b)``: the limb of a contact's link as two points, ``p_a`` (3,) fixed to
    link ``la`` and ``p_b`` (3,) to link ``lb`` (indices into ``hand.link_names``, points in the
    link frames, m), so that ``hand.limb_segment(x, finger, link)`` is ``(X_P,la p_a, X_P,lb p_b)``
    at every posture x."""
    name = hand.resolve_link(finger, link)
    tree = cast(KinematicTree, hand.tree)
    idx = tree.link_index
    zero = np.zeros(3)
    dh_of = getattr(hand, "_dh_of", {})
    if name in dh_of:
        f, l = dh_of[name]
        fg = hand.finger(f)
        m = fg.n_joints
        frame = lambda j: idx(dh_link_name(f, j))  # noqa: E731  (frame j >= 1 of the chain)
        std = fg.convention is DHConvention.STANDARD
        start = l - 1 if std else l
        # frame 0 is the finger's base T_P0, a point of the palm (whose pose is I in a DH hand)
        a = (0, fg.base[:3, 3].copy()) if start == 0 else (frame(start), zero)
        b = (frame(l + 1 if not std else l), zero) if l < m else (frame(m), fg.tip.copy())
        return a[0], a[1], b[0], b[1]
    i = idx(name)
    kids = tree.children(name)
    if len(kids) == 1:
        return i, zero, idx(kids[0]), zero
    return i, zero, i, hand.limb_end_point(name, len(kids)).copy()


def contact_frames(n: np.ndarray) -> np.ndarray:
    """:func:`~synergrasp.model.contacts.contact_frame` of unit normals ``n`` (..., 3): frames
    (..., 3, 3) with columns ``t1, t2, n``, ``t1`` the palm axis least aligned with n (x, y, z on
    ties) projected on the tangent plane."""
    e = np.arange(3) == np.argmin(np.abs(n), axis=-1)[..., None]
    t1 = e - np.where(e, n, 0.0).sum(axis=-1, keepdims=True) * n
    t1 /= np.sqrt(np.sum(t1 * t1, axis=-1, keepdims=True))
    R = np.empty(n.shape + (3,))
    R[..., 0], R[..., 1], R[..., 2] = t1, cross(n, t1), n
    return R


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over the last axis (3,) of broadcastable arrays (``np.cross`` without its
    axis bookkeeping)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0], out[..., 1], out[..., 2] = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    return out


def transform_points(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``X p`` for poses X (..., 4, 4) and points p (..., 3) (broadcast), m."""
    return (X[..., :3, :3] @ p[..., None])[..., 0] + X[..., :3, 3]


@dataclass(frozen=True, eq=False)
class ContactPlan:
    """A grasp's contact list compiled for stacked placement (k contacts).

    - ``links`` (k,) int: the link each contact is fixed to (Jacobian), in ``hand.link_names``;
    - ``types``: the contact types; ``specs``: the contacts as given (for messages);
    - ``la``, ``lb`` (k,) int and ``pa``, ``pb`` (k, 3) m: limb anchors (:func:`limb_anchors`);
    - ``t`` (k,): the fraction along the limb, NaN for the nearest-point rule;
    - ``fixed`` (k,) bool: point and frame given in P (``p_PC`` (k, 3) m, ``R_PC`` (k, 3, 3));
    - ``R_given`` (k,) bool: the frame is ``R_PC`` (a fraction contact with a given normal), else
      the normal points to the object centre.
    """

    links: np.ndarray
    types: tuple[ContactType, ...]
    specs: tuple
    la: np.ndarray
    pa: np.ndarray
    lb: np.ndarray
    pb: np.ndarray
    t: np.ndarray
    fixed: np.ndarray
    R_given: np.ndarray
    p_PC: np.ndarray
    R_PC: np.ndarray

    @classmethod
    def of(cls, hand: Hand, contacts, x, p_PE) -> ContactPlan:
        """The plan of ``contacts`` (Contact or :class:`~synergrasp.model.grasp.ContactSpec`
        values, checked); ``x`` (n,) and ``p_PE`` (3,) resolve the contacts given in P."""
        k = len(contacts)
        links, la, lb = (np.zeros(k, dtype=int) for _ in range(3))
        pa, pb, p_PC = (np.zeros((k, 3)) for _ in range(3))
        R_PC = np.tile(np.eye(3), (k, 1, 1))
        t = np.full(k, np.nan)
        fixed, R_given = np.zeros(k, dtype=bool), np.zeros(k, dtype=bool)
        for i, s in enumerate(contacts):
            links[i] = _link_of(hand, s.finger, s.link)
            if isinstance(s, Contact) or s.p_PC is not None:  # given in P (checked on creation)
                fixed[i], p_PC[i] = True, s.p_PC
                R_PC[i] = s.R_PC if s.R_PC is not None else contact_frame(s.normal)
                continue
            la[i], pa[i], lb[i], pb[i] = limb_anchors(hand, s.finger, s.link)
            if s.fraction is not None:
                t[i] = s.fraction
                if s.normal is not None:
                    R_given[i] = True
                    R_PC[i] = contact_frame(s.normal)
        types = tuple(ContactType.parse(s.type) for s in contacts)
        return cls(links, types, tuple(contacts), la, pa, lb, pb, t, fixed, R_given, p_PC, R_PC)

    def place(self, X_PL: np.ndarray, p_PE: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contact points ``p_PC`` (B, k, 3) m and frames ``R_PC`` (B, k, 3, 3) in P for link
        poses ``X_PL`` (B or 1, n_links, 4, 4) and object centres ``p_PE`` (B, 3) m.

        Raises ModelError where a normal towards the centre is undefined (centre on the limb
        or at the point), naming the contact and the instance.
        """
        a = transform_points(X_PL[:, self.la], self.pa)
        b = transform_points(X_PL[:, self.lb], self.pb)
        ab = b - a
        L2 = np.sum(ab * ab, axis=-1)
        c = p_PE[:, None, :]
        # a zero-length limb has (c - a) . ab = 0, so t = 0 there as in nearest_point_on_segment
        t_near = np.clip(np.sum((c - a) * ab, axis=-1) / np.where(L2 > 0.0, L2, 1.0), 0.0, 1.0)
        t = np.where(np.isnan(self.t), t_near, self.t)
        p = a + t[..., None] * ab
        d = c - p
        dist = np.sqrt(np.sum(d * d, axis=-1))
        towards = ~(self.fixed | self.R_given)
        bad = towards & (dist < ON_SEGMENT_TOL)
        if bad.any():
            b_i, k_i = (int(v[0]) for v in np.nonzero(bad))
            raise ModelError(
                f"{contact_label(self.specs[k_i].finger, self.specs[k_i].link)} (instance {b_i}): "
                f"the object centre "
                f"{np.round(p_PE[min(b_i, len(p_PE) - 1)], 6).tolist()} m lies on the contact's "
                "limb point, so the contact normal is undefined; move the centre off the limb"
            )
        R = contact_frames(d / np.where(dist > 0.0, dist, 1.0)[..., None])
        R = np.where(towards[:, None, None], R, self.R_PC)
        p = np.where(self.fixed[:, None], self.p_PC, p)
        return p, R
