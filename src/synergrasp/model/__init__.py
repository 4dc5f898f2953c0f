"""The grasp model: what a hand, its contacts and its synergies are, and the matrices they give.

Layer 1 (imports only :mod:`synergrasp.errors`, :mod:`synergrasp.checks`,
:mod:`synergrasp.linalg`, :mod:`synergrasp._data`). Kinematics of the fingers
(:mod:`.kinematics`), the hand and its coupling (:mod:`.hand`), contacts (:mod:`.contacts`),
the grasp matrix G (:mod:`.grasp_matrix`, (43)-(46)), the hand Jacobian J
(:mod:`.hand_jacobian`, (48)-(52)), stiffness K (:mod:`.stiffness`, (5)-(7)), synergies S
(:mod:`.synergies`), the internal-force subspaces E, E_s, P_s (:mod:`.subspaces`, (8)-(31)) and
the immutable :class:`Grasp` that ties them together (:mod:`.grasp`); G, J, K and E_s of many
grasps at once (over postures, object centres, contact sets) in :mod:`.batch`.
"""

from .batch import (
    GraspModel,
    GraspModelBatch,
    LinkContacts,
    build_contact_sets,
    build_grasps,
    build_offsets,
    build_postures,
    grasp_model,
)
from .contacts import Contact, ContactType, contact_frame, contact_nearest_to_centre
from .grasp import ContactSpec, Grasp
from .grasp_matrix import grasp_matrix
from .hand import Coupling, Hand, HandInfo
from .hand_jacobian import hand_jacobian
from .kinematics import DHConvention, Finger, forward_kinematics, point_jacobian
from .stiffness import contact_stiffness, joint_compliance, structural_compliance
from .subspaces import (
    EfficientBasis,
    InternalForces,
    SynergyResponse,
    efficient_internal_forces,
    internal_forces,
    synergy_response,
    weighted_pseudoinverse,
)
from .synergies import SynergyBasis, santello_synergies, select_synergies
from .synergy_pca import SynergyPCA, SynergyWarning, synergies_from_postures
from .tree import Joint, JointType, KinematicTree, Link

__all__ = [
    "Contact",
    "ContactSpec",
    "ContactType",
    "Coupling",
    "DHConvention",
    "EfficientBasis",
    "Finger",
    "Grasp",
    "GraspModel",
    "GraspModelBatch",
    "Hand",
    "HandInfo",
    "InternalForces",
    "Joint",
    "JointType",
    "KinematicTree",
    "Link",
    "LinkContacts",
    "SynergyBasis",
    "SynergyPCA",
    "SynergyResponse",
    "SynergyWarning",
    "build_contact_sets",
    "build_grasps",
    "build_offsets",
    "build_postures",
    "contact_frame",
    "contact_nearest_to_centre",
    "contact_stiffness",
    "efficient_internal_forces",
    "forward_kinematics",
    "grasp_matrix",
    "grasp_model",
    "hand_jacobian",
    "internal_forces",
    "joint_compliance",
    "point_jacobian",
    "santello_synergies",
    "select_synergies",
    "structural_compliance",
    "synergies_from_postures",
    "synergy_response",
    "weighted_pseudoinverse",
]
