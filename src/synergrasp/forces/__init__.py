"""Contact forces: friction cones, force closure, force optimisation, the barrier index.

Layer 2 (imports :mod:`synergrasp.model` and below). The force problem every program takes
(:mod:`.problem`: :class:`ForceProblem`, built and validated once), one status vocabulary
(:mod:`.status`: :class:`Status`), cones (:mod:`.cones`), the Clarabel
patterns and the retry policy (:mod:`.conic`), force closure (:mod:`.closure`, Definition 1),
grasping-force optimisation (:mod:`.optimize`, (34)), the barrier quality index
(:mod:`.barrier`, (35)-(42)) and the batched path for many problems (:mod:`.batch`).
"""

from .barrier import (
    BarrierResult,
    BarrierStatus,
    barrier_function,
    barrier_of,
    barrier_quality,
    barrier_quality_arrays,
    solve_barrier,
)
from .closure import (
    MARGIN_TOL,
    ClosureResult,
    ClosureStatus,
    force_closure,
    force_closure_arrays,
    solve_closure,
)
from .cones import ContactCones, contact_cones
from .conic import SolverCache
from .optimize import (
    Cost,
    ForceOptimum,
    GFOStatus,
    optimize_forces,
    optimize_forces_arrays,
    solve_gfo,
)
from .problem import ForceProblem, force_problem
from .status import Status

__all__ = [
    "MARGIN_TOL",
    "BarrierResult",
    "BarrierStatus",
    "ClosureResult",
    "ClosureStatus",
    "ContactCones",
    "Cost",
    "ForceOptimum",
    "ForceProblem",
    "GFOStatus",
    "SolverCache",
    "Status",
    "barrier_function",
    "barrier_of",
    "barrier_quality",
    "barrier_quality_arrays",
    "contact_cones",
    "force_closure",
    "force_closure_arrays",
    "force_problem",
    "optimize_forces",
    "optimize_forces_arrays",
    "solve_barrier",
    "solve_closure",
    "solve_gfo",
]
