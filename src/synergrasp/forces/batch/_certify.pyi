"""Type stub of the compiled certificates of the single-solve fast path (``_certify.c``, built at
install by setup.py); the Python-level caller: :func:`synergrasp.forces.batch.single.certificates`."""

import numpy as np

def gfo_certificates(
    G: np.ndarray,
    h: np.ndarray,
    c: np.ndarray,
    x: np.ndarray,
    z: np.ndarray,
    E: np.ndarray,
    f0: np.ndarray,
    q: np.ndarray,
    spec: np.ndarray,
    s: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
    m: int,
    nx: int,
    nf: int,
    ne: int,
    /,
) -> None:
    """Fill ``s`` = h - G x, ``f`` = f0 + E x[:ne] and the eleven certificate quantities ``out``."""

SOURCE_SHA: str  # the build stamp (src/synergrasp/_stamp.h): SHA-256 of SOURCES at build time
SOURCES: str  # the files hashed, ";"-separated, relative to the project root
