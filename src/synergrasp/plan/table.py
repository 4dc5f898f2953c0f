"""A generation's candidate table built column by column: NumPy arrays straight to pyarrow.

:func:`generation_table` is ``store.table_of(store.rows_of(...))`` without the rows: the
decoded values of the whole generation at once (:meth:`~.space.SearchSpace.decode_many`),
each list column one flat float64 buffer with its offsets, the scalar columns one array
each, instead of a dict per candidate and a Python list per list cell that pyarrow then
converts back (``tests/test_plan_store.py``: the same table, value for value and type for
type). Its :func:`summary` (the statuses and the accepted candidates' ranking columns, for
:class:`~.store.Tally`) reads the same arrays.
"""

from __future__ import annotations

import numpy as np

from .store import RANK_COLUMNS, _schema


def _lists(blocks: list[np.ndarray | None], pa):
    """A list<double> array of ``blocks`` (each (n_i,) or None: a null)."""
    sizes = np.array([0 if b is None else len(b) for b in blocks], np.int32)
    offsets = np.zeros(len(blocks) + 1, np.int32)
    np.cumsum(sizes, out=offsets[1:])
    present = [b for b in blocks if b is not None]
    values = np.concatenate(present).astype(float) if present else np.zeros(0)
    nulls = np.array([b is None for b in blocks])
    mask = pa.array(nulls) if nulls.any() else None
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(values), mask=mask)


def _matrix(M: np.ndarray, pa):
    """A list<double> array of the rows of ``M`` (m, n)."""
    m, n = M.shape
    offsets = pa.array(np.arange(0, m * n + 1, n, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, pa.array(np.ascontiguousarray(M, float).ravel()))


def generation_table(evaluations, problem, method: str, restart: int, generation: int):
    """The pyarrow table of one generation's :class:`~.evaluate.Evaluation` s, typed by
    :data:`~.store.COLUMNS` (equal to ``table_of(rows_of(...))``)."""
    import pyarrow as pa

    evs = list(evaluations)
    m = len(evs)
    U = np.array([ev.u for ev in evs], float).reshape(m, problem.space.dim)
    sigma, dp, omega = problem.space.decode_many(U)

    def f64(name):
        return pa.array(np.array([float(getattr(ev, name)) for ev in evs], float))

    def i64(values):
        return pa.array(np.array(values, np.int64))

    cols = {
        "method": pa.array([method] * m, pa.string()),
        "restart": i64([restart] * m),
        "generation": i64([generation] * m),
        "index": i64(range(m)),
        "u": _matrix(U, pa),
        "sigma": _matrix(sigma, pa),
        "dp": _matrix(dp, pa),
        "omega": _matrix(omega, pa),
        "status": pa.array([ev.status for ev in evs], pa.string()),
        "reason": pa.array([ev.reason for ev in evs], pa.string()),
        "quality": f64("quality"),
        "loss": f64("loss"),
        "n_contacts": i64([len(ev.contacts) for ev in evs]),
        "contacts": pa.array(
            [" ".join(f"{c.finger}{c.link}" for c in ev.contacts) for ev in evs], pa.string()
        ),
        "touched": pa.array([", ".join(ev.touched) for ev in evs], pa.string()),
        "max_penetration": f64("max_penetration"),
        "margin": f64("margin"),
        "rank_G": i64([int(ev.rank_G) for ev in evs]),
        "e_s": i64([int(ev.e_s) for ev in evs]),
        "posture": _lists([ev.posture for ev in evs], pa),
        "seconds": f64("seconds"),
    }
    schema = _schema()
    return pa.Table.from_arrays([cols[f.name] for f in schema], schema=schema)


def summary(table) -> tuple[list[str], list[dict]]:
    """:func:`~.store.summary` of a generation's table: the statuses and the accepted
    (``"ok"``) rows cut to :data:`~.store.RANK_COLUMNS`."""
    statuses = table.column("status").to_pylist()
    ok = [i for i, s in enumerate(statuses) if s == "ok"]
    if not ok:
        return statuses, []
    return statuses, table.select(list(RANK_COLUMNS)).take(ok).to_pylist()
