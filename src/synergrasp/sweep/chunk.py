"""One chunk of a sweep: decode its problems, build the models and bases, solve, tabulate.

A problem is one point of the product of the sweep's axes (:attr:`Sweep.axes`, subsets fastest).
Problems sharing the object offset and stiffness share ``G``, ``J``, ``K`` and ``F``
(:func:`~synergrasp.sweep.models.sweep_models`, the one place models are built); their subsets'
bases come from :func:`~synergrasp.forces.batch.bases.subset_bases`. Force closure (once per
model, ``mu`` and subset) and the force optimisation (per cost) of the whole chunk are each one
call of :mod:`synergrasp.forces.batch.solve` over blocks of problems
(:class:`~synergrasp.forces.batch.instances.BlockInstances`): problems of every model, ``mu`` and
limits are batched together whenever their cone programs share a layout, so a grid of object
offsets is solved in a few batches, not one per offset. A chunk's result depends only on the
sweep and the chunk number, so a chunk computed twice, anywhere, gives the same table.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pyarrow as pa

from ..forces.batch.bases import model_subset_bases
from ..forces.batch.instances import BlockInstances, SharedInstances
from ..forces.batch.ipm import available_cpus, set_num_threads
from ..forces.batch.solve import BatchClosure, solve_closure_batch, solve_gfo_batch
from ..forces.cones import contact_cones
from ..forces.optimize import Cost
from ..forces.problem import ForceProblem
from ..io.sweep_file import Sweep
from . import arrow as A
from .models import sweep_models

#: Columns of a sweep's result table, with their meaning (units) for the docs.
COLUMNS = {
    "problem": "problem number in the sweep (0-based)",
    "chunk": "chunk number",
    "subset": "engaged synergies, 1-based, comma-separated",
    "s": "number of engaged synergies",
    "offset_x": "object-centre offset x (m, palm frame)",
    "offset_y": "object-centre offset y (m)",
    "offset_z": "object-centre offset z (m)",
    "k_stru": "contact stiffness (N/m)",
    "k_ss": "joint stiffness (N·m/rad)",
    "mu": "friction coefficient",
    "f_min": "least normal force (N)",
    "f_max": "largest contact force (N; inf: none)",
    "cost": "GFO cost: f2, finf, tau2, eta2",
    "rank_G": "rank of G",
    "e_s": "dimension of the active internal forces",
    "closure": "force_closure | not_force_closure | solver_failure",
    "margin": "margin t* of the closure program (fraction of sum f_n; null without a solve)",
    "closure_solver": "none | batched | clarabel",
    "gfo": "optimal | inaccurate | infeasible | not_force_closure | solver_failure",
    "value": "optimal cost (N, or N·m for tau2/eta2; null without a solution)",
    "gfo_solver": "none | batched | clarabel",
    "f": "optimal contact forces (c values, N, contact frames; null without a solution)",
    "closure_fallback": "why the Clarabel path decided the closure (null where it did not)",
    "gfo_fallback": "why the Clarabel path solved the GFO (null where it did not)",
}


def decode(sweep: Sweep, problems: np.ndarray) -> dict[str, np.ndarray]:
    """Axis indices (one array per axis) of problem numbers ``problems`` (mixed radix)."""
    out, rest = {}, np.asarray(problems, dtype=np.int64)
    for name, values in reversed(sweep.axes):
        out[name] = rest % len(values)
        rest = rest // len(values)
    return out


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(a, axis=0, return_inverse=True)`` of a nonnegative int array ``a`` (B, k):
    the rows are read as mixed-radix integers (one sort of a 1-d array instead of a sort of
    row records; the same lexicographic order)."""
    a = np.asarray(a, dtype=np.int64)
    radix = a.max(axis=0) + 1 if a.size else np.ones(a.shape[1], dtype=np.int64)
    if float(np.prod(radix.astype(float))) >= 2.0**62:  # would overflow: the general path
        rows, inv = np.unique(a, axis=0, return_inverse=True)
        return rows, inv.reshape(-1)
    code = np.zeros(a.shape[0], dtype=np.int64)
    for j in range(a.shape[1]):
        code = code * radix[j] + a[:, j]
    _, first, inv = np.unique(code, return_index=True, return_inverse=True)
    return a[first], inv.reshape(-1)


