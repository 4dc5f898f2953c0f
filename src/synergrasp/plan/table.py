"""A generation's candidate table built column by column: NumPy arrays straight to pyarrow.

:func:`generation_table` is ``store.table_of(store.rows_of(...))`` without the rows: the
decoded values of the whole generation at once (:meth:`~.space.SearchSpace.decode_many`),
each list column one flat float64 buffer with its offsets, the scalar columns one array
each, instead of a dict per candidate and a Python list per list cell that pyarrow then
converts back (``tests/test_plan_store.py``: the same table, value for value and type for
type); :func:`round_table` builds a round's generations as one table. Its :func:`summary`
(the statuses and the accepted candidates' ranking columns, for :class:`~.store.Tally`)
takes the same values from the evaluations.
"""

from __future__ import annotations

import numpy as np

from .store import _schema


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
    return round_table([list(evaluations)], problem, method, [(restart, generation)])


def round_table(generations, problem, method: str, keys):
    """The tables of a round's generations (a list of lists of evaluations, their (restart,
    generation) ``keys``) as one table, generation after generation, each in index order:
    pyarrow's per-array cost (some µs a column) paid once a round, not once a generation."""
    import pyarrow as pa

    evs = [ev for gen in generations for ev in gen]
    m = len(evs)
    sizes = [len(gen) for gen in generations]
    U = np.array([ev.u for ev in evs], float).reshape(m, problem.space.dim)
    sigma, dp, omega = problem.space.decode_many(U)

    def f64(name):
        return pa.array(np.array([float(getattr(ev, name)) for ev in evs], float))

    def i64(values):
        return pa.array(np.asarray(values, np.int64))

    cols = {
        "method": pa.array([method] * m, pa.string()),
        "restart": i64(np.repeat([r for r, _ in keys], sizes)),
        "generation": i64(np.repeat([g for _, g in keys], sizes)),
        "index": i64(np.concatenate([np.arange(n) for n in sizes]) if m else []),
        "u": _matrix(U, pa),
        "sigma": _matrix(sigma, pa),
        "dp": _matrix(dp, pa),
        "omega": _matrix(omega, pa),
        "status": pa.array([ev.status for ev in evs], pa.string()),
        "reason": pa.array([ev.reason for ev in evs], pa.string()),
        "quality": f64("quality"),
        "loss": f64("loss"),
        "n_contacts": i64([len(ev.contacts) for ev in evs]),
        "contacts": pa.array([_contacts(ev) for ev in evs], pa.string()),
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


def _contacts(ev) -> str:
    return " ".join(f"{c.finger}{c.link}" for c in ev.contacts)


def summary(evaluations, restart: int, generation: int) -> tuple[list[str], list[dict]]:
    """:func:`~.store.summary` of one generation's evaluations: the statuses and the
    accepted (``"ok"``) candidates' :data:`~.store.RANK_COLUMNS` (the table's values)."""
    ok = [
        {
            "restart": restart,
            "generation": generation,
            "index": i,
            "u": ev.u.tolist(),
            "quality": float(ev.quality),
            "loss": float(ev.loss),
            "contacts": _contacts(ev),
        }
        for i, ev in enumerate(evaluations)
        if ev.status == "ok"
    ]
    return [ev.status for ev in evaluations], ok
