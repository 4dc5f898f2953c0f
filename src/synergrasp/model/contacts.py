"""Contacts: where a finger link touches the object, the contact frame and the contact model.

A contact frame ``C_i`` has rotation ``R_PC`` (3, 3) whose columns are, in palm coordinates,
tangent ``t1``, tangent ``t2`` and the normal ``n``; ``n`` points from the finger *into* the
object, so a pushing force has a positive normal component. A contact force ``f_i`` holds its
components in ``C_i``:

- hard finger (PCWF): ``(f_t1, f_t2, f_n)`` (N), 3 components;
- soft finger (SF): ``(f_t1, f_t2, f_n, m_n)`` (N, N, N, N·m), 4 components, ``m_n`` the
  torsional moment about ``n``;
- frictionless point: ``(f_n,)`` (N), 1 component.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_rotation, check_unit_vector, check_vector
from ..errors import InputError, ModelError


class ContactType(enum.Enum):
    """Contact model; ``value`` is the name used in grasp files."""

    HARD_FINGER = "hard_finger"
    SOFT_FINGER = "soft_finger"
    FRICTIONLESS = "frictionless"

    @property
    def size(self) -> int:
        """Number of force components (3, 4 or 1)."""
        return _SIZES[self]

    @property
    def normal_index(self) -> int:
        """Index of the normal component ``f_n`` within the contact's components."""
        return 0 if self is ContactType.FRICTIONLESS else 2

    @classmethod
    def parse(cls, value) -> ContactType:
        """A :class:`ContactType` from itself, its value or an alias (``pcwf``, ``hf``, ``sf``,
        ``pc``)."""
        if isinstance(value, ContactType):
            return value
        key = str(value).lower().replace("-", "_").replace(" ", "_")
        if key in _ALIASES:
            return _ALIASES[key]
        raise InputError(
            "contact type: expected one of 'hard_finger' (alias 'pcwf'), 'soft_finger' ('sf'), "
            f"'frictionless' ('pc'), got {value!r}"
        )


_SIZES = {ContactType.HARD_FINGER: 3, ContactType.SOFT_FINGER: 4, ContactType.FRICTIONLESS: 1}
_ALIASES = {t.value: t for t in ContactType} | {
    "pcwf": ContactType.HARD_FINGER,
    "hf": ContactType.HARD_FINGER,
    "hard": ContactType.HARD_FINGER,
    "sf": ContactType.SOFT_FINGER,
    "soft": ContactType.SOFT_FINGER,
    "pc": ContactType.FRICTIONLESS,
    "frictionless_point": ContactType.FRICTIONLESS,
}


def contact_frame(n) -> np.ndarray:
    """Deterministic contact frame ``R_PC`` (3, 3) from a normal ``n`` (3,) in P.

    ``t1`` is the palm axis (x, then y, then z on ties) least aligned with ``n``, projected on the
    tangent plane and normalised; ``t2 = n × t1``; columns ``[t1, t2, n]`` form a right-handed
    frame. Quantities that do not depend on the tangent choice (ranks, costs, quality indices) are
    unchanged by any other choice.
    """
    n = check_unit_vector(n, "normal")
    k = int(np.argmin(np.abs(n)))
    a = np.zeros(3)
    a[k] = 1.0
    t1 = a - (a @ n) * n
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.column_stack([t1, t2, n])


