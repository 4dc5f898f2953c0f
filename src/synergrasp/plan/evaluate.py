"""One candidate through the pipeline: pre-shape and pose -> closed hand -> grasp -> quality.

:meth:`PlanProblem.evaluate` decodes a candidate ``u`` (:mod:`.space`), places the object,
closes the hand from the pre-shape along the closing synergy until its links touch
(:func:`synergrasp.objects.close_hand`), builds the :class:`~synergrasp.model.grasp.Grasp` of
the contacts found (the template grasp's stiffness, friction, force limits and w_E, plus the
object's weight), tests force closure with the first k synergies and scores it (:mod:`.quality`).

A candidate is *rejected*, its reason kept, at the first stage that fails, in this order (the
``stage`` number grades the optimiser's penalty, so that CMA-ES is pulled towards feasibility):

====== ============ ===================================================================
stage  status       reason
====== ============ ===================================================================
5      closing      the closing failed (a pre-shape that cannot be opened free of the object)
4      no_contact   no finger link touches the object
3      penetration  a link (palm included) is inside the object beyond the tolerance
2      not_closure  not force-closure with k synergies (the closure test's reason)
1      no_quality   force-closure, but the quality could not be computed (its reason)
0      ok           scored
====== ============ ===================================================================

The loss of an accepted candidate is the quality's :meth:`~.quality.Quality.loss`; a rejected
one gets ``REJECT + stage + grade`` with ``grade`` in [0, 1) (penetration depth over 10 mm;
minus the closure margin times k), larger than any accepted loss.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import cast

import numpy as np

from ..errors import InputError
from ..forces.closure import solve_closure
from ..forces.conic import SolverCache
from ..forces.problem import force_problem
from ..model.contacts import ContactType
from ..model.grasp import Grasp
from ..objects import TOLERANCE, GraspObject, link_shapes
from ..objects.closing_batched import close_many
from ..objects.links import LinkShape
from ..objects.shapes import G0
from .analysis import generation_closures, generation_problems
from .barrier_batch import generation_barriers
from .quality import Quality, _barrier, get_quality
from .space import SearchSpace, rotation_matrix

#: The planner's closing step (rad), see :class:`PlanProblem`.
CLOSING_STEP = float(np.deg2rad(2.0))
#: Offset (dimensionless) of a rejected candidate's loss above every accepted loss.
REJECT = 1000.0
STAGES = {
    "ok": 0,
    "no_quality": 1,
    "not_closure": 2,
    "penetration": 3,
    "no_contact": 4,
    "closing": 5,
}


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One evaluated candidate.

    Attributes
    ----------
    u : ndarray (d,)
        The candidate in [-1, 1]^d.
    status : str
        ``"ok"`` or the rejecting stage (module docstring); ``reason`` says why.
    quality : float
        The quality's value (its unit), NaN when rejected.
    loss : float
        What the optimiser minimises.
    posture : ndarray (n,) or None
        The closed posture (rad).
    X_PO : ndarray (4, 4)
        The object's pose in P (m).
    contacts : tuple of Contact
    grasp : Grasp or None
        The grasp model (None before a grasp could be built).
    f : ndarray (c,) or None
        The quality's forces (N, contact frames), where it has them.
    margin : float
        The closure margin t* (NaN without a closure test).
    rank_G, e_s : int
        (-1 without a closure test.)
    touched : tuple of str
        Links that stopped the closing, in order.
    max_penetration : float
        Deepest link penetration (m).
    seconds : float
        Wall time of the evaluation (s).
    """

    u: np.ndarray
    status: str
    reason: str
    quality: float
    loss: float
    posture: np.ndarray | None
    X_PO: np.ndarray
    contacts: tuple = ()
    grasp: Grasp | None = None
    f: np.ndarray | None = None
    margin: float = float("nan")
    rank_G: int = -1
    e_s: int = -1
    touched: tuple = ()
    max_penetration: float = 0.0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@dataclass(frozen=True, eq=False)
