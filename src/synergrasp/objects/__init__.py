"""Objects and contacts from geometry: shapes to grasp, where links touch them, closing the hand.

Layer 2, beside :mod:`synergrasp.hands` and :mod:`synergrasp.forces` (imports
:mod:`synergrasp.model` and below). Needs the ``objects`` extra (``coal``, ``trimesh``) at call
time only. :class:`GraspObject` (:mod:`.shapes`) is a collision shape in the palm frame with an
optional mass; :func:`contacts_from_geometry` (:mod:`.search`) finds the contacts of a hand's link
shapes (:mod:`.links`) with it through coal (:mod:`.collision`); :func:`close_hand`
(:mod:`.closing`) closes the hand along a synergy until its links touch, :func:`close_many`
(:mod:`.closing_batched`) a population of pre-shapes at once (in C for a DH hand's capsules
on a primitive, :mod:`.closing_compiled`); :mod:`.distance` holds the
closed-form capsule distances to primitives.
"""

from .closing import ClosingResult, close_hand
from .closing_batched import close_many
from .collision import Proximity, proximity
from .distance import SegmentDistances, segment_distances
from .links import LINK_RADIUS, CapsuleLinks, LinkShape, ModelLinks, capsule_between, link_shapes
from .search import TOLERANCE, GeometryContacts, LinkDistance, contacts_from_geometry
from .shapes import GraspObject, box, capsule, cylinder, geom_surface, mesh_geom, sphere

__all__ = [
    "LINK_RADIUS",
    "TOLERANCE",
    "CapsuleLinks",
    "ClosingResult",
    "GeometryContacts",
    "GraspObject",
    "LinkDistance",
    "LinkShape",
    "ModelLinks",
    "Proximity",
    "SegmentDistances",
    "box",
    "capsule",
    "capsule_between",
    "close_hand",
    "close_many",
    "contacts_from_geometry",
    "cylinder",
    "geom_surface",
    "link_shapes",
    "mesh_geom",
    "proximity",
    "segment_distances",
    "sphere",
]
