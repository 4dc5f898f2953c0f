"""Grasp quality metrics: SynGrasp's indices, manipulability ellipsoids, Ferrari-Canny epsilon.

Layer beside :mod:`synergrasp.io` (imports :mod:`synergrasp.forces`, :mod:`synergrasp.model`
and below). Every index is computed on wrenches scaled by a characteristic length ``L`` (m),
an explicit argument (:mod:`.indices`); see ``docs/concepts/metrics.md``.
"""

from .epsilon import Epsilon, WrenchNorm, ferrari_canny_linearised, primitive_wrenches
from .epsilon_exact import ferrari_canny_exact, support_cone_program, support_exact
from .indices import (
    Manipulability,
    SynGraspIndices,
    characteristic_length,
    force_manipulability,
    hand_object_jacobian,
    kinematic_manipulability,
    scaled_grasp_matrix,
    syngrasp_indices,
)
from .report import GraspMetrics, grasp_metrics

__all__ = [
    "Epsilon",
    "GraspMetrics",
    "Manipulability",
    "SynGraspIndices",
    "WrenchNorm",
    "characteristic_length",
    "ferrari_canny_exact",
    "ferrari_canny_linearised",
    "force_manipulability",
    "grasp_metrics",
    "hand_object_jacobian",
    "kinematic_manipulability",
    "primitive_wrenches",
    "scaled_grasp_matrix",
    "support_cone_program",
    "support_exact",
    "syngrasp_indices",
]
