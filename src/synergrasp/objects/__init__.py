"""Objects and contacts from geometry: shapes to grasp, where links touch them, closing the hand.

Layer 2, beside :mod:`synergrasp.hands` and :mod:`synergrasp.forces` (imports
:mod:`synergrasp.model` and below). Needs the ``objects`` extra (``coal``, ``trimesh``) at call
time only. :class:`GraspObject` (:mod:`.shapes`) is a collision shape in the palm frame with an
optional mass; :func:`contacts_from_geometry` (:mod:`.search`) finds the contacts of a hand's link
shapes (:mod:`.links`) with it through coal (:mod:`.collision`); :func:`close_hand`
(:mod:`.closing`) closes the hand along a synergy until its links touch.
"""

from .closing import ClosingResult, close_hand
from .collision import Proximity, proximity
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
    "box",
    "capsule",
    "capsule_between",
    "close_hand",
    "contacts_from_geometry",
    "cylinder",
    "geom_surface",
    "link_shapes",
    "mesh_geom",
    "proximity",
    "sphere",
]
