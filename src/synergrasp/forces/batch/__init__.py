"""The batched path: many problems that share one grasp structure, solved together.

- :mod:`.bases`: ``E_s`` for every synergy subset by stacked SVDs (:func:`subset_bases`);
- :mod:`.programs`: the margin and GFO cone programs as stacked arrays;
- :mod:`.ipm`: a compiled (C, built at install) primal-dual interior-point method for batches
  of small cone programs (:func:`solve_cone_batch`);
- :mod:`.instances`: a batch's instances (a list of problems, or subsets of one grasp read as
  arrays, or blocks of those), grouped by the layout of their cone programs;
- :mod:`.single`: one force optimisation on the compiled method, certified, Clarabel behind
  (``solve_gfo(..., method="fast")``);
- :mod:`.solve`: certified force closure and force optimisation for a batch, with the
  single-problem Clarabel path (:mod:`synergrasp.forces.closure`, :mod:`synergrasp.forces.optimize`) for
  every instance the certificates do not decide (:func:`batched_force_closure`,
  :func:`batched_gfo`).
"""

from .bases import SharedModel, shared_model, subset_bases
from .ipm import solve_cone_batch
from .solve import (
    BatchClosure,
    BatchGFO,
    batched_force_closure,
    batched_gfo,
    solve_closure_batch,
    solve_gfo_batch,
)

__all__ = [
    "BatchClosure",
    "BatchGFO",
    "SharedModel",
    "batched_force_closure",
    "batched_gfo",
    "shared_model",
    "solve_closure_batch",
    "solve_cone_batch",
    "solve_gfo_batch",
    "subset_bases",
]
