"""Clarabel called directly, with one solver per sparsity pattern reused across problems.

Clarabel solves ``min ½ x^T P x + q^T x  s.t.  A x + s = b, s in K``. A :class:`ConicPattern`
fixes which entries of ``P`` (upper triangle) and ``A`` may be nonzero and the cone list ``K``;
a :class:`ReusableSolver` builds the Clarabel solver on its first problem and afterwards updates
``P``, ``q``, ``A`` and ``b`` *in place* (``DefaultSolver.update``: the values of the fixed
nonzero pattern are overwritten and the KKT system's symbolic factorisation is kept). This needs
Clarabel's presolve off and structural zeros kept, which :func:`solver_settings` sets; entries
that happen to be zero in one problem are stored as explicit zeros, so every problem of a pattern
has the same structure. Clarabel does not warm-start an interior-point solve, so what is saved is
the set-up (allocation, symbolic factorisation), not iterations. An unchanged ``P`` is not sent
again.

Settings (:func:`solver_settings`, the first attempt):

- gap tolerances 1e-10 (absolute and relative; Clarabel's 1e-8 defaults leave ~1e-5 relative
  error on small objectives such as ``||J^T f||²``);
- iterative refinement off (these KKT systems are tiny; it cost ~40 % of the time);
- equilibration as the pattern says (``ConicPattern.equilibrate``). Clarabel's in-place update
  rescales new data with the Ruiz scaling it computed for the *first* problem, so with
  equilibration on a reused solver's answer depends on what it solved before (Solved /
  AlmostSolved / NumericalError could flip for the same instance). Without equilibration a
  reused solver holds no data-dependent state and its answer is bit for bit a fresh solver's.
  The margin program (:mod:`synergrasp.forces.closure`; data scaled by construction: orthonormal
  ``E_s``, cone vectors scaled by ``1/mu``) runs without it — on every subset of the six-contact
  power grasp that is as accurate and reaches Solved more often. The force optimisation and the
  barrier's phase-1 keep it: without it the ||f||_2 program of the power grasp takes ~4 more
  iterations. Their reused answers agree with a fresh solver's to the solver tolerance, and a
  non-final status is not kept (the retry below).

Retry policy: a solve whose status is not final (:data:`FINAL_STATUSES`: ``Solved``,
``PrimalInfeasible``, ``DualInfeasible``) is solved once more by a *fresh* solver with
:func:`retry_settings` (iterative refinement and equilibration on, same tolerances). The better
of the two attempts is returned (Solved, then AlmostSolved, then the retry); ``attempt`` in
:class:`ConicSolution` says which one (1: the reused solver, 2: the fresh retry) and
``attempt_statuses`` what each returned.

:class:`SolverCache` keeps one :class:`ReusableSolver` per pattern key (least recently used
dropped beyond ``maxsize``). Cone programs in :mod:`synergrasp.forces.closure`,
:mod:`synergrasp.forces.optimize` and :mod:`synergrasp.forces.barrier` use the default cache
(:data:`DEFAULT_CACHE`) unless given one.

Threads. A Clarabel solver is one mutable Rust object: Clarabel releases the GIL while it
solves, so two threads updating or solving the same solver at once collide (PyO3 raises
``RuntimeError: Already borrowed``; before this rule, 12 of 88 calls from 8 threads did). The
default cache is therefore **per thread** (:class:`ThreadLocalCache`: each thread gets its own
:class:`SolverCache` on first use) rather than one cache behind a lock: threads never wait
for each other, solves run in parallel (the GIL is released), and each thread's answers are
those of a serial run of its own calls — bit for bit for the unequilibrated margin program,
to the solver tolerance for the others (see the equilibration note above); a lock would
serialise every solve of a pattern across threads and make a reused solver's history depend
on the threads' interleaving. The price is one set-up per pattern per thread. A cache passed
explicitly may still be shared between threads: each :class:`ReusableSolver` holds a lock
around its update and solve, and :meth:`SolverCache.get` one around the LRU bookkeeping, so a
shared cache is safe (solves of one pattern then take turns).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from .cones import clarabel_cones


def solver_settings(**overrides):
    """Clarabel settings for reusable solvers: quiet, presolve off, structural zeros kept."""
    import clarabel

    s = clarabel.DefaultSettings()  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
    s.verbose = False
    s.presolve_enable = False
    s.input_sparse_dropzeros = False
    # The objectives can be small (||J^T f||² ~ 1e-4 N²m²), where Clarabel's default gap
    # tolerances (1e-8, relative only above 1) stop at ~1e-5 relative error in the optimum;
    # 1e-10 costs about two more iterations and gives ~1e-8.
    s.tol_gap_abs = 1e-10
    s.tol_gap_rel = 1e-10
    s.iterative_refinement_enable = False
    for k, v in overrides.items():
        setattr(s, k, v)
    return s


def retry_settings(**overrides):
    """Settings of the fresh solver that retries a non-final solve: :func:`solver_settings`
    with iterative refinement and equilibration on (the reused solver's overrides and the
    pattern's ``equilibrate`` do not apply)."""
    return solver_settings(
        **{"iterative_refinement_enable": True, "equilibrate_enable": True, **overrides}
    )


#: Clarabel statuses accepted from the first attempt; any other status is retried once.
FINAL_STATUSES = frozenset({"Solved", "PrimalInfeasible", "DualInfeasible"})
#: Preference among attempts (lower is better; any other status ranks last).
_RANK = {"Solved": 0, "PrimalInfeasible": 0, "DualInfeasible": 0, "AlmostSolved": 1}


@dataclass(frozen=True, eq=False)
class ConicSolution:
    """What one Clarabel solve returned.

    ``status`` is Clarabel's status name (``"Solved"``, ``"PrimalInfeasible"``, ...); ``x`` (n,),
    ``s`` (m,) and ``z`` (m,) are the primal variables, slacks and duals (``z in K*``, with
    ``P x + q + A^T z = 0`` at an optimum); ``obj`` is ``½ x^T P x + q^T x``. ``attempt`` is 1 for the
    reused solver's answer and 2 for the fresh retry's; ``attempt_statuses`` holds the status
    of every attempt made, in order. ``iterations`` and ``solve_time`` are those of the
    returned attempt.
    """

    status: str
    x: np.ndarray
    s: np.ndarray
    z: np.ndarray
    obj: float
    iterations: int
    solve_time: float
    attempt: int = 1
    attempt_statuses: tuple = ()

    @property
    def solved(self) -> bool:
        return self.status in ("Solved", "AlmostSolved")

    @property
    def infeasible(self) -> bool:
        return self.status in ("PrimalInfeasible", "AlmostPrimalInfeasible")


class ConicPattern:
    """The fixed structure of a family of cone programs.

    Parameters
    ----------
    A_mask : array_like of bool, shape (m, n)
        Entries of ``A`` that may be nonzero.
    P_mask : array_like of bool, shape (n, n), optional
        Entries of ``P`` that may be nonzero (only the upper triangle is used); none if omitted.
    blocks : sequence of (kind, size)
        The cones of the rows of ``A``, in order (see :func:`synergrasp.forces.cones.clarabel_cones`).
    equilibrate : bool
        Whether the reused solver equilibrates (see the module doc): False for programs whose
        data is scaled by construction, so that reuse keeps no data-dependent state.
    """

    def __init__(self, A_mask, blocks: Sequence[tuple[str, int]], P_mask=None, equilibrate=True):
        self.equilibrate = bool(equilibrate)
        A_mask = np.asarray(A_mask, dtype=bool)
        self.m, self.n = A_mask.shape
        if sum(size for _, size in blocks) != self.m:
            raise ValueError("cone blocks do not cover the rows of A")
        self.blocks = tuple(blocks)
        self._A_cols, self._A_rows = np.nonzero(A_mask.T)  # column-major: CSC order
        self._A_indptr = np.concatenate([[0], np.cumsum(A_mask.sum(axis=0))])
        if P_mask is None:
            P_mask = np.zeros((self.n, self.n), dtype=bool)
        P_mask = np.triu(np.asarray(P_mask, dtype=bool))
        self._P_cols, self._P_rows = np.nonzero(P_mask.T)
        self._P_indptr = np.concatenate([[0], np.cumsum(P_mask.sum(axis=0))])
        self.has_P = bool(self._P_rows.size)

    def A_data(self, A: np.ndarray) -> np.ndarray:
        """The values of dense ``A`` (m, n) at the pattern's entries, in CSC order."""
        return A[self._A_rows, self._A_cols]

    def P_data(self, P: np.ndarray | None) -> np.ndarray:
        if P is None:
            raise InputError("P: expected the (n, n) cost matrix of a quadratic pattern, got None")
        return P[self._P_rows, self._P_cols]

    def A_csc(self, A: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((self.A_data(A), self._A_rows, self._A_indptr), shape=(self.m, self.n))

    def P_csc(self, P: np.ndarray | None) -> sp.csc_matrix:
        data = self.P_data(P) if self.has_P else np.zeros(0)
        return sp.csc_matrix((data, self._P_rows, self._P_indptr), shape=(self.n, self.n))


class ReusableSolver:
    """One Clarabel solver for every problem of a :class:`ConicPattern`, updated in place.

    ``overrides`` (dict of Clarabel settings) apply on top of :func:`solver_settings` (with the
    pattern's ``equilibrate``); ``retry`` (default True): a non-final first status is retried
    once by a fresh solver with :func:`retry_settings`; see the module doc.
    """

    def __init__(self, pattern: ConicPattern, overrides=None, retry: bool = True):
        self.pattern = pattern
        self.overrides = dict(overrides or {})
        self.settings = solver_settings(
            **{"equilibrate_enable": pattern.equilibrate, **self.overrides}
        )
        self.retry = bool(retry)
        self._solver = None
        self._lock = threading.Lock()
        self.solves = 0
        self.retries = 0

    def _cones(self):
        return clarabel_cones(self.pattern.blocks)

    def solve(self, q, A, b, P=None) -> ConicSolution:
        """Solve with dense ``P`` (n, n) (or None), ``q`` (n,), ``A`` (m, n), ``b`` (m,).

        One thread at a time per solver (a lock; see the module doc)."""
        with self._lock:
            return self._solve(q, A, b, P)

    def _solve(self, q, A, b, P) -> ConicSolution:
        import clarabel

        pat = self.pattern
        q = np.ascontiguousarray(q, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        if self._solver is None:
            self._solver = clarabel.DefaultSolver(  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
                pat.P_csc(P), q, pat.A_csc(A), b, self._cones(), self.settings
            )
            self._P_last = pat.P_data(P) if pat.has_P else None
        else:
            upd = dict(q=q, A=pat.A_data(A), b=b)
            if pat.has_P:
                P_data = pat.P_data(P)
                # P is often the same from problem to problem (E_s^T E_s = I for an
                # orthonormal basis): skip its update, which copies
                if self._P_last is None or not np.array_equal(P_data, self._P_last):
                    upd["P"] = P_data
                    self._P_last = P_data
            self._solver.update(**upd)
        first = _solution(self._solver.solve(), 1)
        self.solves += 1
        if first.status in FINAL_STATUSES or not self.retry:
            return first
        self.retries += 1
        fresh = clarabel.DefaultSolver(  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
            pat.P_csc(P), q, pat.A_csc(A), b, self._cones(), retry_settings()
        )
        second = _solution(fresh.solve(), 2)
        best = min((second, first), key=lambda r: _RANK.get(r.status, 2))
        return replace(best, attempt_statuses=(first.status, second.status))


def _solution(sol, attempt: int) -> ConicSolution:
    status = str(sol.status)
    return ConicSolution(
        status=status,
        x=np.asarray(sol.x, dtype=float),
        s=np.asarray(sol.s, dtype=float),
        z=np.asarray(sol.z, dtype=float),
        obj=float(sol.obj_val),
        iterations=int(sol.iterations),
        solve_time=float(sol.solve_time),
        attempt=attempt,
        attempt_statuses=(status,),
    )


class SolverCache:
    """Reusable solvers by pattern key, least recently used dropped beyond ``maxsize``;
    ``overrides`` and ``retry`` are passed to every :class:`ReusableSolver`."""

    def __init__(self, maxsize: int = 256, overrides=None, retry: bool = True):
        self.maxsize = int(maxsize)
        self.overrides = overrides
        self.retry = bool(retry)
        self._solvers: OrderedDict[Hashable, ReusableSolver] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, make_pattern: Callable[[], ConicPattern]) -> ReusableSolver:
        """The solver of ``key``, built from ``make_pattern()`` the first time."""
        with self._lock:
            solver = self._solvers.get(key)
            if solver is None:
                solver = ReusableSolver(make_pattern(), self.overrides, self.retry)
                self._solvers[key] = solver
                if len(self._solvers) > self.maxsize:
                    self._solvers.popitem(last=False)
            else:
                self._solvers.move_to_end(key)
            return solver

    def __len__(self) -> int:
        return len(self._solvers)

    def clear(self) -> None:
        with self._lock:
            self._solvers.clear()


class ThreadLocalCache(SolverCache):
    """A :class:`SolverCache` per thread, made on the thread's first use (see the module doc);
    ``maxsize``, ``overrides`` and ``retry`` are those of every thread's cache. ``len`` and
    :meth:`clear` concern the calling thread's cache. It holds no solver itself."""

    def __init__(self, maxsize: int = 256, overrides=None, retry: bool = True):
        self.maxsize, self.overrides, self.retry = int(maxsize), overrides, bool(retry)
        self._args = (self.maxsize, overrides, self.retry)
        self._local = threading.local()

    @property
    def cache(self) -> SolverCache:
        """The calling thread's cache."""
        cache = getattr(self._local, "cache", None)
        if cache is None:
            cache = self._local.cache = SolverCache(*self._args)
        return cache

    def get(self, key: Hashable, make_pattern: Callable[[], ConicPattern]) -> ReusableSolver:
        return self.cache.get(key, make_pattern)

    def __len__(self) -> int:
        return len(self.cache)

    def clear(self) -> None:
        self.cache.clear()


#: The cache used when a cone-program function is given none: one per thread.
DEFAULT_CACHE = ThreadLocalCache()
