"""Grasp planning in synergy space: search pre-shapes and poses for the best force-optimal grasp.

Layer 4, beside :mod:`synergrasp.view` and :mod:`synergrasp.sweep` (imports io, objects, forces,
model). :func:`plan_grasps` searches the first k synergy activations of the pre-shape and the
object's pose relative to the hand (:mod:`.space`), closes the hand on the object
(:func:`synergrasp.objects.close_hand`), builds the grasp and scores it with its optimal forces
(:mod:`.quality`); rejected candidates keep their reason (:mod:`.evaluate`). CMA-ES or random
search (:mod:`.search`), every candidate persisted in Parquet (:mod:`.store`), the best written
as grasp files (:mod:`.output`). Needs the ``plan`` extra (cma, pandas, pyarrow, tomli-w; dask
for ``workers``/``scheduler``) and the ``objects`` extra at call time only; imports no plotting.
"""

from .evaluate import Evaluation, PlanProblem, evaluate_batch, evaluate_generations
from .objspec import parse_object
from .output import reevaluate_file, requality
from .planner import PlannedGrasp, PlanResult, plan_grasps
from .preshape import LimitedPlanProblem
from .quality import QUALITIES, Quality, Score, get_quality, register_quality
from .search import METHODS, popsize, split_budget
from .space import SearchSpace
from .store import read_candidates

__all__ = [
    "METHODS",
    "QUALITIES",
    "Evaluation",
    "LimitedPlanProblem",
    "PlanProblem",
    "PlanResult",
    "PlannedGrasp",
    "Quality",
    "Score",
    "SearchSpace",
    "evaluate_batch",
    "evaluate_generations",
    "get_quality",
    "parse_object",
    "plan_grasps",
    "popsize",
    "read_candidates",
    "reevaluate_file",
    "register_quality",
    "requality",
    "split_budget",
]
