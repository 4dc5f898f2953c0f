"""synergrasp: grasp analysis of hands driven by postural synergies.

Implements the softly underactuated model of Gabiccini, Bicchi, Prattichizzo and Malvezzi, "On
the role of hand synergies in the optimal choice of grasping forces", Autonomous Robots 31
(2011): grasp matrix, hand Jacobian, contact stiffness, active and passive internal forces with
synergies. SI units throughout (m, N, rad, N/m, N·m/rad); wrenches are force then moment.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .barrier import (
    BarrierResult,
    BarrierStatus,
    barrier_function,
    barrier_quality,
    barrier_quality_arrays,
)
from .closure import MARGIN_TOL, ClosureResult, ClosureStatus, force_closure, force_closure_arrays
from .cones import ContactCones, contact_cones
from .conic import SolverCache
from .contacts import Contact, ContactType, contact_frame, contact_nearest_to_centre
from .errors import GraspFileError, InputError, ModelError, SynergraspError
from .grasp import ContactSpec, Grasp
from .grasp_matrix import grasp_matrix
from .hand import Hand
from .hand_jacobian import hand_jacobian
from .kinematics import DHConvention, Finger, forward_kinematics, point_jacobian
from .linalg import RankTol
from .optimize import Cost, ForceOptimum, GFOStatus, optimize_forces, optimize_forces_arrays
from .paradigmatic import paradigmatic_hand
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

__all__ = [
    "MARGIN_TOL",
    "BarrierResult",
    "BarrierStatus",
    "ClosureResult",
    "ClosureStatus",
    "Contact",
    "ContactCones",
    "ContactSpec",
    "ContactType",
    "Cost",
    "DHConvention",
    "EfficientBasis",
    "Finger",
    "ForceOptimum",
    "GFOStatus",
    "Grasp",
    "GraspFileError",
    "Hand",
    "InputError",
    "InternalForces",
    "ModelError",
    "RankTol",
    "SolverCache",
    "SynergraspError",
    "SynergyBasis",
    "SynergyResponse",
    "barrier_function",
    "barrier_quality",
    "barrier_quality_arrays",
    "contact_cones",
    "contact_frame",
    "contact_nearest_to_centre",
    "contact_stiffness",
    "efficient_internal_forces",
    "force_closure",
    "force_closure_arrays",
    "forward_kinematics",
    "grasp_matrix",
    "hand_jacobian",
    "internal_forces",
    "joint_compliance",
    "optimize_forces",
    "optimize_forces_arrays",
    "paradigmatic_hand",
    "point_jacobian",
    "santello_synergies",
    "select_synergies",
    "structural_compliance",
    "synergy_response",
    "weighted_pseudoinverse",
]  # fmt: skip