class _Bases:
    """The bases of a chunk's (model, subset) pairs: ``E`` list, ``e_s`` (P,), looked up by
    the pairs' codes ``model * n_subsets + subset`` (sorted)."""

    def __init__(self, pairs: np.ndarray, E, e_s, n_subsets: int):
        self.E, self.e_s, self.n = E, np.asarray(e_s), n_subsets
        self.codes = pairs[:, 0].astype(np.int64) * n_subsets + pairs[:, 1]

    def at(self, m, s) -> np.ndarray:
        """Pair numbers of models ``m`` and subsets ``s`` (arrays or numbers)."""
        return np.searchsorted(self.codes, np.asarray(m, dtype=np.int64) * self.n + s)


def _take(cl: BatchClosure, at: np.ndarray) -> BatchClosure:
    """The closure results of instances ``at`` (in that order)."""
    return dataclasses.replace(
        cl, **{f.name: getattr(cl, f.name)[at] for f in dataclasses.fields(cl)}
    )


def _blocks(sweep: Sweep, models, bases, keys: np.ndarray, cost: Cost | None = None) -> list:
    """One :class:`SharedInstances` block per run of equal leading columns of ``keys`` —
    rows ``(model, mu, subset)`` (closure) or ``(model, mu, f_min, f_max, subset)`` (GFO,
    ``cost``), sorted — holding the bases of its rows' subsets."""
    lead = keys[:, :-1]
    cut = np.flatnonzero(np.any(np.diff(lead, axis=0) != 0, axis=1)) + 1
    out = []
    for part in np.split(np.arange(keys.shape[0]), cut):
        m, i_mu = int(lead[part[0], 0]), int(lead[part[0], 1])
        grasp, model = models[m]
        lo, hi = (
            (sweep.f_min[int(lead[part[0], 2])], sweep.f_max[int(lead[part[0], 3])])
            if cost is not None
            else (0.1, math.inf)
        )
        # the template's parts were validated where they came from (grasp file, sweep axes)
        c = model.J.shape[0]
        t = ForceProblem(
            contact_cones(grasp.contact_types, sweep.mu[i_mu], grasp.mu_t),
            np.zeros((c, 0)),
            model.rank_G,
            model.G_KR @ grasp.w_E,
            lo,
            hi,
            model.J if cost is not None else None,
            None,
            grasp.tau_max if cost is not None else None,
        )
        subs = keys[part, -1]
        E = [bases.E[j] for j in bases.at(m, subs).tolist()]
        S = (
            [grasp.S_full[:, list(sweep.subsets[int(s)])] for s in subs]
            if cost is Cost.ETA2
            else None
        )
        out.append(SharedInstances(t, E, None, S, cost or Cost.F2))
    return out