class PlanProblem:
    """Everything one evaluation needs (picklable: it travels to Dask workers).

    Attributes
    ----------
    template : Grasp
        Gives the hand, the full synergy matrix, the base posture ``x_base`` (its ``posture``),
        stiffness, friction, force limits and the external wrench (the object's weight is added);
        its contacts are never used (each candidate gets those its closing finds).
    obj : GraspObject
        The object at its nominal pose in P.
    space : SearchSpace
    quality : Quality
    contact_type : ContactType
    close_synergy : int
        The synergy (1-based) the hand closes along.
    tolerance : float
        Contact band (m).
    step : float
        The closing's largest turn per step (rad); default 2 deg, four times
        :data:`synergrasp.objects.closing.STEP`: the bisection still puts each link in the
        contact band, and a fingertip moves about 3 mm per step, less than any object's size.
    shapes : link-shape source, optional
        ``shapes(x) -> LinkShape...`` (default :func:`synergrasp.objects.link_shapes` of the
        hand: its own shapes, or capsules around a DH hand's limbs).
    gravity : (3,)
        Gravity in P (m/s^2) for the object's weight.
    direction : (n,), optional
        A closing direction in the coordinates instead of the synergy ``close_synergy``.
    """

    template: Grasp
    obj: GraspObject
    space: SearchSpace
    quality: Quality
    contact_type: ContactType = ContactType.HARD_FINGER
    close_synergy: int = 1
    tolerance: float = TOLERANCE
    step: float = CLOSING_STEP
    shapes: Callable[[np.ndarray], Sequence[LinkShape]] | None = None
    gravity: tuple = (0.0, 0.0, -G0)
    direction: tuple | None = None
    _cache: SolverCache = field(default_factory=SolverCache, repr=False)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("quality", get_quality(self.quality))
        set_("space", self.space.for_object(self.obj))
        set_("contact_type", ContactType.parse(self.contact_type))
        n_syn = self.template.S_full.shape[1]
        if self.space.k > n_syn or self.space.k < 1:
            raise InputError(f"synergies: expected k in 1..{n_syn}, got {self.space.k}")
        if not 1 <= int(self.close_synergy) <= n_syn:
            raise InputError(f"close_synergy: expected 1..{n_syn}, got {self.close_synergy}")
        if self.shapes is None:
            set_("shapes", link_shapes(self.template.hand))
        if self.quality.check is not None:
            self.quality.check(self.template)

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_cache"] = None  # solvers are rebuilt where the problem lands
        return state

    def __setstate__(self, state):
        state["_cache"] = SolverCache()
        self.__dict__.update(state)

    @property
    def k(self) -> int:
        return self.space.k

    def pre_shape(self, sigma) -> np.ndarray:
        """``x0 = x_base + S[:, :k] sigma`` (n,) (rad)."""
        return self.template.posture + self.template.S_full[:, : self.k] @ sigma

    def placed_object(self, dp, omega) -> GraspObject:
        """The object moved by ``dp`` (3,) (m) and turned by ``omega`` (3,) (rad) about its centre."""
        X = self.obj.X_PO.copy()
        R = rotation_matrix(omega)
        c = self.obj.centre
        X[:3, :3] = R @ X[:3, :3]
        X[:3, 3] = R @ (X[:3, 3] - c) + c + dp
        p_PE = None if self.obj.p_PE is None else self.obj.p_PE + dp
        # the object was checked once (its pose, size and mass); a rigid move keeps it valid,
        # so the moved copy skips the checks (a rotation test per candidate)
        geom = copy.copy(self.obj.geom)
        object.__setattr__(geom, "X_FG", X)
        moved = copy.copy(self.obj)
        moved.__dict__.pop("p_PCoM", None)  # the cached centre of mass moves with it
        object.__setattr__(moved, "geom", geom)
        object.__setattr__(moved, "p_PE", p_PE)
        return moved

    def evaluate(self, u) -> Evaluation:
        """The candidate ``u`` (d,) through the pipeline (module docstring)."""
        return evaluate_batch(self, np.asarray(u, float)[None])[0]

    def closing_direction(self) -> np.ndarray:
        """The closing direction (n,) in the coordinates: ``direction``, else the synergy
        ``close_synergy`` of the template's synergy matrix."""
        S = self.template.S_full
        return S[:, self.close_synergy - 1] if self.direction is None else np.array(self.direction)

    def analyse(self, u, obj: GraspObject, closing, seconds: float) -> Evaluation:
        """The rest of the pipeline for a candidate ``u`` whose object is ``obj`` and whose
        closing gave ``closing`` (a ClosureResult, or the InputError of a failed closing);
        ``seconds`` is the wall time already spent on it (its share of the closing). The
        per-candidate path: its own model (``force_problem``) and Clarabel closure test."""
        t0 = time.perf_counter() - seconds
        pending = self.screen(u, obj, closing, t0)
        if isinstance(pending, Evaluation):
            return pending
        fp = force_problem(pending.grasp, first=self.k)  # the model (E_s, rank_G, f0) built once
        return self.score(pending, fp, solve_closure(fp, self._cache))  # = force_closure(g, k)

    def screen(self, u, obj: GraspObject, closing, t0: float):
        """The stages before the model: a rejected :class:`Evaluation` (closing, no contact,
        penetration), else the :class:`Pending` candidate with its grasp; ``t0`` the
        candidate's start time (``time.perf_counter``)."""
        base = {"u": u, "X_PO": obj.X_PO}
        if isinstance(closing, InputError):
            return _reject(t0, base, "closing", str(closing), posture=None)
        gc = closing.contacts
        info = {
            "posture": closing.posture,
            "contacts": gc.contacts,
            "touched": closing.touched,
            "max_penetration": gc.max_penetration,
        }
        if not gc.contacts:
            return _reject(t0, base, "no_contact", "no finger link touches the object", **info)
        if gc.penetrating:
            reason = f"links inside the object beyond {self.tolerance * 1e3:.3g} mm: "
            reason += gc.describe_penetration()
            grade = gc.max_penetration / 0.01
            return _reject(t0, base, "penetration", reason, grade, **info)
        t = self.template
        grasp = candidate_grasp(
            t,
            posture=closing.posture,
            p_PE=obj.centre,
            contacts=gc.contacts,
            C_s=None,
            w_E=t.w_E + obj.w_E(self.gravity),
            name="planned",
        )
        return Pending(t0, base, info, grasp)

    def score(self, pending: Pending, fp, closure, scored=None) -> Evaluation:
        """The closure verdict and the quality of a :class:`Pending` candidate whose force
        problem (the first k synergies) is ``fp`` and closure result ``closure``; ``scored``:
        its quality's :class:`~.quality.Score` computed already (a generation's, batched)."""
        t0, base, info, grasp = pending.t0, pending.base, dict(pending.info), pending.grasp
        info.update(
            grasp=grasp,
            rank_G=closure.rank_G,
            e_s=closure.e_s,
            margin=float("nan") if closure.margin is None else float(closure.margin),
        )
        if not closure.is_force_closure:
            n = len(info["contacts"])
            grade = 0.5 if closure.margin is None else -closure.margin * n
            return _reject(t0, base, "not_closure", closure.reason, grade, **info)
        score = scored
        if score is None:
            extra = {"problem": fp} if self.quality.takes_problem else {}
            score = self.quality.score(grasp, self.k, closure, self._cache, **extra)
        if score.value is None:
            return _reject(t0, base, "no_quality", score.reason, **info)
        return Evaluation(
            status="ok",
            reason="",
            quality=score.value,
            loss=self.quality.loss(score.value),
            f=score.f,
            seconds=time.perf_counter() - t0,
            **base,
            **info,
        )


