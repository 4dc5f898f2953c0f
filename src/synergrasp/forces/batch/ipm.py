"""A compiled primal-dual interior-point method for batches of small cone programs.

Every instance of a batch is a cone program in the standard form of Clarabel and ECOS::

    minimise  c^T x   subject to   G x + s = h,   s ∈ K,

with ``x`` (nx,), ``G`` (m, nx), ``h`` (m,) and ``K`` the product of a nonnegative orthant of
dimension ``l`` (the first ``l`` rows) and second-order cones of dimensions ``q[0], q[1], ...``
(the following rows, in order; a cone ``(u_0, u_1)`` holds ``u_0 >= ||u_1||``). The instances of
one call share ``c``, ``l`` and ``q``; ``G`` and ``h`` differ.

The method is the infeasible-start path-following method of CVXOPT's ``coneqp`` (Vandenberghe,
"The CVXOPT linear and quadratic cone program solvers", 2010): Nesterov-Todd scaling ``W``
(``W z = W^-1 s = lam``; ``W = diag(d)`` on the orthant, ``W = eta (2 v v^T - J)`` with
``v^T J v = 1`` and ``J = diag(1, -I)`` on each cone; section 4 there), normal equations
``G^T W^-2 G`` solved by Cholesky, Mehrotra's predictor-corrector with centring
``sigma = (1 - alpha_aff)^3``, and iterative refinement of the corrector's Newton solve near
the optimum (``refine``; see "Why the refinement" for where it is applied and why).

Implementation. The method is C99 (``_ipm.c`` next to this module), compiled when the package
is installed (``setup.py``: ``-O3 -ffp-contract=off``, no ``-march=native``, so a wheel runs on
every x86-64 and no fused multiply-add makes its numbers depend on the machine). Nothing is
compiled at run time: the first call costs what every call costs. It replaced a numba
implementation of the same algorithm (statuses, tolerances and refinement unchanged; x equal to
it to 1e-10 on the 32,767 synergy subsets of the power grasp) whose first call in a fresh
environment spent 8-12 s compiling; since then the refinement is applied only where it is
needed (below) and the dense kernels were reorganised (the normal matrix and the products with
``G`` four rows per pass over the output, a right-looking Cholesky with reciprocal pivots and
both triangular solves along contiguous rows). Every sum is accumulated in a fixed order (index
order; the back substitution from the last row up), so an instance's result does not depend on
the machine or the thread count, and every division by zero gives ``inf``/``nan`` (the default
IEEE environment), which the method detects.

Threads. The instances are independent; a batch is split into contiguous slices, one per thread
(pthreads, started by the C code with the GIL released), each thread with its own workspace, so
an instance's result is the same bit for bit whatever the thread count. The count is
:func:`set_num_threads` (default: the CPUs this process may run on); a batch uses at most one
thread per :data:`MIN_PER_THREAD` instances, since starting a thread costs about as much as
solving a few instances, and a batch of one runs on the calling thread.

Why the refinement. Without it the normal equations lose accuracy as the scaling becomes
ill-conditioned near the optimum (``cond(W)² ~ 1/gap``), and the dual residual, which each
step only reduces by its solve error, stalls above the tolerance: on the six-contact power
grasp with cost eta2 and mu = 0.9 (an instance whose optimal contact force lies on a friction
cone's boundary) it grew from 2e-13 to 2e-8 while the gap fell to 5e-14 far below its
tolerance. The method kept iterating until ``s`` and ``z`` of that cone lay on the cone's
boundary to working precision; their determinants became rounding noise, the computed
normalised product ``s^T z / sqrt(det s det z)`` came out as exactly -1 (it is >= 1), the
scaling's ``gamma = sqrt((1 + v) / 2)`` was 0 and the former compiled code divided by it. With
one refinement step the same instance converged in 14 iterations with a dual residual of 4e-15;
with the schedule below in 12, dual residual 2e-11 (tolerance 1e-9).

Where the refinement is applied (:data:`REFINE_NEAR`, :data:`CLOSE_REFINE`). CVXOPT refines
every Newton solve; the round-off it corrects only matters near the optimum, and only in the
step the method takes. So the predictor's solve (of which only the step length and the
second-order term are used) is never refined, the corrector's is refined ``refine`` times
once every relative residual and the gap are within ``REFINE_NEAR`` = 1e4 times their
tolerances and ``CLOSE_REFINE * refine`` = 3 times within 100 times (the last iterations,
where the scaling is worst conditioned), and not at all before. Measured on the 40,448
programs of the 32,767 synergy subsets of the power grasp (``benchmarks/bench_ipm.py``): the
same iteration counts, 40,439 converged instead of 40,421 (the stalls that ended NOT_INTERIOR
or ZERO_PIVOT with a dual residual of 1e-6 now converge), and the margin programs 1.25x and
the GFO programs 1.28x faster than refining every solve once.
As a safety net the scaling refuses ("not interior") any cone whose computed normalised product
is not finite or below :data:`MIN_NORMALISED_PRODUCT`, and any orthant entry whose
``sqrt(s z)`` or ``sqrt(s / z)`` under- or overflows.

Statuses (:data:`STATUS_NAMES`). INFEASIBLE: the dual iterate became a Farkas ray of the
primal program — ``z`` in the (self-dual) cone with ``h^T z < 0`` and
``||G^T z|| <= tol_feas * (-h^T z)`` (checked every iteration, with the residuals it already
has; an infeasible-start method's dual iterate diverges along such a ray when no ``x`` is
feasible). ``z`` is then returned scaled to ``h^T z = -1``: for every ``x`` with
``G x + s = h``, ``s`` in the cone, ``0 <= z^T s = -1 - x^T G^T z`` needs
``||x|| >= 1 / ||G^T z||``, so no feasible point lies within that radius
(:func:`infeasibility_radius` recomputes it from the data, independently of the method; at
least ``1 / tol_feas`` when the method reports it). On the 2,048 power-grasp subsets of every
16th (single ||f||_2 solves, f_max = 30 N, tolerance 1e-8) all 1,594 programs the Clarabel path
finds infeasible (1,584 not force-closure, 10 infeasible because of f_max) stop so after 11
iterations on average instead of running to the iteration limit, none of the feasible ones;
radius >= 1.0e8. An instance that meets neither the tolerances nor this test within
``max_iter`` iterations is MAX_ITER. Every numerical failure is a
status, never an exception: ZERO_PIVOT (the normal matrix is not positive definite to working
precision), NOT_INTERIOR (``s`` or ``z`` left the interior numerically, so the scaling is
undefined), NON_FINITE (a non-finite residual or step). A failure within 100x of the tolerances
is INACCURATE instead (stopped by round-off near the solution). UNAVAILABLE: the compiled method
is not built (an install without a C compiler); every instance then has this status and a NaN
iterate, :func:`solve_cone_batch` warns once (:data:`MISSING_MESSAGE`), and the batched path
solves every instance by Clarabel — slower, never a different number. The caller
(:mod:`synergrasp.forces.batch.solve`) decides each instance by certificates computed from its
iterate, whatever the status, and sends the rest to the Clarabel path with the status as the
recorded reason.

Two more entry points of the same method serve the single solve
(:mod:`synergrasp.forces.batch.single`): ``_ipm.solve_rows`` for a program whose rows are
multiples of a few distinct rows (or unit vectors), which forms the normal matrix from those
rows, block by block of the cones (``_ipm.c``, "structured rows"; the iterates agree with the
dense method's to rounding), and ``_ipm.solve_single``, which assembles a fixed-row program from
``E_s`` and the limits, solves it and computes its certificates in one call (the same numbers
as the three steps apart, bit for bit).
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from ...errors import SynergraspWarning
from ..status import Status

try:
    from . import _ipm  # built by setup.py; typed by _ipm.pyi
except ImportError:  # an install without a C compiler
    _ipm = None

#: Status codes of :func:`solve_cone_batch`.
CONVERGED = 1
#: Stopped by round-off (the iterate reached a cone boundary) within 100x of the tolerances.
INACCURATE = 2
#: Primal infeasible: ``z`` is a Farkas ray scaled to ``h^T z = -1`` (:func:`infeasibility_radius`).
INFEASIBLE = 3
MAX_ITER = 0
ZERO_PIVOT = -2
NOT_INTERIOR = -3
NON_FINITE = -4
#: The compiled method is not built (see the module docstring): every instance, NaN iterate.
UNAVAILABLE = -5
#: A thread could not allocate its workspace (a few kB).
NO_MEMORY = -6
#: Readable name of every status code (what the batched path records as a fallback reason).
STATUS_NAMES = {
    CONVERGED: "converged",
    INACCURATE: "inaccurate",
    INFEASIBLE: "infeasible (Farkas certificate)",
    MAX_ITER: "iteration limit",
    ZERO_PIVOT: "zero pivot",
    NOT_INTERIOR: "not interior (scaling undefined)",
    NON_FINITE: "non-finite step",
    UNAVAILABLE: "compiled method not built",
    NO_MEMORY: "out of memory",
}
#: The status vocabulary of every program (:mod:`synergrasp.forces.status`) for each code: the
#: method's own verdict on its iterate, before the certificates of :mod:`.solve` decide.
AS_STATUS = {
    CONVERGED: Status.OPTIMAL,
    INACCURATE: Status.INACCURATE,
    INFEASIBLE: Status.INFEASIBLE,
    MAX_ITER: Status.MAX_ITERATIONS,
    ZERO_PIVOT: Status.SOLVER_FAILURE,
    NOT_INTERIOR: Status.SOLVER_FAILURE,
    NON_FINITE: Status.SOLVER_FAILURE,
    UNAVAILABLE: Status.SOLVER_FAILURE,
    NO_MEMORY: Status.SOLVER_FAILURE,
}
#: Least trusted value of the normalised product ``s^T z / sqrt(det s det z)`` (>= 1 in exact
#: arithmetic); below it the determinants are rounding noise and the NT scaling is undefined.
#: (The value compiled into ``_ipm.c``; stated here for the documentation.)
MIN_NORMALISED_PRODUCT = 0.5
#: Refinement starts once every relative residual and the gap are within this factor of
#: their tolerances (the value compiled into ``_ipm.c``; stated here for the documentation).
REFINE_NEAR = 1e4
#: Within 100x of the tolerances the corrector is refined ``CLOSE_REFINE * refine`` times.
CLOSE_REFINE = 3
#: Fewest instances per thread: below ``2 * MIN_PER_THREAD`` a batch runs on one thread.
MIN_PER_THREAD = 16
#: The warning of a missing compiled method (once per process).
MISSING_MESSAGE = (
    "synergrasp.forces.batch: the compiled interior-point method (synergrasp.forces.batch._ipm) "
    "is not built, so every batched instance is solved by Clarabel (same results, slower); "
    "to fix it, install a C compiler (e.g. gcc) and reinstall synergrasp "
    "(pip install --force-reinstall --no-deps synergrasp, or pip install -e . in a checkout)"
)

_warned = False


def available_cpus() -> int:
    """The CPUs this process may run on (the default thread count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


_num_threads = available_cpus()


def set_num_threads(n: int) -> None:
    """Threads a batch is split over (>= 1; results do not depend on it)."""
    global _num_threads
    _num_threads = max(1, int(n))


def get_num_threads() -> int:
    """Threads a batch is split over (:func:`set_num_threads`)."""
    return _num_threads


#: Least infeasibility radius (:func:`infeasibility_radius`, in the units of ``x``) accepted as a
#: proof that a program is infeasible **(choice: 1e8)**: a feasible ``x`` (forces in N) would
#: have to exceed 1e8, which is how Clarabel itself decides primal infeasibility (its
#: ``eps_primal_inf`` 1e-8: ``||A^T z|| <= 1e-8 (-b^T z)``). Used by the single solve and the
#: batched GFO.
INFEASIBLE_RADIUS = 1e8


def infeasibility_radius(G, h, z, l, q) -> np.ndarray:
    """Radius (B,) within which no ``x`` is feasible, proved by the dual vectors ``z`` (B, m).

    For ``z`` in the cone ``K`` (self-dual) with ``h^T z < 0``, every ``x`` with
    ``G x + s = h``, ``s ∈ K`` has ``0 <= z^T s = h^T z - x^T G^T z <= h^T z + ||x|| ||G^T z||``,
    so ``||x|| >= -h^T z / ||G^T z||`` (``inf`` when ``G^T z = 0``: infeasible). 0 where ``z``
    proves nothing (not in the cone, or ``h^T z >= 0``). Computed from ``G`` (B, m, nx),
    ``h`` (B, m) and ``z`` alone, so it checks an INFEASIBLE status of :func:`solve_cone_batch`
    independently of the method (whose ``z`` has ``h^T z = -1``).
    """
    from .certificates import in_cone  # certificates imports this module

    G, h, z = (np.asarray(a, dtype=np.float64) for a in (G, h, z))
    hz = np.einsum("bm,bm->b", h, z)
    gz = np.linalg.norm(np.einsum("bmn,bm->bn", G, z), axis=1)
    with np.errstate(divide="ignore"):
        radius = np.where(gz > 0.0, -hz / np.where(gz > 0.0, gz, 1.0), np.inf)
    return np.where(in_cone(z, int(l), q) & (hz < 0.0), radius, 0.0)


def available() -> bool:
    """Whether the compiled method is built (see :data:`MISSING_MESSAGE`)."""
    return _ipm is not None


def solve_cone_batch(G, h, c, l, q, tol_feas=1e-9, tol_gap=1e-9, max_iter=60, refine=1):
    """Solve ``B`` cone programs ``min c^T x, G x + s = h, s ∈ K`` (see the module docstring).

    Parameters
    ----------
    G : ndarray, shape (B, m, nx)
    h : ndarray, shape (B, m)
    c : ndarray, shape (nx,)
    l : int
        Dimension of the nonnegative orthant (the first ``l`` rows).
    q : sequence of int
        Dimensions of the second-order cones, in row order after the orthant; ``l + sum(q) = m``.
    tol_feas, tol_gap : float
        Relative primal/dual residual and duality-gap tolerances.
    refine : int
        Iterative-refinement steps of the corrector's Newton solve near the optimum (1; three
        times as many in the last iterations; see the module doc); 0: none (for comparison,
        ``benchmarks/bench_ipm.py``, and the single solve of :mod:`.single`).

    Returns
    -------
    x (B, nx), s (B, m), z (B, m), status (B,) int8 (the codes of :data:`STATUS_NAMES`),
    iterations (B,) int32. Never raises for a numerical failure: that is a status. Where the
    status is INFEASIBLE, ``z`` is the Farkas ray (``h^T z = -1``; see
    :func:`infeasibility_radius`) and ``x``, ``s`` the last iterate.
    """
    G = np.ascontiguousarray(G, dtype=np.float64)
    h = np.ascontiguousarray(h, dtype=np.float64)
    c = np.ascontiguousarray(c, dtype=np.float64)
    q = np.ascontiguousarray(q, dtype=np.int64)
    B, m, nx = G.shape
    if h.shape != (B, m) or c.shape != (nx,) or int(l) + int(q.sum()) != m:
        raise ValueError(
            f"solve_cone_batch: inconsistent shapes G {G.shape}, h {h.shape}, c {c.shape}"
        )
    x = np.zeros((B, nx))
    s = np.zeros((B, m))
    z = np.zeros((B, m))
    status = np.zeros(B, dtype=np.int8)
    iters = np.zeros(B, dtype=np.int32)
    if not B:
        return x, s, z, status, iters
    if _ipm is None:
        global _warned
        if not _warned:
            _warned = True
            warnings.warn(MISSING_MESSAGE, SynergraspWarning, stacklevel=2)
        x[:], s[:], z[:] = np.nan, np.nan, np.nan
        status[:] = UNAVAILABLE
        return x, s, z, status, iters
    threads = min(_num_threads, B // MIN_PER_THREAD) if B >= 2 * MIN_PER_THREAD else 1
    _ipm.solve_batch(
        G, h, c, q, x, s, z, status, iters, B, m, nx, int(l),
        float(tol_feas), float(tol_gap), int(max_iter), int(refine), threads,
    )  # fmt: skip
    return x, s, z, status, iters
