"""Contact forces: friction cones, force closure, force optimisation, the barrier index.

Layer 2 (imports :mod:`synergrasp.model` and below). Cones (:mod:`.cones`), the Clarabel
patterns and the retry policy (:mod:`.conic`), force closure (:mod:`.closure`, Definition 1),
grasping-force optimisation (:mod:`.optimize`, (34)), the barrier quality index
(:mod:`.barrier`, (35)-(42)) and the batched path for many problems (:mod:`.batch`).
"""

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
from .optimize import Cost, ForceOptimum, GFOStatus, optimize_forces, optimize_forces_arrays

__all__ = [
    "MARGIN_TOL",
    "BarrierResult",
    "BarrierStatus",
    "ClosureResult",
    "ClosureStatus",
    "ContactCones",
    "Cost",
    "ForceOptimum",
    "GFOStatus",
    "SolverCache",
    "barrier_function",
    "barrier_quality",
    "barrier_quality_arrays",
    "contact_cones",
    "force_closure",
    "force_closure_arrays",
    "optimize_forces",
    "optimize_forces_arrays",
]
