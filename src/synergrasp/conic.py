"""Clarabel called directly, with one solver per sparsity pattern reused across problems.

Clarabel solves ``min ½ x^T P x + q^T x  s.t.  A x + s = b, s in K``. A :class:`ConicPattern`
fixes which entries of ``P`` (upper triangle) and ``A`` may be nonzero and the cone list ``K``;
a :class:`ReusableSolver` builds the Clarabel solver on its first problem and afterwards updates
``P``, ``q``, ``A`` and ``b`` *in place* (``DefaultSolver.update``: the values of the fixed
nonzero pattern are overwritten and the KKT system's symbolic factorisation is kept). This needs
Clarabel's presolve off and structural zeros kept, which :func:`solver_settings` sets; entries
that happen to be zero in one problem are stored as explicit zeros, so every problem of a pattern
has the same structure. Clarabel does not warm-start an interior-point solve, so what is saved is
the set-up (allocation, equilibration structure, symbolic factorisation), not iterations. An
unchanged ``P`` is not sent again. An updated solver keeps the equilibration scaling computed
for its first problem, so its answers agree with a fresh solver's to the solver tolerance, not
bit for bit.

Settings (:func:`solver_settings`): gap tolerances 1e-10 (absolute and relative; Clarabel's 1e-8
defaults leave ~1e-5 relative error on small objectives such as ``||J^T f||²``), iterative
refinement off (these KKT systems are tiny and well conditioned; it cost ~40 % of the time).

:class:`SolverCache` keeps one :class:`ReusableSolver` per pattern key (least recently used
dropped beyond ``maxsize``). Cone programs in :mod:`synergrasp.closure`,
:mod:`synergrasp.optimize` and :mod:`synergrasp.barrier` use a module-wide default cache unless
given one; a process that solves many problems concurrently (threads) should pass each thread
its own cache.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .cones import clarabel_cones


def solver_settings(**overrides):
    """Clarabel settings for reusable solvers: quiet, presolve off, structural zeros kept."""
    import clarabel

    s = clarabel.DefaultSettings()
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


@dataclass(frozen=True, eq=False)
class ConicSolution:
    """What one Clarabel solve returned.

    ``status`` is Clarabel's status name (``"Solved"``, ``"PrimalInfeasible"``, ...); ``x`` (n,),
    ``s`` (m,) and ``z`` (m,) are the primal variables, slacks and duals (``z in K*``, with
    ``P x + q + A^T z = 0`` at an optimum); ``obj`` is ``½ x^T P x + q^T x``.
    """

    status: str
    x: np.ndarray
    s: np.ndarray
    z: np.ndarray
    obj: float
    iterations: int
    solve_time: float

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
        The cones of the rows of ``A``, in order (see :func:`synergrasp.cones.clarabel_cones`).
    """

    def __init__(self, A_mask, blocks: Sequence[tuple[str, int]], P_mask=None):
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

    def P_data(self, P: np.ndarray) -> np.ndarray:
        return P[self._P_rows, self._P_cols]

    def A_csc(self, A: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((self.A_data(A), self._A_rows, self._A_indptr), shape=(self.m, self.n))

    def P_csc(self, P: np.ndarray | None) -> sp.csc_matrix:
        data = self.P_data(P) if self.has_P else np.zeros(0)
        return sp.csc_matrix((data, self._P_rows, self._P_indptr), shape=(self.n, self.n))


class ReusableSolver:
    """One Clarabel solver for every problem of a :class:`ConicPattern`, updated in place."""

    def __init__(self, pattern: ConicPattern, settings=None):
        self.pattern = pattern
        self.settings = settings if settings is not None else solver_settings()
        self._solver = None
        self.solves = 0

    def solve(self, q, A, b, P=None) -> ConicSolution:
        """Solve with dense ``P`` (n, n) (or None), ``q`` (n,), ``A`` (m, n), ``b`` (m,)."""
        import clarabel

        pat = self.pattern
        q = np.ascontiguousarray(q, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        if self._solver is None:
            self._solver = clarabel.DefaultSolver(
                pat.P_csc(P), q, pat.A_csc(A), b, clarabel_cones(pat.blocks), self.settings
            )
            self._P_last = pat.P_data(P) if pat.has_P else None
        else:
            upd = dict(q=q, A=pat.A_data(A), b=b)
            if pat.has_P:
                P_data = pat.P_data(P)
                # P is often the same from problem to problem (E_s^T E_s = I for an
                # orthonormal basis): skip its update, which rescales and copies
                if not np.array_equal(P_data, self._P_last):
                    upd["P"] = P_data
                    self._P_last = P_data
            self._solver.update(**upd)
        sol = self._solver.solve()
        self.solves += 1
        return ConicSolution(
            status=str(sol.status),
            x=np.asarray(sol.x, dtype=float),
            s=np.asarray(sol.s, dtype=float),
            z=np.asarray(sol.z, dtype=float),
            obj=float(sol.obj_val),
            iterations=int(sol.iterations),
            solve_time=float(sol.solve_time),
        )


class SolverCache:
    """Reusable solvers by pattern key, least recently used dropped beyond ``maxsize``."""

    def __init__(self, maxsize: int = 256, settings=None):
        self.maxsize = int(maxsize)
        self.settings = settings
        self._solvers: OrderedDict[Hashable, ReusableSolver] = OrderedDict()

    def get(self, key: Hashable, make_pattern: Callable[[], ConicPattern]) -> ReusableSolver:
        """The solver of ``key``, built from ``make_pattern()`` the first time."""
        solver = self._solvers.get(key)
        if solver is None:
            solver = ReusableSolver(make_pattern(), self.settings)
            self._solvers[key] = solver
            if len(self._solvers) > self.maxsize:
                self._solvers.popitem(last=False)
        else:
            self._solvers.move_to_end(key)
        return solver

    def __len__(self) -> int:
        return len(self._solvers)

    def clear(self) -> None:
        self._solvers.clear()


#: The cache used when a cone-program function is given none.
DEFAULT_CACHE = SolverCache()