def run_chunk(sweep: Sweep, chunk: int, threads: int | None = None) -> pa.Table:
    """The result table of chunk ``chunk`` of ``sweep`` (columns :data:`COLUMNS`); ``threads``:
    the compiled method's threads (:func:`~synergrasp.forces.batch.ipm.set_num_threads`, at
    most the CPUs; 1 on a Dask worker, whose processes already fill the CPUs)."""
    if threads is not None:
        set_num_threads(max(1, min(int(threads), available_cpus())))
    bounds = sweep.chunk_bounds()
    problems = np.arange(bounds[chunk], bounds[chunk + 1], dtype=np.int64)
    ix = decode(sweep, problems)
    B = problems.size
    g = sweep.grasp
    c = g.c
    cols = {
        "rank_G": np.zeros(B, np.int16),
        "e_s": np.zeros(B, np.int16),
        "closure": np.empty(B, object),
        "margin": np.full(B, np.nan),
        "closure_solver": np.empty(B, object),
        "gfo": np.empty(B, object),
        "value": np.full(B, np.nan),
        "gfo_solver": np.empty(B, object),
        "closure_fallback": np.full(B, None, object),
        "gfo_fallback": np.full(B, None, object),
    }
    forces = np.full((B, c), np.nan)
    model_key = np.stack([ix["offset"], ix["k_stru"], ix["k_ss"]], axis=1)
    keys, m_of = unique_rows(model_key)
    models = sweep_models(sweep, keys)
    # the bases of every (model, subset) the chunk needs: stacked SVDs across the models
    pairs = unique_rows(np.stack([m_of, ix["subset"]], axis=1))[0]
    E, e_s = model_subset_bases(
        [model for _, model in models],
        sweep.grasp.S_full,
        pairs[:, 0],
        [sweep.subsets[s] for s in pairs[:, 1].tolist()],
    )
    bases = _Bases(pairs, E, e_s, len(sweep.subsets))
    # force closure: one instance per (model, mu, subset), all in one batched solve
    cl_key = np.stack([m_of, ix["mu"], ix["subset"]], axis=1)
    cl_keys, cl_of = unique_rows(cl_key)
    cl = solve_closure_batch(BlockInstances(_blocks(sweep, models, bases, cl_keys)))
    for i_cost, name in enumerate(sweep.costs):
        cost = Cost.parse(name)
        rows = np.nonzero(ix["cost"] == i_cost)[0]
        if rows.size == 0:
            continue
        gk = np.stack([m_of[rows], ix["mu"][rows], ix["f_min"][rows], ix["f_max"][rows]], 1)
        order = np.lexsort((ix["subset"][rows], *gk.T[::-1]))
        rows = rows[order]
        gk = np.concatenate([gk[order], ix["subset"][rows, None]], axis=1)
        blocks = _blocks(sweep, models, bases, gk, cost)
        res = solve_gfo_batch(BlockInstances(blocks, cost), cost, _take(cl, cl_of[rows]))
        cols["gfo"][rows] = res.status
        cols["value"][rows] = res.value
        cols["gfo_solver"][rows] = res.solver
        cols["gfo_fallback"][rows] = res.fallback
        forces[rows] = res.f
    at = cl_of
    cols["rank_G"][:] = np.array([model.rank_G for _, model in models])[m_of]
    cols["e_s"][:] = bases.e_s[bases.at(m_of, ix["subset"])]
    cols["closure"][:] = cl.status[at]
    cols["margin"][:] = cl.margin[at]
    cols["closure_solver"][:] = cl.solver[at]
    cols["closure_fallback"][:] = cl.fallback[at]
    ids, inv = np.unique(ix["subset"], return_inverse=True)
    label = [str(i + 1) for i in range(sweep.grasp.S_full.shape[1])]
    names = [",".join([label[i] for i in sweep.subsets[s]]) for s in ids.tolist()]
    sizes = np.array([len(sweep.subsets[s]) for s in ids.tolist()], dtype=np.int16)
    off = np.array(sweep.offsets)[ix["offset"]]
    has_f = ~np.isnan(forces[:, 0])
    data = {
        "problem": A.numbers(problems),
        "chunk": A.numbers(np.full(B, chunk, np.int32)),
        "subset": A.strings([names[i] for i in inv.tolist()]),
        "s": A.numbers(sizes[inv]),
        "offset_x": A.numbers(off[:, 0]),
        "offset_y": A.numbers(off[:, 1]),
        "offset_z": A.numbers(off[:, 2]),
        "k_stru": A.numbers(np.array(sweep.k_stru, dtype=float)[ix["k_stru"]]),
        "k_ss": A.numbers(np.array(sweep.k_ss, dtype=float)[ix["k_ss"]]),
        "mu": A.numbers(np.array(sweep.mu, dtype=float)[ix["mu"]]),
        "f_min": A.numbers(np.array(sweep.f_min, dtype=float)[ix["f_min"]]),
        "f_max": A.numbers(np.array(sweep.f_max, dtype=float)[ix["f_max"]]),
        "cost": A.strings(np.array(sweep.costs, dtype=object)[ix["cost"]]),
        "rank_G": A.numbers(cols["rank_G"]),
        "e_s": A.numbers(cols["e_s"]),
        "closure": A.strings(cols["closure"]),
        "margin": A.floats(cols["margin"]),
        "closure_solver": A.strings(cols["closure_solver"]),
        "gfo": A.strings(cols["gfo"]),
        "value": A.floats(cols["value"]),
        "gfo_solver": A.strings(cols["gfo_solver"]),
        "f": A.fixed_lists(forces, has_f),
        "closure_fallback": A.strings(cols["closure_fallback"]),
        "gfo_fallback": A.strings(cols["gfo_fallback"]),
    }
    return pa.table(data)
