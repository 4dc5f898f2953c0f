"""One BLAS thread around the stacked model kernels.

The kernels of :mod:`synergrasp.model.batch_core` work on many small matrices (6 x c, c x s,
c x c with c <= ~100). A threaded BLAS (OpenBLAS by default uses every core) splits such products
and SVDs across threads whose start-up and contention cost more than the work: on the 2-core
machine under load, one c = 90 build took 91 ms with OpenBLAS's 2 threads and 4 ms with one
(``benchmarks/bench_model.py``, table (4)). :func:`blas_single_thread` limits BLAS to one thread
for the duration of a build through threadpoolctl (the ``fast`` extra), the library that reads
and sets the thread count of whichever BLAS numpy loaded; without it the build runs with the
BLAS threads the environment gives (``OPENBLAS_NUM_THREADS=1`` does the same by hand). The
libraries held are those loaded when the first build runs (numpy's, which the kernels use,
always among them: finding libraries loaded later would cost a scan of ~1 ms per build).
Results do not depend on it beyond round-off.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

_state: dict[str, Any] = {"depth": 0, "limiter": None}
_lock = threading.Lock()


def _controller():
    if "controller" not in _state:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # the ``fast`` extra is not installed
            _state["controller"] = None
        else:
            _state["controller"] = ThreadpoolController()
    return _state["controller"]


@contextlib.contextmanager
def _held(controller):
    # Builds may run in several threads at once: the outermost one sets the limit and the last
    # one out restores the count it found, so concurrent builds never leave BLAS at one thread.
    with _lock:
        if _state["depth"] == 0:
            _state["limiter"] = controller.limit(limits=1, user_api="blas")
        _state["depth"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["depth"] -= 1
            if _state["depth"] == 0:
                _state["limiter"].restore_original_limits()
                _state["limiter"] = None


def blas_single_thread():
    """A context manager holding BLAS at one thread (a no-op without threadpoolctl)."""
    controller = _controller()
    if controller is None:
        return contextlib.nullcontext()
    return _held(controller)
