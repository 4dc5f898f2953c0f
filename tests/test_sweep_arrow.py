"""Arrow columns built from buffers (`synergrasp.sweep.arrow`) against `pyarrow.array`, and a sweep
chunk tabulated without importing pandas."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow as pa
import pytest

from synergrasp.sweep import arrow as A


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 1000])
def test_columns_equal_pyarrow_array(n):
    rng = np.random.default_rng(n)
    for dtype in (np.int16, np.int32, np.int64, np.float64):
        x = (rng.standard_normal(n) * 100).astype(dtype)
        got = A.numbers(x)
        assert got.equals(pa.array(x)) and got.type == pa.from_numpy_dtype(np.dtype(dtype))
    x = rng.standard_normal(n)
    x[rng.random(n) < 0.3] = np.nan
    got = A.floats(x)
    assert got.equals(pa.array(x, from_pandas=True))
    assert got.null_count == int(np.isnan(x).sum())
    b = rng.random(n) < 0.5
    assert A.booleans(b).equals(pa.array(b))
    words = np.array(["optimal", "not_force_closure", "ünïcode €", "", None], dtype=object)
    s = words[rng.integers(0, words.size, n)]
    got = A.strings(s)
    assert got.equals(pa.array(s, pa.string())) and got.null_count == sum(v is None for v in s)
    f = rng.standard_normal((n, 3))
    has = rng.random(n) < 0.6
    ref = pa.FixedSizeListArray.from_arrays(
        pa.array(np.where(has[:, None], f, 0.0).ravel()), 3, mask=pa.array(~has)
    )
    assert A.fixed_lists(f, has).equals(ref)


def test_all_null_columns():
    assert A.strings([None, None]).equals(pa.array([None, None], pa.string()))
    assert A.floats(np.full(3, np.nan)).equals(pa.array([None, None, None], pa.float64()))


def test_a_chunk_is_tabulated_without_pandas():
    code = (
        "import sys\n"
        "from synergrasp.sweep import load_sweep\n"
        "from synergrasp.sweep.chunk import run_chunk\n"
        "from synergrasp.io.grasp_file import builtin_grasp_path\n"
        "import pathlib, tempfile\n"
        "g = builtin_grasp_path('power_six_contacts')\n"
        "d = pathlib.Path(tempfile.mkdtemp())\n"
        '(d / \'s.toml\').write_text(f\'name = "t"\\ngrasp = "{g}"\\n[subsets]\\nmode = "all"\\n\')\n'
        "t = run_chunk(load_sweep(d / 's.toml'), 0)\n"
        "print(t.num_rows, 'pandas' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rows, pandas = out.stdout.split()
    assert int(rows) > 0 and pandas == "False"


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_unique_rows_equal_numpy_unique_axis_0(k):
    from synergrasp.sweep.chunk import unique_rows

    rng = np.random.default_rng(k)
    a = rng.integers(0, 4, (500, k))
    rows, inv = unique_rows(a)
    ref, ref_inv = np.unique(a, axis=0, return_inverse=True)
    np.testing.assert_array_equal(rows, ref)
    np.testing.assert_array_equal(inv, ref_inv.reshape(-1))
    np.testing.assert_array_equal(rows[inv], a)
    # radices whose product overflows int64 take numpy's own path
    big = np.column_stack([a, rng.integers(0, 2**40, 500), rng.integers(0, 2**40, 500)])
    rows, inv = unique_rows(big)
    np.testing.assert_array_equal(rows, np.unique(big, axis=0))
    np.testing.assert_array_equal(rows[inv], big)
