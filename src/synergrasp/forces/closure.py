"""Force closure of a synergy-actuated grasp (paper Definition 1), by a margin program.

A grasp is force-closure iff rank(G) = 6 and some internal force ``f = E_s y`` the synergies
control lies strictly inside every contact's friction cone. The margin program decides it::

    maximise t  over (y, t)
    s.t.  per contact, the cone of :mod:`synergrasp.forces.cones` with f_n replaced by (f_n - t):
            hard finger   ||f_t|| <= mu (f_n - t)
            soft finger   sqrt((f_t1² + f_t2²)/mu² + m_n²/mu_t²) <= f_n - t
            frictionless  f_n >= t
          f = E_s y   (the external wrench plays no part),   sum_i f_n,i = 1.

The margin ``t*`` is a fraction of the total normal force, ``t* <= 1/k``; the grasp is
force-closure iff rank G = 6, e_s >= 1 and ``t* > MARGIN_TOL``. With rank G < 6 or e_s = 0 the
answer is NOT_FORCE_CLOSURE with that reason and no solver call. If no internal force has a
nonzero total normal force (``a = sum_i E_s[normal_i] = 0``, to ``NORMALISATION_TOL``) the
normalisation is infeasible: NOT_FORCE_CLOSURE as well, without a solve.

Formulation given to Clarabel: the normalisation is *eliminated*, ``y = a / ||a||² + N w`` with
``N`` (e_s, e_s - 1) an orthonormal basis of ``null(a^T)`` (:func:`eliminate_normalisation`,
shared with the batched path), over ``x = (w, t)``. Kept as an equality row (a zero cone) with
every cone row homogeneous (``b = 0``), the program made Clarabel stop with NumericalError or
InsufficientProgress on a few in a thousand instances, fresh solver or reused, whatever the
tolerances or iterative refinement (e.g. subsets of 9-12 synergies of the six-contact power
grasp, often with a contact at the apex ``f_n = t, f_t = 0`` of its shifted cone); eliminated,
no instance of the power grasp's 32,767 subsets does.

Status rule. Clarabel ``Solved``: FORCE_CLOSURE iff ``t* > MARGIN_TOL``, else
NOT_FORCE_CLOSURE. ``AlmostSolved`` (after the retry of :mod:`synergrasp.forces.conic`): the margin
is only known to Clarabel's reduced accuracy, so when ``|t* - MARGIN_TOL| <= INACCURATE_BAND``
the status is INACCURATE (the decision is not trusted either way) — unless the witness itself
proves force closure (its own margin, computed from ``f``, exceeds MARGIN_TOL); farther from the
threshold the decision stands and ``solver_status`` says AlmostSolved. Any other status:
SOLVER_FAILURE.

:func:`solve_closure` takes a :class:`~synergrasp.forces.problem.ForceProblem` (built and
validated once) and is what the other programs call; :func:`force_closure_arrays` (``E_s``,
contact types, ``mu``, ``mu_t``, ``rank_G``) and :func:`force_closure` (a
:class:`~synergrasp.model.grasp.Grasp` and a synergy selection) build the problem and call it.
Statuses are :class:`~synergrasp.forces.status.Status` values (``ClosureStatus`` is an alias).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..linalg import complement_bases
from .cones import ContactCones
from .conic import DEFAULT_CACHE, ConicPattern, SolverCache
from .problem import ForceProblem, force_problem, structural_reason
from .status import ClosureStatus, Status

#: Least margin (fraction of the total normal force) that counts as "strictly inside".
MARGIN_TOL = 1e-7
#: Half-width of the band around MARGIN_TOL in which an AlmostSolved margin decides nothing
#: (Clarabel's reduced tolerances: 5e-5 on the gap, 1e-4 on feasibility).
INACCURATE_BAND = 1e-4
#: ``||sum_i E_s[normal_i]||`` at or below which no internal force has a nonzero total normal
#: force (``E_s`` orthonormal, so the norm is at most ``sqrt(k)``).
NORMALISATION_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ClosureResult:
    """Result of the margin program.

    Attributes
    ----------
    status : Status
        FORCE_CLOSURE, NOT_FORCE_CLOSURE, INACCURATE or SOLVER_FAILURE.
    reason : str
        Why (one sentence).
    margin : float or None
        ``t*``, a fraction of the total normal force (``<= 1/k``); None without a solve.
    y : ndarray, shape (e_s,), or None
        Witness coordinates in ``E_s``.
    f : ndarray, shape (c,), or None
        Witness internal force ``E_s y`` (contact frames), normalised to ``sum f_n = 1``
        (dimensionless: only its direction matters).
    cone_residuals : ndarray, shape (k,), or None
        :meth:`ContactCones.cone_residuals` of ``f`` (``< 0``: strictly inside).
    dual_cone : ndarray, shape (c,), or None
        Certificate data: the dual variables of the cone rows (in cone-vector coordinates
        ``u = T f``, one block per contact, each in its dual cone). With ``t* <= 0`` they are the
        weights of a wrench-free combination of cone elements that no internal force can beat.
    dual_normalisation : float or None
        Dual of ``sum f_n = 1``; equals ``t*`` at an optimum (strong duality).
    rank_G, e_s : int
    solver_status : str
        Clarabel's status name of the answer used (``"not called"`` without a solve).
    iterations : int
    solver_attempt : int
        Which attempt produced the answer (1: the reused solver, 2: the fresh retry of
        :mod:`synergrasp.forces.conic`; 0 without a solve).
    """

    status: Status
    reason: str
    margin: float | None
    y: np.ndarray | None
    f: np.ndarray | None
    cone_residuals: np.ndarray | None
    dual_cone: np.ndarray | None
    dual_normalisation: float | None
    rank_G: int
    e_s: int
    solver_status: str = "not called"
    iterations: int = 0
    solver_attempt: int = 0

    @property
    def is_force_closure(self) -> bool:
        return self.status is Status.FORCE_CLOSURE


def eliminate_normalisation(cones: ContactCones, E: np.ndarray):
    """``(y_p, N, a_norm)`` with ``y = y_p + N w`` exactly the ``y`` of ``sum f_n = 1``.

    ``E`` (..., c, e): one basis or a stack; ``a = sum_i E[normal_i]`` (..., e),
    ``y_p = a / ||a||²`` (..., e), ``N`` (..., e, e - 1) an orthonormal basis of ``null(a^T)``,
    ``a_norm = ||a||`` (...) (``y_p`` is zero where ``a`` is).
    """
    a = E[..., cones.normal, :].sum(axis=-2)
    a_norm = np.sqrt((a * a).sum(axis=-1))
    safe = np.where(a_norm > 0.0, a_norm, 1.0)
    y_p = a / (safe * safe)[..., None]
    return y_p, complement_bases(a / safe[..., None]), a_norm


def _margin_pattern(cones: ContactCones, e: int) -> ConicPattern:
    A_mask = np.zeros((cones.c, e), dtype=bool)
    A_mask[:, : e - 1] = True
    A_mask[cones.offsets[:-1], e - 1] = True
    return ConicPattern(A_mask, cones.cone_blocks(), equilibrate=False)


def margin_program(cones: ContactCones, E_s: np.ndarray):
    """Data ``(q, A, b, y_p, N)`` of the margin program in Clarabel's form, ``x = (w, t)``.

    ``y = y_p + N w`` (:func:`eliminate_normalisation`); rows ``offsets[i] ...`` hold contact
    ``i``'s cone vector ``T E_s y`` with ``t`` taken off its normal entry.
    """
    return _margin_data(cones, E_s)[:5]


def _margin_data(cones: ContactCones, E_s: np.ndarray):
    c, e = E_s.shape
    y_p, N, a_norm = eliminate_normalisation(cones, E_s)
    TE = cones.scale[:, None] * E_s[cones.perm]
    A = np.zeros((c, e))
    A[:, : e - 1] = -(TE @ N)
    A[cones.offsets[:-1], e - 1] = 1.0
    q = np.zeros(e)
    q[e - 1] = -1.0
    return q, A, TE @ y_p, y_p, N, float(a_norm)


def force_closure_arrays(
    E_s,
    types: Sequence,
    mu: float,
    mu_t: float,
    rank_G: int,
    cache: SolverCache | None = None,
) -> ClosureResult:
    """Force closure (Definition 1) from arrays.

    Parameters
    ----------
    E_s : array_like, shape (c, e_s)
        Basis of the active internal forces (N per unit coordinate), contact frames.
    types : sequence of ContactType or str, length k
        Contact types, in the order of ``f``'s components.
    mu : float
        Friction coefficient (> 0).
    mu_t : float
        Torsional friction coefficient of soft fingers (m, > 0).
    rank_G : int
        Rank of the grasp matrix.
    cache : SolverCache, optional
        Reusable Clarabel solvers (the module default if omitted).

    Returns
    -------
    ClosureResult
        A status, never an exception, for grasps that are not force-closure.
    """
    return solve_closure(ForceProblem.from_arrays(E_s, types, mu, mu_t, rank_G), cache)


def solve_closure(problem: ForceProblem, cache: SolverCache | None = None) -> ClosureResult:
    """Force closure (Definition 1) of a :class:`~synergrasp.forces.problem.ForceProblem` (its
    cones, ``E_s`` and ``rank_G``; ``f0`` and the limits play no part)."""
    cones, E_s, rank_G = problem.cones, problem.E_s, problem.rank_G
    e = problem.e
    why = problem.structural_reason()
    if why is not None:
        return ClosureResult(
            Status.NOT_FORCE_CLOSURE, why, None, None, None, None, None, None, rank_G, e
        )
    none = (None, None, None, None, None, None)  # margin .. dual_normalisation
    q, A, b, y_p, N, a_norm = _margin_data(cones, E_s)
    if a_norm <= NORMALISATION_TOL:
        return ClosureResult(Status.NOT_FORCE_CLOSURE, _NO_NORMAL, *none, rank_G, e)
    cache = DEFAULT_CACHE if cache is None else cache
    solver = cache.get(("margin", cones.pattern, e), lambda: _margin_pattern(cones, e))
    sol = solver.solve(q, A, b)
    common: dict[str, Any] = dict(
        rank_G=rank_G,
        e_s=e,
        solver_status=sol.status,
        iterations=sol.iterations,
        solver_attempt=sol.attempt,
    )
    if sol.infeasible:
        return ClosureResult(Status.NOT_FORCE_CLOSURE, _NO_NORMAL, *none, **common)
    if not sol.solved:
        return ClosureResult(
            Status.SOLVER_FAILURE,
            f"the margin program did not solve: Clarabel status {sol.status}",
            *none,
            **common,
        )
    y = y_p + N @ sol.x[: e - 1]
    t = float(sol.x[e - 1])
    f = E_s @ y
    residuals = cones.cone_residuals(f)
    witness = float(np.min(-residuals) / np.sum(f[cones.normal]))
    if sol.status != "Solved" and abs(t - MARGIN_TOL) <= INACCURATE_BAND and witness <= MARGIN_TOL:
        status = Status.INACCURATE
        reason = (
            f"Clarabel reached only reduced accuracy ({sol.status}) and the margin {t:.3g} is "
            f"within {INACCURATE_BAND:g} of {MARGIN_TOL:g}: force closure is undecided"
        )
    elif t > MARGIN_TOL:
        status = Status.FORCE_CLOSURE
        reason = f"an internal force lies inside every cone with margin {t:.3g} of sum f_n"
    else:
        status = Status.NOT_FORCE_CLOSURE
        reason = (
            f"margin {t:.3g} <= {MARGIN_TOL:g}: no controllable internal force lies strictly "
            "inside every friction cone"
        )
    if sol.status != "Solved" and status is not Status.INACCURATE:
        reason += f" (Clarabel {sol.status}: reduced accuracy)"
    z = sol.z
    # dual of the eliminated sum f_n = 1: from stationarity in y, (T E_s)^T z = z_n a
    return ClosureResult(
        status,
        reason,
        t,
        y,
        f,
        residuals,
        z.copy(),
        float(b @ z),
        **common,
    )


_NO_NORMAL = "no controllable internal force has a nonzero total normal force"


def force_closure(
    grasp,
    first: int | None = None,
    subset: Sequence[int] | None = None,
    S=None,
    cache: SolverCache | None = None,
) -> ClosureResult:
    """Force closure (Definition 1) of ``grasp`` with the first ``first`` synergies, a 1-based
    ``subset`` or a synergy matrix ``S`` (n, s) (all synergies if none is given)."""
    return solve_closure(force_problem(grasp, first, subset, S), cache)


__all__ = [
    "INACCURATE_BAND",
    "MARGIN_TOL",
    "NORMALISATION_TOL",
    "ClosureResult",
    "ClosureStatus",
    "Status",
    "eliminate_normalisation",
    "force_closure",
    "force_closure_arrays",
    "margin_program",
    "solve_closure",
    "structural_reason",
]
