"""One status vocabulary for every force program: closure, optimisation, barrier, batched path.

:class:`Status` is the outcome of any of them; ``value`` is the name in JSON output and in sweep
tables. The historical names :data:`ClosureStatus` (:mod:`.closure`), :data:`GFOStatus`
(:mod:`.optimize`) and :data:`BarrierStatus` (:mod:`.barrier`) are aliases of it. Which
statuses each program returns:

==========================  =======  ====  =======  =======================================
status                      closure  GFO   barrier  meaning
==========================  =======  ====  =======  =======================================
FORCE_CLOSURE               x                       an internal force lies strictly inside
                                                    every cone (Definition 1)
NOT_FORCE_CLOSURE           x        x     x        the grasp is not force-closure (rank G,
                                                    e_s or the margin program says so)
OPTIMAL                              x     x        optimum found to the solver's tolerances
INACCURATE                  x        x              an answer at reduced accuracy only
INFEASIBLE                           x              force-closure, but no force meets the
                                                    limits (f_min, f_max, tau_max, w_E)
NO_STRICTLY_FEASIBLE_START                 x        no force makes every barrier psi < 0
MAX_ITERATIONS                             x        the minimiser's budget ran out
SOLVER_FAILURE              x        x     x        the solver stopped without an answer
==========================  =======  ====  =======  =======================================

The batched path (:mod:`.batch`) reports the same values; the integer codes of its compiled
interior-point method map onto this vocabulary by :data:`synergrasp.forces.batch.ipm.AS_STATUS`.
"""

from __future__ import annotations

import enum


class Status(enum.Enum):
    """Outcome of a force program; ``value`` is the name in JSON output.

    Predicates (properties of the status alone):

    - :attr:`has_solution`: the result carries the program's answer point, a force ``f`` with
      its coordinates ``y`` (never None, never NaN): the GFO optimum (OPTIMAL; INACCURATE at
      reduced accuracy), the barrier's minimiser (OPTIMAL) or last, strictly feasible iterate
      (MAX_ITERATIONS), the closure witness (FORCE_CLOSURE) or the margin program's maximiser at
      reduced accuracy (closure INACCURATE). False for every other status; a NOT_FORCE_CLOSURE
      closure decided by the margin program still reports that program's best force (outside
      some cone) as a diagnostic, so test ``result.f is not None`` there.
    - :attr:`certified`: the status is a decision the program proved at its full tolerances —
      OPTIMAL, FORCE_CLOSURE, NOT_FORCE_CLOSURE, INFEASIBLE and NO_STRICTLY_FEASIBLE_START. Not
      certified: INACCURATE (reduced accuracy), MAX_ITERATIONS (budget ran out) and
      SOLVER_FAILURE (no answer).
    """

    FORCE_CLOSURE = "force_closure"
    NOT_FORCE_CLOSURE = "not_force_closure"
    OPTIMAL = "optimal"
    INACCURATE = "inaccurate"
    INFEASIBLE = "infeasible"
    NO_STRICTLY_FEASIBLE_START = "no_strictly_feasible_start"
    MAX_ITERATIONS = "max_iterations"
    SOLVER_FAILURE = "solver_failure"

    @property
    def has_solution(self) -> bool:
        return self in _HAS_SOLUTION

    @property
    def certified(self) -> bool:
        return self in _CERTIFIED


_HAS_SOLUTION = frozenset(
    {Status.OPTIMAL, Status.INACCURATE, Status.FORCE_CLOSURE, Status.MAX_ITERATIONS}
)
_CERTIFIED = frozenset(
    {
        Status.OPTIMAL,
        Status.FORCE_CLOSURE,
        Status.NOT_FORCE_CLOSURE,
        Status.INFEASIBLE,
        Status.NO_STRICTLY_FEASIBLE_START,
    }
)

#: Aliases kept for the public API: every program returns a :class:`Status`.
ClosureStatus = Status
GFOStatus = Status
BarrierStatus = Status

__all__ = ["BarrierStatus", "ClosureStatus", "GFOStatus", "Status"]
