"""Type stub of the compiled interior-point method (``_ipm.c``, built at install by setup.py);
the Python-level wrapper and its documentation: :func:`synergrasp.forces.batch.ipm.solve_cone_batch`."""

import numpy as np

def solve_batch(
    G: np.ndarray,
    h: np.ndarray,
    c: np.ndarray,
    q: np.ndarray,
    x: np.ndarray,
    s: np.ndarray,
    z: np.ndarray,
    status: np.ndarray,
    iters: np.ndarray,
    B: int,
    m: int,
    nx: int,
    l: int,
    tol_feas: float,
    tol_gap: float,
    max_iter: int,
    refine: int,
    threads: int,
    /,
) -> None:
    """Solve ``B`` cone programs in place (``x``, ``s``, ``z``, ``status``, ``iters``)."""

def solve_rows(
    B: np.ndarray,
    ref: np.ndarray,
    alpha: np.ndarray,
    gstart: np.ndarray,
    h: np.ndarray,
    c: np.ndarray,
    q: np.ndarray,
    x: np.ndarray,
    s: np.ndarray,
    z: np.ndarray,
    status: np.ndarray,
    iters: np.ndarray,
    m: int,
    nx: int,
    l: int,
    nb: int,
    tol_feas: float,
    tol_gap: float,
    max_iter: int,
    refine: int,
    /,
) -> None:
    """Solve one cone program whose rows are ``alpha_i`` times a row of ``B`` (r, nb) or of
    ``I`` (``ref``; ``_ipm.c``, "structured rows") in place, on the calling thread."""

def solve_single(
    E: np.ndarray,
    f0: np.ndarray,
    lim_ptr: np.ndarray,
    lim_idx: np.ndarray,
    lim_val: np.ndarray,
    G_fixed: np.ndarray,
    c: np.ndarray,
    q: np.ndarray,
    spec: np.ndarray,
    x: np.ndarray,
    z: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
    h_tail: np.ndarray,
    m: int,
    nx: int,
    l: int,
    m0: int,
    nf: int,
    f_min: float,
    f_max: float,
    tol: float,
    max_iter: int,
    refine: int,
    owner: np.ndarray,
    ref: np.ndarray = ...,
    alpha: np.ndarray = ...,
    gstart: np.ndarray = ...,
    /,
) -> tuple[int, int, float, float]:
    """Assemble, solve and certify the single solve's fixed-row program in one call
    (``_ipm.c``; :func:`synergrasp.forces.batch.single._solve_single`): ``(status, iterations,
    largest contact force norm, infeasibility radius)`` (``owner`` (nf,) int64: the contact of
    each force component, -1 for none; the radius 0 unless the status is INFEASIBLE; ``M_lim``
    by its nonzeros, ``SinglePlan.lim_csr``), ``x``,
    ``z``, ``f``, ``out`` written; with ``ref``, ``alpha``, ``gstart`` (as ``solve_rows``', with
    ``B = E``) the method runs on the structured rows."""

#: 2: ``solve_single`` takes ``owner`` and returns the largest contact force norm; 3: it takes
#: the structured rows and returns the infeasibility radius; 4: it takes ``M_lim`` by its
#: nonzeros (``lim_ptr``, ``lim_idx``, ``lim_val``).
SOLVE_SINGLE_VERSION: int
AVX2: int  # 1 when the AVX2 kernels run (CPU support, SYNERGRASP_NO_AVX2 unset at import)
AVX512: int  # 1 when the AVX-512 kernels run (CPU support, no SYNERGRASP_NO_AVX2/_NO_AVX512)
ISA: int  # the kernels' level: 0 SSE2, 1 AVX2, 2 AVX-512 (the same bits at every level)

def farkas_ray(on: object, /) -> bool:
    """Set whether ``solve_single`` tries the early Farkas ray test (``_farkas_ray.h``; on by
    default); returns the previous setting."""

def farkas_ray_dry(on: object, /) -> bool:
    """Set whether the early Farkas ray test's tries are made but never accepted (the tests'
    check that a failed try changes no bit of a solve); returns the previous setting."""

SOURCE_SHA: str  # the build stamp (src/synergrasp/_stamp.h): SHA-256 of SOURCES at build time
SOURCES: str  # the files hashed, ";"-separated, relative to the project root
def farkas_ray_stats(reset: object, /) -> tuple[int, int, int, int, int, int, int, int, int]:
    """The early Farkas ray test's tries since the last reset: ``(tries, proved, no block
    kept, zero pivot, h^T w >= 0, out of the cone, radius short, projections, columns of M)``
    (a proved ray is counted in a dry run too), then zeroed if ``reset`` is true. Counters for the
    benchmark's profile (atomic adds: exact with solves on several threads too)."""

def farkas_ray_rounds(n: int, /) -> int:
    """Set how many times a try of the early Farkas ray test drops the blocks its projection
    took out of the cone and projects again (``_farkas_ray.h``: ``ray_drop``; 3 by default, 0:
    one projection per try); returns the previous setting."""