@dataclass(frozen=True, eq=False)
class Pending:
    """A closed candidate that passed the geometric stages: its start time ``t0`` (s,
    ``time.perf_counter``), ``base`` and ``info`` (fields of its :class:`Evaluation`) and its
    ``grasp``."""

    t0: float
    base: dict
    info: dict
    grasp: Grasp


def _reject(t0: float, base: dict, status: str, reason: str, grade: float = 0.0, **kw):
    """A rejected :class:`Evaluation`: loss ``REJECT + stage + grade`` (grade clipped to
    [0, 0.999])."""
    loss = REJECT + STAGES[status] + min(max(grade, 0.0), 0.999)
    return Evaluation(
        status=status,
        reason=reason,
        quality=float("nan"),
        loss=loss,
        seconds=time.perf_counter() - t0,
        **base,
        **kw,
    )


def candidate_grasp(template: Grasp, **changes) -> Grasp:
    """``dataclasses.replace(template, **changes)`` without :class:`Grasp`'s construction checks.

    The template was checked when the problem was made; a candidate changes only its posture
    (the closing's, within the coordinates' limits), object centre, weight and contacts, and
    those contacts lie on the object's surface within the contact tolerance of their link's
    shape at that posture by construction, so the checks a grasp file's hand-placed contacts
    need (each one within 25 mm of its limb: a forward kinematics per contact) cannot fail. Every field is the template's or the given value, as
    ``replace`` gives them; no derived quantity is copied (they are computed on demand)."""
    g = object.__new__(Grasp)
    for f in fields(Grasp):
        object.__setattr__(g, f.name, changes.get(f.name, getattr(template, f.name)))
    return g


