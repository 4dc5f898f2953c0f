"""``plan_grasps``: search pre-shapes and poses for the best force-optimal grasps of an object.

The pipeline per candidate is :mod:`.evaluate`'s, the search :mod:`.search`'s, the persistence
:mod:`.store`'s; this module ties them together, ranks the accepted candidates, writes the best
as grasp files (:mod:`.output`) and returns a frozen :class:`PlanResult`.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from .._dask import check_workers
from ..errors import GraspFileError, InputError
from ..io.dirlock import lock_directory
from ..io.grasp_file import (
    load_grasp_file,
)
from ..model.contacts import ContactType
from ..objects import TOLERANCE, link_shapes
from .evaluate import CLOSING_STEP, Evaluation, PlanProblem
from .objspec import parse_object
from .output import grasp_file_data, write_grasp_file
from .preshape import LimitedPlanProblem
from .quality import get_quality
from .search import METHODS, run_search
from .space import SearchSpace
from .store import Tally, prepare, read_candidates
from .template import template_grasp


@dataclass(frozen=True, eq=False)
class PlannedGrasp:
    """One ranked grasp: its rank (1 = best), quality, the candidate and where it came from,
    the :class:`~.evaluate.Evaluation` (grasp, forces, contacts) and its grasp file."""

    rank: int
    quality: float
    u: np.ndarray
    restart: int
    generation: int
    index: int
    evaluation: Evaluation
    path: Path | None

    @property
    def grasp(self):
        return self.evaluation.grasp


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The outcome of :func:`plan_grasps`.

    Attributes
    ----------
    out : Path
        The output directory (manifest, candidates/, grasp files, ranking.json).
    method, quality, unit : str
    sense : int
        +1 if a larger quality is better, -1 if smaller.
    k : int
    budget, evaluated, replayed : int
        Evaluations asked for, run now, and read back from an earlier run (``resume``).
    accepted : int
        Candidates scored (force-closure, no penetration).
    reasons : dict
        Candidates per status (``"ok"`` and each rejecting stage).
    best : tuple of PlannedGrasp
        The best ``n_best`` accepted candidates, best first.
    seconds : float
        Wall time of the search (s): asks, evaluations, tells and the candidates' files.
    problem : PlanProblem
        What was searched (object, space, quality).
    setup_seconds, rank_seconds : float
        Wall time before the search (s: the grasp file and object read, the output directory,
        the optimisers with cma's import, the store with pyarrow's) and after it (the ranking
        and the grasp files written).
    """

    out: Path
    method: str
    quality: str
    unit: str
    sense: int
    k: int
    budget: int
    evaluated: int
    replayed: int
    accepted: int
    reasons: dict
    best: tuple
    seconds: float
    problem: PlanProblem
    setup_seconds: float = float("nan")
    rank_seconds: float = float("nan")

    @property
    def best_quality(self) -> float:
        """The best quality found (NaN if no candidate was accepted)."""
        return self.best[0].quality if self.best else float("nan")

    def candidates(self):
        """Every evaluated candidate as a pandas DataFrame (:func:`.store.read_candidates`)."""
        return read_candidates(self.out)


