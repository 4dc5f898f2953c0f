"""The planner's candidate files written on a background thread (plan.store.GenerationWriter):
the files the synchronous write gives, in order, and a write's error raised, not lost."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from synergrasp.plan.planner import make_problem
from synergrasp.plan.store import (
    GenerationWriter,
    read_candidates,
    read_generation,
    round_name,
    rows_of,
    stored_generations,
    write_generation,
)

TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"


@pytest.fixture(scope="module")
def generations():
    """Three generations of four seeded candidates, evaluated (their Parquet rows)."""
    problem, _, _ = make_problem(TEMPLATE, "sphere:r=0.035", 2, "f2")
    rng = np.random.default_rng(4)
    gens = []
    for g in range(3):
        U = rng.uniform(-1, 1, (4, problem.space.dim))
        gens.append((g, rows_of([problem.evaluate(u) for u in U], problem, "cma", 1, g)))
    return gens


def test_background_writes_equal_the_synchronous_ones(generations, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        (out / "candidates").mkdir(parents=True)
    with GenerationWriter(b) as writer:
        for g, rows in generations:
            write_generation(a, 1, g, rows)
            writer.submit(1, g, rows)
    assert stored_generations(b) == stored_generations(a) == {(1, 0), (1, 1), (1, 2)}
    for g, rows in generations:
        U_a, loss_a = read_generation(a, 1, g)
        U_b, loss_b = read_generation(b, 1, g)
        np.testing.assert_array_equal(U_b, U_a)
        np.testing.assert_array_equal(loss_b, loss_a)
        np.testing.assert_array_equal(loss_b, [r["loss"] for r in rows])
    da, db = read_candidates(a), read_candidates(b)
    assert list(db.columns) == list(da.columns)
    assert list(db["status"]) == list(da["status"]) and list(db["reason"]) == list(da["reason"])
    assert not [p for p in (b / "candidates").iterdir() if p.name.startswith(".")]


def test_a_failed_write_is_raised(generations, tmp_path):
    """Writes fail on the thread: no candidates/ directory (the temporary cannot be written),
    raised by close; a rename that fails (a directory in the file's place) is raised by the
    next submit or close, and the generations queued before it are on disk."""
    writer = GenerationWriter(tmp_path / "missing")
    writer.submit(1, 0, generations[0][1])
    with pytest.raises(FileNotFoundError):
        writer.close()
    out = tmp_path / "out"
    (out / "candidates" / "round-001-00001.parquet").mkdir(parents=True)
    (out / "candidates" / "round-001-00001.parquet" / "x").write_text("in the way")
    writer = GenerationWriter(out)
    writer.submit(1, 0, generations[0][1])
    writer.submit(1, 1, generations[1][1])
    with pytest.raises(IsADirectoryError):
        writer.close()
    U, _ = read_generation(out, 1, 0)
    assert len(U) == len(generations[0][1])


def test_writes_in_order_at_most_backlog_behind(generations, tmp_path, monkeypatch):
    """With a slow disk (each write 20 ms), the files are written in the order submitted and
    no more than GenerationWriter.BACKLOG generations wait at any submit: a killed run loses
    at most that many finished generations."""
    import time

    from synergrasp.plan import store

    written, real = [], store._write_table

    def slow(table, path):
        time.sleep(0.02)
        real(table, path)
        written.append(path.name)

    monkeypatch.setattr(store, "_write_table", slow)
    (tmp_path / "candidates").mkdir()
    order = []
    with GenerationWriter(tmp_path) as writer:
        for g in range(3 * GenerationWriter.BACKLOG):
            rows = generations[g % len(generations)][1]
            writer.submit(2, g, rows)
            order.append(round_name(2, g))
            assert len(writer._futures) <= GenerationWriter.BACKLOG
    assert written == order


def test_the_column_built_table_is_the_row_built_one():
    """plan.table.generation_table (NumPy columns straight to pyarrow) against
    store.table_of(store.rows_of(...)) (a dict per candidate) on 40 seeded candidates of
    every fate (closings that failed: null postures; accepted grasps), the same schema and
    values (NaN where rejected, nulls where no posture), and the same summary."""
    from synergrasp.plan.store import summary, table_of
    from synergrasp.plan.table import generation_table, round_table
    from synergrasp.plan.table import summary as table_summary

    problem, _, _ = make_problem(TEMPLATE, "cylinder:r=0.02,l=0.10,axis=1x0x0", 2, "barrier")
    U = np.random.default_rng(11).uniform(-1, 1, (40, problem.space.dim))
    U[:3] = np.sign(U[:3])  # the box's corners: the object out of reach
    evs = [problem.evaluate(u) for u in U]
    rows = rows_of(evs, problem, "cma", 3, 7)
    a, b = table_of(rows), generation_table(evs, problem, "cma", 3, 7)
    assert b.schema == a.schema and b.num_rows == 40
    for name in a.column_names:  # value for value, nulls in the same places
        x, y = a.column(name), b.column(name)
        assert y.null_count == x.null_count, name
        if name in ("quality", "margin"):  # NaN where rejected (not null): equals() says no
            assert np.isnan(x.to_numpy()).any(), name
            np.testing.assert_array_equal(y.to_numpy(), x.to_numpy())
        else:
            assert y.equals(x), name
    postures = a.column("posture").to_pylist()
    statuses = {r["status"] for r in rows}
    assert None in postures and "ok" in statuses and len(statuses) >= 3
    assert table_summary(evs, 3, 7) == summary(rows)
    # a round of two generations (the first 25 as restart 3's generation 7, the rest as
    # restart 5's generation 2) is their two tables one after the other
    both = round_table([evs[:25], evs[25:]], problem, "cma", [(3, 7), (5, 2)])
    rows2 = rows_of(evs[:25], problem, "cma", 3, 7) + rows_of(evs[25:], problem, "cma", 5, 2)
    assert both.column("index").to_pylist() == [*range(25), *range(15)]
    for name in ("restart", "generation", "u", "posture", "status", "contacts"):
        assert both.column(name).equals(table_of(rows2).column(name)), name
    assert problem.space.rotation == "free"  # decode_many's three rotation coordinates


def test_files_of_restart_1000_and_generation_100000_are_read(generations, tmp_path):
    """A name format widens past its padding (restart 1000: ``round-1000-...``; generation
    100000: ``gen-...-100000``): such files are indexed and read back, none skipped."""
    from synergrasp.plan.store import Stored, gen_name

    (tmp_path / "candidates").mkdir()
    rows = generations[0][1]
    big = [{**r, "restart": 1000, "generation": 100000} for r in rows]
    with GenerationWriter(tmp_path) as writer:
        writer.submit(1000, 100000, big)
    write_generation(tmp_path, 1001, 100000, [{**r, "restart": 1001} for r in big])
    names = sorted(p.name for p in (tmp_path / "candidates").iterdir())
    assert names == [gen_name(1001, 100000), round_name(1000, 100000)]
    assert names == ["gen-1001-100000.parquet", "round-1000-100000.parquet"]
    assert Stored(tmp_path).keys == {(1000, 100000), (1001, 100000)}
    U, loss = read_generation(tmp_path, 1001, 100000)
    np.testing.assert_array_equal(U, [r["u"] for r in rows])
    np.testing.assert_array_equal(loss, [r["loss"] for r in rows])
    df = read_candidates(tmp_path)
    assert len(df) == 2 * len(rows)
    assert list(df["restart"]) == [1000] * len(rows) + [1001] * len(rows)


@pytest.mark.parametrize("rotation", ["free", "roll", "fixed"])
def test_decode_many_is_the_documented_box_mapping(rotation):
    """SearchSpace.decode_many on 500 seeded rows (some outside the box: clipped) against the
    module's parametrisation written out per row here (sigma_i = sigma_range u_i, dp_i =
    position_range u_{k+i}; omega: free rotation_range u_{k+3:k+6}, roll the angle
    rotation_range u_{k+3} about the unit roll_axis, fixed zero), the rotation it gives
    against scipy's Rotation (a turn about roll_axis by that angle for "roll"), and against
    SearchSpace.decode row by row (the same bits)."""
    from scipy.spatial.transform import Rotation

    from synergrasp.plan.space import SearchSpace, rotation_matrix

    axis = (1.0, -2.0, 2.0)  # |axis| = 3
    space = SearchSpace(3, 0.7, 0.015, rotation, axis, 1.2)
    d = 3 + 3 + {"free": 3, "roll": 1, "fixed": 0}[rotation]
    assert space.dim == d
    U = np.random.default_rng(21).uniform(-1.3, 1.3, (500, d))
    sigma, dp, omega = space.decode_many(U)
    assert sigma.shape == (500, 3) and dp.shape == omega.shape == (500, 3)
    for i, u in enumerate(U):
        c = [min(max(v, -1.0), 1.0) for v in u]
        np.testing.assert_allclose(sigma[i], [0.7 * c[0], 0.7 * c[1], 0.7 * c[2]], rtol=1e-15)
        np.testing.assert_allclose(dp[i], [0.015 * c[3], 0.015 * c[4], 0.015 * c[5]], rtol=1e-15)
        if rotation == "free":
            want = Rotation.from_rotvec([1.2 * c[6], 1.2 * c[7], 1.2 * c[8]])
        elif rotation == "roll":
            want = Rotation.from_rotvec(1.2 * c[6] * np.array([1.0, -2.0, 2.0]) / 3.0)
        else:
            want = Rotation.identity()
        np.testing.assert_allclose(omega[i], want.as_rotvec(), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(rotation_matrix(omega[i]), want.as_matrix(), atol=1e-14)
        one = space.decode(u)
        for a, b in ((one.sigma, sigma[i]), (one.dp, dp[i]), (one.omega, omega[i])):
            np.testing.assert_array_equal(a, b)
    assert (np.abs(U) > 1).any()  # the clip was exercised
    if rotation == "roll":  # the angle's sign kept: a turn both ways about the axis
        np.testing.assert_allclose(
            np.abs(omega @ np.array([1.0, -2.0, 2.0]) / 3.0),
            np.linalg.norm(omega, axis=1),
            rtol=1e-12,
        )


def test_read_candidates_refuses_a_generation_stored_twice(generations, tmp_path):
    """A directory holding restart 1's generation 0 twice (an old per-generation file and a
    round file: two runs mixed) is refused by read_candidates as by Stored (the resume)."""
    import re

    from synergrasp.errors import InputError
    from synergrasp.plan.store import Stored

    (tmp_path / "candidates").mkdir()
    write_generation(tmp_path, 1, 0, generations[0][1])
    assert len(read_candidates(tmp_path)) == len(generations[0][1])
    with GenerationWriter(tmp_path) as writer:
        writer.submit(1, 0, generations[0][1])
    msg = (
        f"{tmp_path / 'candidates'}: restart 1 generation 0 is stored twice "
        "(gen-001-00000.parquet, round-001-00000.parquet); keep the files of one run only"
    )
    for read in (Stored, read_candidates):
        with pytest.raises(InputError, match=re.escape(msg)):
            read(tmp_path)
