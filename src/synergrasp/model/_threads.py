"""One BLAS thread around the stacked model kernels.

The kernels of :mod:`synergrasp.model.batch_core` work on many small matrices (6 x c, c x s,
c x c with c <= ~100). A threaded BLAS (OpenBLAS by default uses every core) splits such products
and SVDs across threads whose start-up and contention cost more than the work: on the 2-core
machine under load, one c = 90 build took 91 ms with OpenBLAS's 2 threads and 4 ms with one
(``benchmarks/bench_model.py``, table (4)). :func:`blas_single_thread` limits BLAS to one thread
for the duration of a build through threadpoolctl (the ``fast`` extra), the library that reads
and sets the thread count of whichever BLAS numpy loaded; without it the build runs with the
BLAS threads the environment gives (``OPENBLAS_NUM_THREADS=1`` does the same by hand).
Results do not depend on it beyond round-off.
"""

from __future__ import annotations

import contextlib
from typing import Any

_state: dict[str, Any] = {}


def blas_single_thread():
    """A context manager holding BLAS at one thread (a no-op without threadpoolctl)."""
    if "controller" not in _state:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # the ``fast`` extra is not installed
            _state["controller"] = None
        else:
            _state["controller"] = ThreadpoolController()
    controller = _state["controller"]
    if controller is None:
        return contextlib.nullcontext()
    return controller.limit(limits=1, user_api="blas")
