"""Type stub of the compiled closing (``_closing.c``, built at install by setup.py); the
Python-level wrapper and its documentation: :mod:`synergrasp.objects.closing_compiled`."""

import numpy as np

def close_batch(
    dh: np.ndarray,
    fingers: np.ndarray,
    base: np.ndarray,
    coupling: np.ndarray,
    offset: np.ndarray,
    caps: np.ndarray,
    tip: np.ndarray,
    drv: np.ndarray,
    driven: np.ndarray,
    reach: np.ndarray,
    size: np.ndarray,
    poses: np.ndarray,
    centres: np.ndarray,
    X0: np.ndarray,
    d: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x: np.ndarray,
    x_open: np.ndarray,
    stopped: np.ndarray,
    touch: np.ndarray,
    sign: np.ndarray,
    counts: np.ndarray,
    status: np.ndarray,
    B: int,
    n: int,
    J: int,
    F: int,
    S: int,
    kind: int,
    radius: float,
    tol: float,
    step: float,
    sign_in: int,
    skip: int,
    max_steps: int,
    /,
) -> None:
    """Close ``B`` candidates in place (``x``, ``x_open``, ``stopped``, ``touch``, ``sign``,
    ``counts``, ``status``)."""

SOURCE_SHA: str  # the build stamp (src/synergrasp/_stamp.h): SHA-256 of SOURCES at build time
SOURCES: str  # the files hashed, ";"-separated, relative to the project root
