"""One chunk of a sweep: decode its problems, build the bases in batches, solve, tabulate.

A problem is one point of the product of the sweep's axes (:attr:`Sweep.axes`, subsets fastest).
Problems sharing the object offset and stiffness share ``G``, ``J``, ``K`` and ``F``; their
subsets' bases come from :func:`~synergrasp.forces.batch.bases.subset_bases`, force closure (once per
subset and ``mu``) and the force optimisation (per ``f_min``, ``f_max`` and cost) from
:mod:`synergrasp.forces.batch.solve`. A chunk's result depends only on the sweep and the chunk number,
so a chunk computed twice, anywhere, gives the same table.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pyarrow as pa

from ..errors import SynergraspWarning
from ..forces.batch.bases import shared_model, subset_bases
from ..forces.batch.ipm import available_cpus, set_num_threads
from ..forces.batch.solve import batched_force_closure, batched_gfo
from ..forces.optimize import Cost
from ..io.sweep_file import Sweep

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


_MODEL_CACHE: dict = {}


def _model(sweep: Sweep, i_off: int, i_stru: int, i_ss: int):
    key = (sweep.digest, i_off, i_stru, i_ss)
    if key not in _MODEL_CACHE:
        g = sweep.grasp
        with warnings.catch_warnings():  # load_sweep checked the axes' values once
            warnings.simplefilter("ignore", SynergraspWarning)
            grasp = dataclasses.replace(
                g,
                p_PE=g.p_PE + np.array(sweep.offsets[i_off]),
                k_stru=sweep.k_stru[i_stru],
                k_ss=sweep.k_ss[i_ss],
            )
        if len(_MODEL_CACHE) > 64:
            _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = (grasp, shared_model(grasp.G, grasp.J, grasp.K))
    return _MODEL_CACHE[key]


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
    for key in np.unique(model_key, axis=0):
        in_model = np.nonzero(np.all(model_key == key, axis=1))[0]
        grasp, model = _model(sweep, *map(int, key))
        sub_ids = np.unique(ix["subset"][in_model])
        subsets = [sweep.subsets[i] for i in sub_ids]
        E, e_s = subset_bases(model, grasp.S_full, subsets)
        pos = {int(s): j for j, s in enumerate(sub_ids)}
        f0 = model.G_KR @ grasp.w_E
        for i_mu in np.unique(ix["mu"][in_model]):
            rows_mu = in_model[ix["mu"][in_model] == i_mu]
            mu = sweep.mu[i_mu]
            # force closure: once per subset of this (model, mu)
            need = np.unique(ix["subset"][rows_mu])
            sel = [pos[int(s)] for s in need]
            cl = batched_force_closure(
                [E[j] for j in sel], grasp.contact_types, mu, grasp.mu_t, model.rank_G
            )
            cl_at = {int(s): j for j, s in enumerate(need)}
            for i_lo, i_hi, i_cost in sorted(
                {
                    (int(a), int(b), int(k))
                    for a, b, k in zip(
                        ix["f_min"][rows_mu], ix["f_max"][rows_mu], ix["cost"][rows_mu], strict=True
                    )
                }
            ):
                rows = rows_mu[
                    (ix["f_min"][rows_mu] == i_lo)
                    & (ix["f_max"][rows_mu] == i_hi)
                    & (ix["cost"][rows_mu] == i_cost)
                ]
                subs = ix["subset"][rows]
                jj = [cl_at[int(s)] for s in subs]
                sub_cl = dataclasses.replace(
                    cl, **{f.name: getattr(cl, f.name)[jj] for f in dataclasses.fields(cl)}
                )
                cost = Cost.parse(sweep.costs[i_cost])
                res = batched_gfo(
                    [E[pos[int(s)]] for s in subs],
                    grasp.contact_types,
                    mu,
                    grasp.mu_t,
                    model.rank_G,
                    cost,
                    f0,
                    sweep.f_min[i_lo],
                    sweep.f_max[i_hi],
                    model.J,
                    [grasp.S_full[:, list(sweep.subsets[int(s)])] for s in subs]
                    if cost is Cost.ETA2
                    else None,
                    sub_cl,
                    tau_max=grasp.tau_max,
                )
                cols["rank_G"][rows] = model.rank_G
                cols["e_s"][rows] = e_s[[pos[int(s)] for s in subs]]
                cols["closure"][rows] = sub_cl.status
                cols["margin"][rows] = sub_cl.margin
                cols["closure_solver"][rows] = sub_cl.solver
                cols["gfo"][rows] = res.status
                cols["value"][rows] = res.value
                cols["gfo_solver"][rows] = res.solver
                cols["closure_fallback"][rows] = sub_cl.fallback
                cols["gfo_fallback"][rows] = res.fallback
                forces[rows] = res.f
    ids, inv = np.unique(ix["subset"], return_inverse=True)
    names = np.array([",".join(str(i + 1) for i in sweep.subsets[s]) for s in ids], dtype=object)
    sizes = np.array([len(sweep.subsets[s]) for s in ids], dtype=np.int16)
    off = np.array(sweep.offsets)[ix["offset"]]
    has_f = ~np.isnan(forces[:, 0])
    f_col = pa.FixedSizeListArray.from_arrays(
        pa.array(np.where(has_f[:, None], forces, 0.0).ravel()), c, mask=pa.array(~has_f)
    )
    data = {
        "problem": pa.array(problems),
        "chunk": pa.array(np.full(B, chunk, np.int32)),
        "subset": pa.array(names[inv]),
        "s": pa.array(sizes[inv]),
        "offset_x": pa.array(off[:, 0]),
        "offset_y": pa.array(off[:, 1]),
        "offset_z": pa.array(off[:, 2]),
        "k_stru": pa.array(np.array(sweep.k_stru)[ix["k_stru"]]),
        "k_ss": pa.array(np.array(sweep.k_ss)[ix["k_ss"]]),
        "mu": pa.array(np.array(sweep.mu)[ix["mu"]]),
        "f_min": pa.array(np.array(sweep.f_min)[ix["f_min"]]),
        "f_max": pa.array(np.array(sweep.f_max)[ix["f_max"]]),
        "cost": pa.array(np.array(sweep.costs, dtype=object)[ix["cost"]]),
        "rank_G": pa.array(cols["rank_G"]),
        "e_s": pa.array(cols["e_s"]),
        "closure": pa.array(cols["closure"]),
        "margin": pa.array(cols["margin"], from_pandas=True),
        "closure_solver": pa.array(cols["closure_solver"]),
        "gfo": pa.array(cols["gfo"]),
        "value": pa.array(cols["value"], from_pandas=True),
        "gfo_solver": pa.array(cols["gfo_solver"]),
        "f": f_col,
        "closure_fallback": pa.array(cols["closure_fallback"], pa.string()),
        "gfo_fallback": pa.array(cols["gfo_fallback"], pa.string()),
    }
    return pa.table(data)
