"""The planner's grasp qualities: a registry of name -> how to score a force-closure grasp.

Each :class:`Quality` gives a value and its sense (+1: larger is better, -1: smaller is better),
computed with the grasp's optimal forces where the quality has them:

- ``barrier``: ``1/V(y*)`` (N²), the paper's force-closure quality index (35), by
  :func:`~synergrasp.forces.barrier.barrier_quality` (needs a finite ``f_max``, (38)); larger
  is better; the forces are ``f0 + E_s y*``.
- ``f2``: ``||f*||_2`` (N) of the optimal grasping forces (34), by
  :func:`~synergrasp.forces.optimize.optimize_forces` with cost ``f2``; smaller is better.
- ``margin``: the force-closure margin ``t*`` (a fraction of the total normal force, at most
  ``1/k``) of :func:`~synergrasp.forces.closure.force_closure`; larger is better.
- ``epsilon``: the Ferrari-Canny L1 epsilon of :mod:`synergrasp.metrics` (linearised cones,
  wrenches scaled by the largest contact distance L); larger is better; no optimal forces.

Every candidate is tested for force closure first (Definition 1); only force-closure grasps are
scored. :func:`register_quality` adds a quality (a metric package plugs in this way).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..errors import InputError
from ..forces.barrier import solve_barrier
from ..forces.optimize import solve_gfo
from ..forces.problem import force_problem
from ..metrics.epsilon import M_DEFAULT, ferrari_canny_linearised
from ..metrics.indices import characteristic_length


@dataclass(frozen=True)
class Score:
    """A quality's verdict on one force-closure grasp: ``value`` (None if it could not be
    computed, with ``reason``) and the forces it was computed with, ``f`` (c,) (N, contact
    frames) or None."""

    value: float | None
    reason: str = ""
    f: np.ndarray | None = None


@dataclass(frozen=True)
class Quality:
    """A named quality: ``score(grasp, k, closure, cache) -> Score``; ``sense`` +1 / -1
    (larger / smaller is better); ``unit``; ``check(grasp)`` raises InputError before a search
    whose every candidate would fail (e.g. the barrier without ``f_max``). ``takes_problem``:
    ``score`` also takes ``problem=``, the :class:`~synergrasp.forces.problem.ForceProblem`
    the closure test was solved on (the grasp's model with the first k synergies), so that the
    model is not built twice."""

    name: str
    sense: int
    unit: str
    score: Callable
    check: Callable | None = None
    takes_problem: bool = False

    def loss(self, value: float) -> float:
        """The optimiser's loss of a value: ``-sense * log(value)`` (scale-free), for value > 0."""
        if value > 0:
            return -self.sense * math.log(value)
        return -self.sense * value  # a non-positive value (never for force-closure grasps)


def _barrier(grasp, k, closure, cache, problem=None) -> Score:
    """``barrier_quality(grasp, first=k)``, on ``problem`` when given (the same problem)."""
    problem = force_problem(grasp, first=k) if problem is None else problem
    res = solve_barrier(problem, cache=cache)
    if res.quality is None:
        return Score(None, f"barrier: {res.status.value}: {res.reason}")
    return Score(float(res.quality), "", res.f)


def _barrier_check(grasp) -> None:
    if not math.isfinite(grasp.f_max):
        raise InputError(
            "quality barrier: expected a finite forces.f_max in the grasp file (the barrier V "
            "has no minimum without (38)); set f_max (the paper uses 30 N) or choose --quality f2"
        )


def _f2(grasp, k, closure, cache, problem=None) -> Score:
    """``optimize_forces(grasp, "f2", first=k)``'s optimum and forces, on ``problem`` when
    given (the same problem)."""
    problem = force_problem(grasp, first=k) if problem is None else problem
    res = solve_gfo(problem, "f2", cache)
    if not res.status.has_solution:
        return Score(None, f"f2: {res.status.value}: {res.reason}")
    return Score(float(cast(float, res.value)), "", res.f)  # a value with a solution


def _margin(grasp, k, closure, cache) -> Score:
    return Score(float(closure.margin), "", None)


def _epsilon(grasp, k, closure, cache) -> Score:
    """The Ferrari-Canny L1 epsilon of the grasp's contacts (GraspIt!'s quality): cones
    linearised by :data:`~synergrasp.metrics.epsilon.M_DEFAULT` edges, wrenches scaled by the
    characteristic length L (the largest contact distance from the object centre); a
    dimensionless fraction of the total normal force. It depends on the contacts, not on the
    synergies: the synergies decide which candidates are force-closure (tested before)."""
    contacts = grasp.resolved_contacts
    L = characteristic_length(np.array([c.p_PC for c in contacts]), grasp.p_PE)
    eps = ferrari_canny_linearised(
        grasp.G, [c.type for c in contacts], grasp.mu, grasp.mu_t, L, M_DEFAULT, "l1"
    )
    if not eps.force_closure:
        return Score(None, f"epsilon: {eps.reason}")
    return Score(float(eps.value), "", None)


QUALITIES: dict[str, Quality] = {
    "barrier": Quality("barrier", +1, "N^2", _barrier, _barrier_check, True),
    "f2": Quality("f2", -1, "N", _f2, None, True),
    "margin": Quality("margin", +1, "1", _margin),
    "epsilon": Quality("epsilon", +1, "1", _epsilon),
}


def register_quality(quality: Quality) -> None:
    """Add (or replace) a quality in the registry, e.g. ``epsilon`` from a metrics package."""
    if not isinstance(quality, Quality):
        raise InputError(f"quality: expected a Quality, got {type(quality).__name__}")
    QUALITIES[quality.name] = quality


def get_quality(name) -> Quality:
    """The registered quality ``name`` (an InputError listing the names otherwise)."""
    if isinstance(name, Quality):
        return name
    try:
        return QUALITIES[str(name)]
    except KeyError:
        raise InputError(
            f"--quality: expected one of {', '.join(QUALITIES)}, got {name!r}"
        ) from None
