"""Offset grids as ranges in sweep files, and a grid sweep against a plain loop."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from synergrasp.errors import GraspFileError
from synergrasp.forces.closure import force_closure
from synergrasp.forces.optimize import optimize_forces
from synergrasp.sweep import load_sweep, read_results, run_sweep
from synergrasp.sweep.models import sweep_grasp

ROOT = Path(__file__).parents[1]
GRASPS = ROOT / "examples" / "grasps"
HEAD = 'grasp = "power.toml"\n[subsets]\nmode = "first"\nk = [15]\n[axes]\n'


def _write(tmp_path, axes: str) -> Path:
    shutil.copy(GRASPS / "power_six_contacts.toml", tmp_path / "power.toml")
    p = tmp_path / "s.toml"
    p.write_text(HEAD + axes)
    return p


def test_range_grid_expands_to_exactly_the_listed_points(tmp_path):
    sw = load_sweep(_write(tmp_path, "offsets = { x = [-0.01, 0.01, 3], z = [0.0, 0.002, 2] }\n"))
    assert sw.offsets == (
        (-0.01, 0.0, 0.0),
        (-0.01, 0.0, 0.002),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.002),
        (0.01, 0.0, 0.0),
        (0.01, 0.0, 0.002),
    )
    assert sw.n_problems == 6


def test_single_value_range_and_the_list_form(tmp_path):
    one = load_sweep(_write(tmp_path, "offsets = { y = [0.001, 0.001, 1] }\n"))
    assert one.offsets == ((0.0, 0.001, 0.0),)
    listed = load_sweep(_write(tmp_path, "offsets = [[0.0, 0.0, 0.001], [0.001, 0.0, 0.0]]\n"))
    assert listed.offsets == ((0.0, 0.0, 0.001), (0.001, 0.0, 0.0))


def test_example_grid_has_441_points():
    sw = load_sweep(ROOT / "examples" / "sweep_offsets_grid.toml")
    off = np.array(sw.offsets)
    assert off.shape == (441, 3) and sw.n_problems == 441
    np.testing.assert_allclose(np.unique(off[:, 0]), np.linspace(-0.01, 0.01, 21))
    np.testing.assert_allclose(np.unique(off[:, 2]), np.linspace(-0.01, 0.01, 21))
    assert np.all(off[:, 1] == 0.0)
    assert np.all(off[:21, 0] == -0.01)  # x slowest, z fastest


R = "[start, stop, count] (start, stop in m; count an integer >= 1)"


@pytest.mark.parametrize(
    "axes, message",
    [
        ("offsets = { x = [0.01, 0.02] }\n", f"x: expected {R}, got [0.01, 0.02]"),
        ("offsets = { x = [0.0, 0.01, 0] }\n", f"x: expected {R}, got [0.0, 0.01, 0]"),
        ("offsets = { z = [0.0, 0.01, 2.5] }\n", f"z: expected {R}, got [0.0, 0.01, 2.5]"),
        ("offsets = { z = [0.0, 'a', 2] }\n", f"z: expected {R}, got [0.0, 'a', 2]"),
        ("offsets = { w = [0.0, 0.01, 2] }\n", f"expected ranges named x, y or z = {R}, got 'w'"),
        (
            "offsets = { x = [0.0, 0.01, 1] }\n",
            "x: expected start = stop for count 1 (one value), got [0.0, 0.01, 1]; give count "
            ">= 2 for a range",
        ),
        (
            "offsets = {}\n",
            f"expected a list of [x, y, z] offsets or a table of ranges x, y, z = {R}, got {{}}",
        ),
        (
            "offsets = { x = [0.0, 0.001, 1001], y = [0.0, 0.001, 1001] }\n",
            "expected at most 1000000 grid points, got 1002001; use coarser ranges",
        ),
    ],
)
def test_bad_ranges_name_the_field(tmp_path, axes, message):
    with pytest.raises(GraspFileError) as err:
        load_sweep(_write(tmp_path, axes))
    assert str(err.value) == f"s.toml: axes.offsets: {message}"


def test_grid_sweep_matches_a_plain_loop(tmp_path):
    """A 3 x 3 grid: every offset's closure and ||f||_2 optimum (solved in one batch across
    offsets) equal the core's force_closure / optimize_forces on that offset's grasp."""
    sw = load_sweep(
        _write(tmp_path, "offsets = { x = [-0.004, 0.004, 3], z = [-0.004, 0.004, 3] }\n")
    )
    run_sweep(sw, tmp_path / "out", progress=False)
    df = read_results(tmp_path / "out")
    assert len(df) == 9 and set(df["gfo_solver"]) == {"batched"}
    for i in range(9):
        g = sweep_grasp(sw, i, 0, 0)
        ref, cl = optimize_forces(g, "f2"), force_closure(g)
        row = df.iloc[i]
        assert (row.offset_x, row.offset_y, row.offset_z) == sw.offsets[i]
        assert row.gfo == ref.status.value and row.closure == cl.status.value
        assert row.value == pytest.approx(ref.value, rel=1e-6)
        assert row.margin == pytest.approx(cl.margin, abs=1e-6)
