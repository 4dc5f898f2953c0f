"""Contacts from geometry: where a hand's link shapes touch the object, at one posture.

For each link, :func:`~synergrasp.objects.collision.proximity` gives the signed distance to the
object and its witness points. A link *touches* when its distance is at most ``tolerance`` (it
is then apart by less than the tolerance, or penetrates by less than it, or by more: a
*penetration* beyond the tolerance, reported). Each touching link of a finger gives **one**
contact:

- the contact point ``p_PC`` is the witness point on the object's surface;
- the normal ``n`` is the object's inward normal there (from the link into the object, the
  convention of :mod:`synergrasp.model.contacts`): coal's normal from the link to the object,
  which for a separated pair is ``(p_object - p_link) / distance`` and for a penetrating pair the
  direction of least penetration (EPA);
- the type is the grasp file's contact type.

A link that touches in a patch (a capsule lying flat on a box face, a cylinder's side along a
cylinder) has a whole set of closest points; coal returns one of them (its witness point), and
that single point is the contact. A patch that must carry a moment is modelled with a soft-finger
contact (its torsional moment) or by giving the patch's corners as explicit ``[[contacts]]``.
A link with several shapes takes the shape nearest the object. The palm (a link with no finger)
is collided and reported, and gives no contact (it has no joints to transmit force through).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_nonnegative
from ..model.contacts import Contact, ContactType
from ..model.geometry import GeomKind
from .collision import coal_shape, proximity
from .distance import CLOSED_FORM, segment_distances
from .links import LinkShape
from .shapes import GraspObject

#: Default contact tolerance (m): a link within 0.5 mm of the object (apart or inside) touches.
TOLERANCE = 5e-4


@dataclass(frozen=True)
class LinkDistance:
    """One link against the object: signed distance (m), points and normal in P.

    ``p_object`` (3,) is the witness point on the object's surface (the contact point), ``p_link``
    (3,) the one on the link, ``n`` (3,) the object's inward normal at ``p_object``.
    """

    name: str
    finger: str | None
    link: int | str | None
    distance: float
    p_object: np.ndarray
    p_link: np.ndarray
    n: np.ndarray


@dataclass(frozen=True)
class GeometryContacts:
    """The result of :func:`contacts_from_geometry`.

    Attributes
    ----------
    contacts : tuple of Contact
        One per touching finger link, in the order of the link shapes.
    links : tuple of LinkDistance
        Every link (palm included) with its signed distance, nearest shape first per link.
    tolerance : float
        The tolerance used (m).
    """

    contacts: tuple[Contact, ...]
    links: tuple[LinkDistance, ...]
    tolerance: float

    @property
    def touching(self) -> tuple[LinkDistance, ...]:
        """Links within the tolerance of the object, palm included."""
        return tuple(ld for ld in self.links if ld.distance <= self.tolerance)

    @property
    def penetrating(self) -> tuple[LinkDistance, ...]:
        """Links inside the object by more than the tolerance."""
        return tuple(ld for ld in self.links if ld.distance < -self.tolerance)

    @property
    def max_penetration(self) -> float:
        """Deepest penetration of any link (m); 0 if none penetrates."""
        return max((max(0.0, -ld.distance) for ld in self.links), default=0.0)

    def describe_penetration(self) -> str:
        """``"index link 4 by 3.1 mm, palm by 0.8 mm"`` for the links beyond the tolerance."""
        return ", ".join(f"{ld.name} by {-ld.distance * 1e3:.3g} mm" for ld in self.penetrating)


def link_distances(shapes: Sequence[LinkShape], obj: GraspObject) -> tuple[LinkDistance, ...]:
    """Signed distance of every link to the object (a link's nearest shape), in link order.

    Capsules against a sphere, capsule, box or cylinder take the closed forms of
    :mod:`.distance` (all at once), every other pair coal's :func:`~.collision.proximity`.
    """
    shapes = list(shapes)
    closed = obj.geom.kind in CLOSED_FORM
    caps = [i for i, s in enumerate(shapes) if closed and s.geom.kind is GeomKind.CAPSULE]
    found: dict[int, tuple] = {}
    if caps:
        X = np.array([shapes[i].geom.X_FG for i in caps])
        size = np.array([shapes[i].geom.size for i in caps])
        half = X[:, :3, 2] * size[:, 1:2]
        res = segment_distances(X[:, :3, 3] - half, X[:, :3, 3] + half, size[:, 0], obj.geom, True)
        for k, i in enumerate(caps):
            found[i] = (float(res.d[k]), res.p_obj[k], res.p_link[k], res.n[k])
    target = None
    best: dict[str, LinkDistance] = {}
    for i, s in enumerate(shapes):
        if i not in found:
            target = coal_shape(obj.geom) if target is None else target
            pr = proximity(s.geom, obj.geom, shape_B=target)
            found[i] = (pr.distance, pr.p_B, pr.p_A, pr.n)
        ld = LinkDistance(s.name, s.finger, s.link, *found[i])
        if s.name not in best or ld.distance < best[s.name].distance:
            best[s.name] = ld
    return tuple(best.values())


def contacts_from_geometry(
    shapes: Sequence[LinkShape],
    obj: GraspObject,
    tolerance: float = TOLERANCE,
    contact_type=ContactType.HARD_FINGER,
) -> GeometryContacts:
    """The contacts of links touching ``obj`` (see the module docstring).

    Parameters
    ----------
    shapes : sequence of LinkShape
        The hand's shapes in P at the posture (a link-shape source's output).
    obj : GraspObject
    tolerance : float
        Distance (m) within which a link touches (apart or penetrating).
    contact_type : ContactType or str
        The model of every contact found.

    Returns
    -------
    GeometryContacts
        Contacts (point on the object's surface in P, m; normal into the object) and every
        link's distance; penetration beyond ``tolerance`` is reported, not raised.
    """
    tolerance = check_nonnegative(tolerance, "contact tolerance")
    return geometry_contacts(
        link_distances(shapes, obj), tolerance, ContactType.parse(contact_type)
    )


def geometry_contacts(
    links: tuple[LinkDistance, ...], tolerance: float, t: ContactType
) -> GeometryContacts:
    """The contacts (of type ``t``) of the finger links within ``tolerance`` (m) in ``links``."""
    contacts = tuple(
        Contact.from_normal(ld.finger, ld.link, ld.p_object, ld.n, t)
        for ld in links
        if ld.finger is not None and ld.link is not None and ld.distance <= tolerance
    )
    return GeometryContacts(contacts, links, tolerance)


def closed_contacts(
    links: tuple[LinkDistance, ...], tolerance: float, t: ContactType
) -> GeometryContacts:
    """:func:`geometry_contacts` of a closing's links, without the checks of a hand-placed
    contact: the witness points and unit normals come from the closed forms or coal (finite,
    ``|n| = 1``), so each frame is :func:`~synergrasp.model.contacts.contact_frame`'s formula
    evaluated on all normals at once (columns ``t1, t2, n``, ``t1`` the palm axis least
    aligned with ``n`` projected on the tangent plane) and each Contact is set field by field
    (``tests/test_closed_contacts.py``: equal to the checked construction)."""
    return closed_contacts_many([links], tolerance, t)[0]


def closed_contacts_many(
    many: Sequence[tuple[LinkDistance, ...]], tolerance: float, t: ContactType
) -> list[GeometryContacts]:
    """:func:`closed_contacts` of each closing's links in ``many``, the frames of all their
    contacts computed at once (row by row the same operations, so the same frames)."""
    sel = [
        [
            ld
            for ld in links
            if ld.finger is not None and ld.link is not None and ld.distance <= tolerance
        ]
        for links in many
    ]
    flat = [ld for s in sel for ld in s]
    R = _frames(np.array([ld.n for ld in flat], float).reshape(-1, 3))
    out, at = [], 0
    for links, s in zip(many, sel, strict=True):
        contacts = []
        for ld, R_PC in zip(s, R[at : at + len(s)], strict=True):
            c = object.__new__(Contact)
            for name, value in (
                ("finger", ld.finger),
                ("link", ld.link),
                ("p_PC", np.array(ld.p_object, float)),
                ("R_PC", R_PC),
                ("type", t),
            ):
                object.__setattr__(c, name, value)
            contacts.append(c)
        at += len(s)
        out.append(GeometryContacts(tuple(contacts), links, tolerance))
    return out


def _frames(n: np.ndarray) -> np.ndarray:
    """Contact frames (k, 3, 3) (columns ``t1, t2, n``) of unit normals ``n`` (k, 3)."""
    k = np.argmin(np.abs(n), axis=1)
    t1 = -n[np.arange(len(n)), k][:, None] * n
    t1[np.arange(len(n)), k] += 1.0  # a - (a . n) n with a the k-th palm axis
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return np.stack([t1, np.cross(n, t1), n], axis=-1)