def default_restarts(budget: int) -> int:
    """One restart per 100 evaluations, 1 to 8."""
    return max(1, min(8, budget // 100))


def make_problem(
    grasp_path,
    obj,
    k: int,
    quality: str,
    space: dict | None = None,
    close_synergy: int | None = None,
    tolerance: float | None = None,
    step: float = CLOSING_STEP,
    shapes=None,
):
    """The :class:`~.preshape.LimitedPlanProblem` of a grasp file, an object spec (None: the
    file's ``[object]`` shape) and the search options, the template :class:`GraspFile` and the
    manifest entries; ``close_synergy``, ``tolerance`` default to ``[contact_search]``'s."""
    path = Path(grasp_path)
    gf = load_grasp_file(path)
    template, file_obj = template_grasp(gf, path.parent, path.name)
    if obj is None:
        if file_obj is None:
            raise InputError(
                f"--object: expected an object spec (e.g. sphere:r=0.035) or an [object] shape "
                f"in {path.name}, got neither"
            )
        obj = file_obj
    else:
        obj = parse_object(obj, template.p_PE)
    cs = gf.contact_search
    n_syn, direction = template.S_full.shape[1], None
    if cs is not None and cs.synergy is not None and not 1 <= cs.synergy <= n_syn:
        raise GraspFileError(
            f"{path.name}: contact_search.synergy: expected 1..{n_syn}, got {cs.synergy}"
        )
    if close_synergy is None and cs is not None and cs.direction is not None:
        if len(cs.direction) != template.hand.n:
            raise GraspFileError(
                f"{path.name}: contact_search.direction: expected {template.hand.n} numbers (one "
                f"per coordinate), got {len(cs.direction)}"
            )
        direction = tuple(float(v) for v in cs.direction)
    if close_synergy is None:
        close_synergy = cs.synergy if cs is not None and cs.synergy is not None else 1
    if tolerance is None:
        tolerance = cs.tolerance if cs is not None else TOLERANCE
    if shapes is None:
        shapes = link_shapes(template.hand, gf.hand.link_radius, bool(cs and cs.palm_contacts))
    contact_type = ContactType.parse(gf.forces.contact_type)
    gravity = tuple(float(v) for v in gf.object.gravity)
    problem = LimitedPlanProblem(
        template,
        obj,
        SearchSpace(k, **(space or {})),
        get_quality(quality),
        contact_type,
        close_synergy,
        tolerance,
        step,
        shapes,
        gravity,
        direction,
    )
    described = {
        "grasp": path.read_text("utf-8"),
        "object": {
            "kind": obj.geom.kind.value,
            "size": obj.geom.size.tolist(),
            "X_PO": obj.X_PO.tolist(),
            "mass": obj.mass,
        },
        "space": {
            "k": problem.space.k,
            "names": list(problem.space.names),
            "sigma_range": problem.space.sigma_range,
            "position_range": problem.space.position_range,
            "rotation": problem.space.rotation,
            "roll_axis": list(problem.space.roll_axis),
            "rotation_range": problem.space.rotation_range,
        },
        "quality": problem.quality.name,
        "close_synergy": int(problem.close_synergy),
        "close_direction": None if direction is None else list(direction),
        "tolerance": float(problem.tolerance),
        "step": float(step),
    }
    return problem, gf, described


def plan_grasps(
    grasp,
    object,
    synergies: int,
    quality: str = "barrier",
    budget: int = 200,
    seed: int = 0,
    out=None,
    method: str = "cma",
    restarts: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    n_best: int = 5,
    progress: bool = False,
    space: dict | None = None,
    close_synergy: int | None = None,
    tolerance: float | None = None,
    shapes=None,
    client=None,
) -> PlanResult:
    """Search ``synergies`` = k pre-shape activations and the object's pose for the best grasps.

    Parameters
    ----------
    grasp : path
        A grasp file: its hand, synergies, posture (the pre-shape base ``x_base``), stiffness
        and forces are used; its ``[[contacts]]`` / ``[contact_search]`` are not run (each
        candidate's contacts come from its closing; ``[contact_search]`` gives the closing
        synergy and tolerance); its ``[object]`` is the object's nominal pose.
    object : str, GraspObject or None
        ``"sphere:r=0.035"``, a TOML file with ``[object]`` (:mod:`.objspec`), an object, or
        None for the grasp file's ``[object]`` shape.
    synergies : int
        k: synergies in the pre-shape and in the force model.
    quality : {"barrier", "epsilon", "f2", "margin"}
        See :mod:`.quality`.
    budget : int
        Candidate evaluations in all.
    seed : int
    out : path, optional
        Output directory (a temporary one if omitted), locked for the run
        (:mod:`synergrasp.io.dirlock`: another run in it raises :class:`InputError`).
    method : {"cma", "random"}
    restarts : int, optional
        Default :func:`default_restarts`.
    workers, scheduler : optional
        Run the restarts on a local Dask cluster of ``workers`` processes or at ``scheduler``.
    resume : bool
        Continue a run in ``out`` (:mod:`.store`).
    n_best : int
        Grasps to rank and write.
    space : dict, optional
        :class:`~.space.SearchSpace` options (``sigma_range``, ``position_range``, ``rotation``,
        ``roll_axis``, ``rotation_range``).
    close_synergy, tolerance : optional
        The closing synergy (1-based) and contact band (m); default the file's
        ``[contact_search]``, else 1 and 0.5 mm.
    shapes : link-shape source, optional
        Default :func:`synergrasp.objects.link_shapes` (a model-file hand's own shapes, or
        capsules of ``[hand] link_radius`` around DH limbs).

    Returns
    -------
    PlanResult
    """
    t_call = time.perf_counter()
    for name, v, lo in (("budget", budget, 1), ("n_best", n_best, 0), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise InputError(f"{name}: expected a whole number >= {lo}, got {v!r}")
    if method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    restarts = default_restarts(budget) if restarts is None else restarts
    if isinstance(restarts, bool) or not isinstance(restarts, int) or not 1 <= restarts <= budget:
        raise InputError(f"restarts: expected a whole number 1..budget, got {restarts!r}")
    check_workers(workers)
    problem, gf, described = make_problem(
        grasp, object, synergies, quality, space, close_synergy, tolerance, shapes=shapes
    )
    out = Path(tempfile.mkdtemp(prefix="synergrasp-plan-")) if out is None else Path(out)
    manifest = {
        **described,
        "method": method,
        "budget": int(budget),
        "restarts": int(restarts),
        "seed": int(seed),
    }
    with lock_directory(out, "plan"):  # one run per directory (io.dirlock)
        out = prepare(out, manifest, resume)
        rep = run_search(
            problem,
            out,
            method,
            int(budget),
            int(restarts),
            int(seed),
            workers,
            scheduler,
            progress,
            client,
        )
        t_rank = time.perf_counter()
        accepted = cast(Tally, rep.tally).accepted()
        best = _rank_and_write(problem, gf, Path(grasp).parent, accepted, out, n_best)
    tally = cast(Tally, rep.tally)
    q = problem.quality
    return PlanResult(
        out,
        method,
        q.name,
        q.unit,
        q.sense,
        problem.k,
        int(budget),
        rep.evaluated,
        rep.replayed,
        len(accepted),
        tally.reasons(),
        best,
        rep.seconds,
        problem,
        t_rank - t_call - rep.seconds,
        time.perf_counter() - t_rank,
    )


def _rank_and_write(problem, gf, base_dir, accepted: list[dict], out: Path, n_best: int) -> tuple:
    """Re-evaluate and write the best ``n_best`` distinct candidates of ``accepted`` (the
    accepted candidates' :data:`~.store.RANK_COLUMNS`, best first: :meth:`.store.Tally.accepted`)."""
    best, seen, ranking = [], set(), []
    for row in accepted:
        if len(best) >= n_best:
            break
        u = np.asarray(row["u"], float)
        key = u.tobytes()
        if key in seen:
            continue
        seen.add(key)
        ev = problem.evaluate(u)  # deterministic: the same grasp as during the search
        rank = len(best) + 1
        path = out / f"grasp-{rank:02d}.toml"
        dec = problem.space.decode(u)
        note = (
            f"Rank {rank} of synergrasp plan: {problem.quality.name} = {ev.quality!r} "
            f"{problem.quality.unit} with k = {problem.k} synergies."
        )
        header = (
            f"{note}\npre-shape sigma = {dec.sigma.tolist()} rad; contacts from geometry "
            "(closing), written explicitly"
        )
        placed = problem.placed_object(dec.dp, dec.omega)
        data = grasp_file_data(
            gf,
            ev.grasp,
            placed,
            problem.gravity,
            problem.template.w_E,
            base_dir,
            out,
            f"{gf.name}-plan-{rank}",
            note,
        )
        write_grasp_file(path, data, header)
        best.append(
            PlannedGrasp(
                rank,
                float(ev.quality),
                u,
                int(row["restart"]),
                int(row["generation"]),
                int(row["index"]),
                ev,
                path,
            )
        )
        ranking.append(
            {
                "rank": rank,
                "file": path.name,
                "quality": float(ev.quality),
                "stored_quality": float(row["quality"]),
                "u": u.tolist(),
                "X_PO": ev.X_PO.tolist(),
                "restart": int(row["restart"]),
                "generation": int(row["generation"]),
                "index": int(row["index"]),
                "contacts": row["contacts"],
            }
        )
    from ..io.atomic import atomic_write_bytes

    text = json.dumps(
        {
            "quality": problem.quality.name,
            "unit": problem.quality.unit,
            "sense": problem.quality.sense,
            "k": problem.k,
            "grasps": ranking,
        },
        indent=1,
    )
    atomic_write_bytes(out / "ranking.json", lambda tmp: tmp.write_text(text, "utf-8"))
    return tuple(best)