@dataclass(frozen=True, eq=False)
class Contact:
    """A contact on link ``link`` (1-based) of DH finger ``finger``, or on a named link.

    Attributes
    ----------
    finger : str
        The DH finger; ignored (may be ``""``) when ``link`` is a link name.
    link : int or str
        1..m: the finger's link, moved by its joints 1..link; or the name of any link of the
        hand's tree (the palm included), moved by the joints between the root and it.
    p_PC : ndarray, shape (3,)
        The contact point in the palm frame P (m).
    R_PC : ndarray, shape (3, 3)
        Contact frame in P: columns ``t1, t2, n`` (``n`` into the object).
    type : ContactType
    """

    finger: str
    link: int | str
    p_PC: np.ndarray
    R_PC: np.ndarray
    type: ContactType = ContactType.HARD_FINGER

    def __post_init__(self):
        label = contact_label(self.finger, self.link)
        object.__setattr__(self, "p_PC", check_vector(self.p_PC, f"{label} point", 3))
        object.__setattr__(self, "R_PC", check_rotation(self.R_PC, f"{label} frame"))
        object.__setattr__(self, "type", ContactType.parse(self.type))

    @property
    def label(self) -> str:
        """``"index link 3"`` or the link's name, for reports."""
        return self.link if isinstance(self.link, str) else f"{self.finger} link {self.link}"

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``n`` (3,) in P, into the object."""
        return self.R_PC[:, 2]

    @property
    def size(self) -> int:
        return self.type.size

    @classmethod
    def from_normal(
        cls, finger: str, link: int | str, p_PC, n, type=ContactType.HARD_FINGER
    ) -> Contact:
        """A contact whose frame is :func:`contact_frame` of the normal ``n`` (3,) in P."""
        return cls(finger, link, p_PC, contact_frame(n), type)


def contact_label(finger: str, link) -> str:
    """How messages name a contact: ``contact on 'index' link 3`` or ``contact on link 'x'``."""
    return (
        f"contact on link {link!r}"
        if isinstance(link, str)
        else f"contact on {finger!r} link {link}"
    )


def nearest_point_on_segment(a, b, p) -> tuple[np.ndarray, float]:
    """Point of segment ``a → b`` (each (3,), m) nearest to ``p`` (3,), and its parameter t in [0, 1]."""
    a, b, p = (check_vector(v, nm, 3) for v, nm in ((a, "a"), (b, "b"), (p, "p")))
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 == 0.0 else float(np.clip((p - a) @ ab / L2, 0.0, 1.0))
    return a + t * ab, t


#: Closest distance (m) from the object centre to a limb below which the normal is undefined.
ON_SEGMENT_TOL = 1e-9


def contact_nearest_to_centre(hand, x, finger: str, link, p_PE, type=ContactType.HARD_FINGER):
    """The paper's placement rule (Section 5.2) for one limb.

    The contact point is the point of limb ``link`` of ``finger`` (its segment, see
    :meth:`~synergrasp.model.hand.Hand.limb_segment`; ``link`` a number of a DH finger or a
    link name) nearest to the object centre ``p_PE``; the normal points from it to ``p_PE``.

    Parameters
    ----------
    hand : Hand
    x : array_like, shape (n,)
        Posture in the hand's coordinates (rad).
    finger : str
    link : int
    p_PE : array_like, shape (3,)
        Object centre E in P (m).
    type : ContactType or str

    Raises
    ------
    ModelError
        If the centre lies on the segment (closer than :data:`ON_SEGMENT_TOL`), so that the normal
        is undefined.
    """
    if not isinstance(link, str):
        link = hand.finger(finger).check_link(link)
    p_PE = check_vector(p_PE, "object centre", 3)
    a, b = hand.limb_segment(x, finger, link)
    p, _ = nearest_point_on_segment(a, b, p_PE)
    return _towards(
        finger,
        link,
        p,
        p_PE,
        type,
        (
            f"{contact_label(finger, link)}: the object centre {np.round(p_PE, 6).tolist()} m "
            "lies on the limb, so the contact normal is undefined; move the centre off the limb"
        ),
    )


def _towards(finger, link, p, p_PE, type, message: str) -> Contact:
    """The contact at ``p`` with its normal towards ``p_PE``; ModelError(message) if they meet."""
    d = p_PE - p
    dist = float(np.linalg.norm(d))
    if dist < ON_SEGMENT_TOL:
        raise ModelError(message)
    return Contact.from_normal(finger, link, p, d / dist, type)


def contact_at_fraction(
    hand,
    x,
    finger: str,
    link: int | str,
    fraction: float,
    p_PE,
    type=ContactType.HARD_FINGER,
    normal=None,
) -> Contact:
    """SynGrasp's placement (``SGaddContact``): the point ``a + fraction (b - a)`` of limb
    ``link`` of ``finger`` (segment ``a -> b`` of :func:`~synergrasp.model.kinematics.limb_segment`,
    0 = the link's base joint, 1 = its end) at posture ``x`` (n,), normal ``normal`` (3,) in P or,
    if omitted, from the point towards the object centre ``p_PE`` (3,) m.

    Raises
    ------
    ModelError
        If no normal is given and the point is at the centre.
    """
    if not isinstance(link, str):
        link = hand.finger(finger).check_link(link)
    a, b = hand.limb_segment(x, finger, link)  # a DH limb, or a tree link's (Hand.limb_segment)
    p = a + float(fraction) * (b - a)
    if normal is not None:
        return Contact.from_normal(
            finger,
            link,
            p,
            check_unit_vector(np.asarray(normal, float) / np.linalg.norm(normal), "normal"),
            type,
        )
    return _towards(
        finger,
        link,
        p,
        check_vector(p_PE, "object centre", 3),
        type,
        (
            f"{contact_label(finger, link)} at fraction {fraction}: the point is the object "
            "centre, so the normal is undefined; give a normal or move the centre"
        ),
    )


def contact_sizes(contacts: Sequence[Contact]) -> np.ndarray:
    """Number of force components of each contact, shape (k,)."""
    return np.array([c.size for c in contacts], dtype=int)


def contact_offsets(contacts: Sequence[Contact]) -> np.ndarray:
    """Start index of each contact's components in ``f``, shape (k + 1,) (last entry = c)."""
    return np.concatenate([[0], np.cumsum(contact_sizes(contacts))]).astype(int)


def normal_indices(contacts: Sequence[Contact]) -> np.ndarray:
    """Index in ``f`` (c,) of each contact's normal component, shape (k,)."""
    off = contact_offsets(contacts)
    return np.array([off[i] + c.type.normal_index for i, c in enumerate(contacts)], dtype=int)


def check_contacts(hand, contacts: Sequence[Contact]) -> tuple[Contact, ...]:
    """Return the contacts after checking each names a link of ``hand``."""
    contacts = tuple(contacts)
    if not contacts:
        raise InputError("contacts: expected at least one contact, got none")
    for c in contacts:
        if not isinstance(c, Contact):
            raise InputError(f"contacts: expected Contact objects, got {type(c).__name__}")
        hand.resolve_link(c.finger, c.link)
    return contacts
