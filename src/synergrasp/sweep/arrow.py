"""Arrow columns of a sweep's result table, built from their buffers.

``pyarrow.array`` imports pandas the first time it is given a numpy array or a list, whatever
the data (pyarrow's pandas shim checks every input for pandas types; 0.3-0.5 s in a fresh
process, more than a chunk's own tabulation). A sweep chunk's columns are plain numbers, booleans
and strings, which :meth:`pyarrow.Array.from_buffers` takes as the Arrow format lays them out:
a validity bitmap (least significant bit first, absent without nulls), then the values (numbers:
the numpy array's own buffer; strings: int32 offsets and the UTF-8 bytes). The arrays are those
``pyarrow.array`` gives for the same input (``tests/test_sweep_arrow.py``).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa


def _validity(valid: np.ndarray | None):
    """The validity bitmap buffer of ``valid`` (n,) bool, and the null count (None: no nulls)."""
    if valid is None or bool(np.all(valid)):
        return None, 0
    bits = np.packbits(np.asarray(valid, dtype=bool), bitorder="little")
    return pa.py_buffer(bits), int(valid.size - np.count_nonzero(valid))


def numbers(values: np.ndarray, valid: np.ndarray | None = None) -> pa.Array:
    """A numeric column (the dtype of ``values`` (n,)), null where ``valid`` is False."""
    values = np.ascontiguousarray(values)
    bitmap, nulls = _validity(valid)
    return pa.Array.from_buffers(
        pa.from_numpy_dtype(values.dtype),
        values.size,
        [bitmap, pa.py_buffer(values)],
        null_count=nulls,
    )


def floats(values: np.ndarray) -> pa.Array:
    """A float64 column, null where ``values`` is NaN (``pyarrow.array(..., from_pandas=True)``)."""
    values = np.asarray(values, dtype=np.float64)
    return numbers(values, ~np.isnan(values))


def booleans(values: np.ndarray) -> pa.Array:
    """A boolean column of ``values`` (n,) bool, no nulls."""
    values = np.asarray(values, dtype=bool)
    bits = np.packbits(values, bitorder="little")
    return pa.Array.from_buffers(pa.bool_(), values.size, [None, pa.py_buffer(bits)])


def strings(values) -> pa.Array:
    """A string column of ``values`` (n,): ``str`` items, ``None`` for null."""
    codes: dict = {}  # a chunk's columns repeat a few values: each distinct one encoded once
    at = np.array([codes.setdefault(v, len(codes)) for v in values], dtype=np.intp)
    keys = list(codes)
    enc = [b"" if k is None else k.encode() for k in keys]
    size = np.array([len(e) for e in enc], dtype=np.int32)
    offsets = np.zeros(at.size + 1, dtype=np.int32)
    np.cumsum(size[at], out=offsets[1:])
    bitmap, nulls = _validity(np.array([k is not None for k in keys], dtype=bool)[at])
    data = b"".join(map(enc.__getitem__, at.tolist()))
    buffers = [bitmap, pa.py_buffer(offsets), pa.py_buffer(data)]
    return pa.Array.from_buffers(pa.string(), at.size, buffers, null_count=nulls)


def fixed_lists(values: np.ndarray, valid: np.ndarray) -> pa.Array:
    """A fixed-size list column of the rows of ``values`` (n, c), null where ``valid`` is False
    (null rows hold zeros, as ``FixedSizeListArray.from_arrays`` with a mask leaves them)."""
    values = np.asarray(values, dtype=np.float64)
    c = values.shape[1]
    flat = numbers(np.where(valid[:, None], values, 0.0).ravel())
    bitmap, nulls = _validity(valid)  # (from_arrays with a mask would import pyarrow.compute)
    return pa.Array.from_buffers(
        pa.list_(pa.float64(), c), valid.size, [bitmap], null_count=nulls, children=[flat]
    )