def evaluate_batch(problem: PlanProblem, U) -> list[Evaluation]:
    """:meth:`PlanProblem.evaluate` of each row of ``U`` (m, d) (a generation; a Dask task's
    work): the m closings run side by side (:func:`~synergrasp.objects.closing_batched.close_many`,
    one batch of postures per round for all of them), then each closed grasp is analysed."""
    t0 = time.perf_counter()
    U = np.atleast_2d(np.asarray(U, float))
    objs, closings = close_generation(problem, U)
    share = (time.perf_counter() - t0) / len(U)
    t_start = time.perf_counter() - share
    out = [
        problem.screen(u, obj, cl, t_start) for u, obj, cl in zip(U, objs, closings, strict=True)
    ]
    todo = [i for i, ev in enumerate(out) if isinstance(ev, Pending)]
    if todo:
        t1 = time.perf_counter()
        pend = [cast(Pending, out[i]) for i in todo]
        fps = generation_problems([p.grasp for p in pend], problem.k)
        closures = generation_closures(fps, problem._cache)
        scores: list = [None] * len(fps)
        if problem.quality.score is _barrier:  # the barrier's Newton stacked over the grasps
            fc = [j for j, cl in enumerate(closures) if cl.is_force_closure]
            found = generation_barriers([fps[j] for j in fc], problem._cache)
            for j, sc in zip(fc, found, strict=True):
                scores[j] = sc
        each = share + (time.perf_counter() - t1) / len(todo)  # closing + batch, per candidate
        for i, p, fp, cl, sc in zip(todo, pend, fps, closures, scores, strict=True):
            out[i] = problem.score(replace(p, t0=time.perf_counter() - each), fp, cl, sc)
    return cast(list[Evaluation], out)


def evaluate_generations(problem: PlanProblem, Us: Sequence) -> list[list[Evaluation]]:
    """:func:`evaluate_batch` of several generations ``Us`` (each (m_i, d): independent
    restarts' generations, or any candidates whose evaluation does not wait for another's)
    as one batch: their closings side by side in one :func:`close_generation` (the lockstep
    closing's rounds shared), their models and closures stacked together. Each candidate's
    evaluation depends on it alone (the closing, model, closure and quality of one candidate
    read no other's), so the result of each generation is :func:`evaluate_batch`'s of it
    alone: the same statuses and reasons, qualities and losses to round-off (the stacked
    model builds sum in another order; ``tests/test_plan_batch.py``, 1e-9), and ``seconds``
    the batch's time shared out."""
    Us = [np.atleast_2d(np.asarray(U, float)) for U in Us]
    if not Us:
        return []
    evs = evaluate_batch(problem, np.concatenate(Us))
    ends = np.cumsum([len(U) for U in Us]).tolist()
    return [evs[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True)]


def close_generation(problem: PlanProblem, U) -> tuple[list[GraspObject], list]:
    """The placed objects and the closings (:func:`~synergrasp.objects.closing_batched.close_many`:
    a ClosingResult or the InputError of a failed closing) of the candidates ``U`` (m, d)."""
    objs, X0 = [], []
    for u in U:
        dec = problem.space.decode(u)
        objs.append(problem.placed_object(dec.dp, dec.omega))
        X0.append(problem.pre_shape(dec.sigma))
    closings = close_many(
        problem.template.hand,
        problem.shapes,
        objs,
        np.array(X0),
        problem.closing_direction(),
        problem.tolerance,
        problem.contact_type,
        step=problem.step,
    )
    return objs, closings
