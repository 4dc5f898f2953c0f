"""Type stub of the compiled interior-point method on the block-arrow f2 program
(``_structured_ipm.c``, built at install by setup.py); the Python-level caller and its
documentation: :func:`synergrasp.forces.batch.structured_ipm.solve`."""

import numpy as np

def solve(
    ref: np.ndarray,
    alpha: np.ndarray,
    bstart: np.ndarray,
    gfs: np.ndarray,
    gz: np.ndarray,
    P: np.ndarray,
    Q: np.ndarray,
    Cz: np.ndarray,
    Cw: np.ndarray,
    Nw: np.ndarray,
    h: np.ndarray,
    cvec: np.ndarray,
    q: np.ndarray,
    x: np.ndarray,
    s: np.ndarray,
    z: np.ndarray,
    m: int,
    c: int,
    nz: int,
    l: int,
    cross: int,
    tol: float,
    max_iter: int,
    refine: int,
    f: np.ndarray = ...,
    /,
) -> tuple[int, int]:
    """Solve one program in place (``x``, ``s``, ``z``; ``Nw`` computed; ``f`` (c,), if given,
    ``F z`` of the last iterate in the layout's order); (status, iterations)."""

def force_map(K: np.ndarray, J: np.ndarray, G: np.ndarray, M: np.ndarray, c: int, n: int, /) -> int:
    """``M`` (c, n + 6) = ``[K J, K G^T]``, columns scaled to unit norm; the zero columns' count."""

def gather(
    M: np.ndarray,
    G: np.ndarray,
    perm: np.ndarray,
    zorder: np.ndarray,
    gfs: np.ndarray,
    gz: np.ndarray,
    P: np.ndarray,
    Q: np.ndarray,
    Cz: np.ndarray,
    Cw: np.ndarray,
    c: int,
    n: int,
    /,
) -> None:
    """``P``, ``Q``, ``Cz``, ``Cw`` of :func:`solve` from the force map ``M`` in a layout's order."""

SOURCE_SHA: str  # the build stamp (src/synergrasp/_stamp.h): SHA-256 of SOURCES at build time
SOURCES: str  # the files hashed, ";"-separated, relative to the project root
