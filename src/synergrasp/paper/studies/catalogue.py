"""Every numerical study of the paper's Section 5, as functions returning tidy DataFrames.

Each function takes a :class:`~synergrasp.model.grasp.Grasp` (a case-study layout, see
:mod:`synergrasp.paper.layouts`) and returns one :class:`pandas.DataFrame`, one row per solved
problem, with the study's axes as columns (``variant``, ``order``, ``s``, ...) and the results
(statuses and values) beside them. Values a problem does not have (an optimum of a grasp that is
not force-closure, V where no strictly feasible force exists) are NaN, with the ``status``
column saying why. Units: N, N·m, rad, m.

Studies (paper Sections 5.3-5.4):

1. :func:`order_sweep` - synergies engaged in order S1..S15 (and reversed, S15..S1) for each
   GFO cost, at the nominal and the varied stiffness (Figs. 5, 7, 8, 14, 16, 17);
2. :func:`centre_sweep` - the object centre moved +-5 mm along x, y, z (Figs. 6, 15);
3. :func:`single_synergy_study` - one synergy at a time: which are force-closure;
4. :func:`subset_study` / :func:`subset_summary` - every subset of a pool of synergies, of the
   given sizes (S5..S15, sizes 1-6; or all 15, every size);
5. :func:`barrier_sweep` - V against the number of synergies for parameter sets of
   (mu, f_min, f_max, eps) and centre offsets (Figs. 9, 11, 12, 13, 18, 19).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np
import pandas as pd

from ...forces.closure import ClosureStatus
from ...forces.optimize import GFOStatus, palm_forces
from ...model.grasp import Grasp
from ..engine import COSTS, CaseModel, synergy_label

FORCE_CLOSURE = ClosureStatus.FORCE_CLOSURE.value

#: Stiffness variants the paper plots (Figs. 5, 7, 8, 14, 16, 17), SI units.
STIFFNESS_VARIANTS: dict[str, dict[str, float]] = {
    "nominal": {},
    "k_ss = 25 N·mm/rad": {"k_ss": 0.025},
    "k_ss = 50 N·mm/rad": {"k_ss": 0.05},
    "k_stru = 5 N/mm": {"k_stru": 5000.0},
    "k_stru = 10 N/mm": {"k_stru": 10000.0},
}

#: Centre displacement of the sensitivity studies (m).
CENTRE_OFFSET = 0.005

#: The barrier study's nominal constraints (paper Section 5.3): mu, f_min (N), f_max (N).
BARRIER_NOMINAL = {"mu": 0.5, "f_min": 1.0, "f_max": 30.0}
#: eps (N) of the barrier function (41) unless varied.
EPS_NOMINAL = 1e-5


def centre_offsets(d: float = CENTRE_OFFSET) -> dict[str, np.ndarray]:
    """``{"nominal": 0, "x+5 mm": (d, 0, 0), "x-5 mm": ..., ...}`` (m)."""
    out = {"nominal": np.zeros(3)}
    for axis, name in enumerate("xyz"):
        for sign in (+1, -1):
            v = np.zeros(3)
            v[axis] = sign * d
            out[f"{name}{'+' if sign > 0 else '-'}{d * 1e3:g} mm"] = v
    return out


def engagement(order: str, n: int = 15, s: int | None = None) -> list[list[int]]:
    """The synergy subsets of an ordered engagement: "forward" S1, S1-S2, ...; "reverse" S15,
    S15-S14, ...; up to ``s`` synergies (all by default)."""
    seq = list(range(1, n + 1)) if order == "forward" else list(range(n, 0, -1))
    return [seq[:k] for k in range(1, (s or n) + 1)]


def _frame(rows: Iterable[dict], **const) -> pd.DataFrame:
    df = pd.DataFrame(list(rows))
    for k, v in reversed(list(const.items())):
        df.insert(0, k, v)
    return df


def order_sweep(
    grasp: Grasp,
    costs: Sequence[str] = COSTS,
    variants: dict[str, dict] | None = None,
    orders: Sequence[str] = ("forward", "reverse"),
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Study 1: synergies engaged in order, for each cost and stiffness variant.

    Columns: ``layout, variant, k_ss (N·m/rad), k_stru (N/m), order, s, synergies, e_s,
    closure, margin, cost, status, value, f_norm2, f_norm_inf, f_n_min``.
    """
    variants = STIFFNESS_VARIANTS if variants is None else variants
    rows = []
    n = grasp.S_full.shape[1]
    for label, change in variants.items():
        case = CaseModel.of(grasp, **change)
        for order in orders:
            for subset in engagement(order, n):
                for r in case.evaluate(subset, costs):
                    rows.append(
                        {
                            "variant": label,
                            "k_ss": case.grasp.k_ss,
                            "k_stru": case.grasp.k_stru,
                            "order": order,
                            **r,
                        }
                    )
                if progress:
                    progress(1)
    return _frame(rows, layout=grasp.name)


def centre_sweep(
    grasp: Grasp,
    costs: Sequence[str] = ("f2", "finf"),
    offset: float = CENTRE_OFFSET,
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Study 2: synergies engaged in order S1..S15 with the object centre moved +-``offset``
    (m) along x, y, z of the palm frame; contacts re-placed by the nearest-point rule.

    Columns: ``layout, variant, dx, dy, dz (m), s, synergies, e_s, closure, margin, cost,
    status, value, ...`` (as :func:`order_sweep`)."""
    rows = []
    n = grasp.S_full.shape[1]
    for label, d in centre_offsets(offset).items():
        case = CaseModel.of(grasp, p_PE=grasp.p_PE + d)
        for subset in engagement("forward", n):
            for r in case.evaluate(subset, costs):
                rows.append({"variant": label, "dx": d[0], "dy": d[1], "dz": d[2], **r})
            if progress:
                progress(1)
    return _frame(rows, layout=grasp.name)


def single_synergy_study(grasp: Grasp, costs: Sequence[str] = ("f2",)) -> pd.DataFrame:
    """Study 3: each synergy alone; columns ``layout, synergy (1-based), s, synergies, e_s,
    closure, margin, cost, status, value, ...``."""
    case = CaseModel.of(grasp)
    rows = []
    for i in range(1, grasp.S_full.shape[1] + 1):
        for r in case.evaluate([i], costs):
            rows.append({"synergy": i, **r})
    return _frame(rows, layout=grasp.name)


def subsets(pool: Sequence[int], sizes: Iterable[int]) -> Iterable[tuple[int, ...]]:
    """Every subset of ``pool`` of each size in ``sizes``, in lexicographic order."""
    for k in sizes:
        yield from itertools.combinations(pool, k)


def subset_study(
    grasp: Grasp,
    pool: Sequence[int],
    sizes: Iterable[int],
    costs: Sequence[str] = ("f2",),
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Study 4: every subset of the synergies ``pool`` (1-based) of each size in ``sizes``.

    Force closure for each, and the optimal costs of the force-closure ones. Columns as
    :meth:`CaseModel.evaluate` plus ``size``: ``layout, size, synergies, s, e_s, closure, margin,
    cost, status, value, f_norm2, f_norm_inf, f_n_min``. Solved on the batched path
    (:mod:`synergrasp.forces.batch`: stacked subset bases, certified batched programs, the Clarabel path
    for any instance the batch cannot certify), which gives the single-problem path's statuses and
    optima (to 1e-6) at a fraction of its time.
    """
    from ...forces.batch import batched_force_closure, batched_gfo, shared_model, subset_bases

    case = CaseModel.of(grasp)
    g = case.grasp
    subs = list(subsets(pool, sizes))
    if not subs:
        return _frame([], layout=grasp.name)
    model = shared_model(case.G, case.J, case.K)
    E_list, e_s = subset_bases(model, g.S_full, [[i - 1 for i in sub] for sub in subs])
    cl = batched_force_closure(E_list, g.contact_types, g.mu, g.mu_t, model.rank_G)
    fc = np.nonzero(cl.status == ClosureStatus.FORCE_CLOSURE.value)[0]
    f0 = model.G_KR @ g.w_E
    results = {}
    for cost in costs:
        S_list = [g.S_full[:, [i - 1 for i in subs[j]]] for j in fc]
        results[cost] = batched_gfo(
            [E_list[j] for j in fc],
            g.contact_types,
            g.mu,
            g.mu_t,
            model.rank_G,
            cost,
            f0,
            g.f_min,
            g.f_max,
            J=case.J,
            S_list=S_list,
        )
    pos = {int(j): r for r, j in enumerate(fc)}
    normal = case.cones.normal
    rows = []
    for j, sub in enumerate(subs):
        base = {
            "size": len(sub),
            "synergies": synergy_label(sub),
            "s": len(sub),
            "e_s": int(e_s[j]),
            "closure": cl.status[j],
            "margin": float(cl.margin[j]),
        }
        if not costs:
            rows.append({**base, "cost": "", "status": cl.status[j], "value": math.nan})
        for cost in costs:
            r = pos.get(j)
            f = None if r is None else results[cost].f[r]
            ok = f is not None and np.all(np.isfinite(f))
            rows.append(
                {
                    **base,
                    "cost": cost,
                    "status": GFOStatus.NOT_FORCE_CLOSURE.value
                    if r is None
                    else results[cost].status[r],
                    "value": math.nan if r is None else float(results[cost].value[r]),
                    "f_norm2": float(np.linalg.norm(f)) if ok and f is not None else math.nan,
                    "f_norm_inf": float(np.max(np.abs(f))) if ok and f is not None else math.nan,
                    "f_n_min": float(f[normal].min()) if ok and f is not None else math.nan,
                }
            )
    if progress:
        progress(len(subs))
    return _frame(rows, layout=grasp.name)


#: Optimal costs within this relative distance of the least count as ties for "best".
BEST_TIE_RTOL = 1e-6


def subset_summary(df: pd.DataFrame, cost: str = "f2") -> pd.DataFrame:
    """Per subset size: how many subsets, how many force-closure, their fraction, the mean and
    (sample, ddof = 1) variance of the optimal cost over the force-closure ones, the best subset
    (least cost; among ties within :data:`BEST_TIE_RTOL`, the first in enumeration order) and
    its cost. Columns: ``size, n_subsets, n_force_closure, fraction, mean, variance, best,
    best_value``."""
    d = df[df["cost"] == cost]
    out = []
    for size, g in d.groupby("size", sort=True):
        fc = g[g["closure"] == FORCE_CLOSURE]
        best = None
        if len(fc):  # ties (a plateau) go to the first subset in enumeration order
            near = fc[fc["value"] <= fc["value"].min() * (1 + BEST_TIE_RTOL)]
            best = near.iloc[0]
        out.append(
            {
                "size": int(size),  # pyright: ignore[reportArgumentType]  # pandas-stubs: group keys are Scalar
                "n_subsets": len(g),
                "n_force_closure": len(fc),
                "fraction": len(fc) / len(g),
                "mean": float(fc["value"].mean()) if len(fc) else math.nan,
                "variance": float(fc["value"].var(ddof=1)) if len(fc) > 1 else math.nan,
                "best": "" if best is None else best["synergies"],
                "best_value": math.nan if best is None else float(best["value"]),
            }
        )
    return pd.DataFrame(out)


def barrier_sweep(
    grasp: Grasp,
    settings: Sequence[dict],
    s_max: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Study 5: V minimised for S1..S_s, s = 1..s_max, for each parameter set.

    ``settings``: dicts with ``group`` (which sensitivity), ``label``, and optionally ``mu``,
    ``f_min``, ``f_max`` (N), ``eps`` (N), ``offset`` (3,) m (centre displacement); missing
    entries take :data:`BARRIER_NOMINAL` and :data:`EPS_NOMINAL`. Columns: ``layout, group,
    label, mu, f_min, f_max, eps, dx, dy, dz``, then the row of :meth:`CaseModel.barrier`.
    """
    n = grasp.S_full.shape[1]
    rows = []
    cases: dict[tuple, CaseModel] = {}
    for st in settings:
        p = {**BARRIER_NOMINAL, "eps": EPS_NOMINAL, **st}
        off = np.asarray(p.get("offset", np.zeros(3)), dtype=float)
        key = tuple(off)
        if key not in cases:
            cases[key] = (
                CaseModel.of(grasp, p_PE=grasp.p_PE + off) if off.any() else CaseModel.of(grasp)
            )
        case = cases[key]
        for subset in engagement("forward", n, s_max):
            row, _ = case.barrier(subset, p["mu"], p["f_min"], p["f_max"], p["eps"])
            rows.append(
                {
                    "group": p["group"],
                    "label": p["label"],
                    "mu": p["mu"],
                    "f_min": p["f_min"],
                    "f_max": p["f_max"],
                    "eps": p["eps"],
                    "dx": off[0],
                    "dy": off[1],
                    "dz": off[2],
                    **row,
                }
            )
            if progress:
                progress(1)
    return _frame(rows, layout=grasp.name)


def contact_force_picture(
    grasp: Grasp, s_values: Sequence[int] = (1, 3), params: dict | None = None
) -> pd.DataFrame:
    """The V-optimal contact forces with S1..S_s engaged, in the palm frame (paper Fig. 10).

    One row per (s, contact): ``layout, s, status, contact (1-based), finger, link``, the
    contact point ``p_x, p_y, p_z`` (m), the unit normal ``n_x, n_y, n_z`` (into the object) and
    the force ``f_x, f_y, f_z`` (N, NaN without a strictly feasible force), all in P.
    """
    p = {**BARRIER_NOMINAL, "eps": EPS_NOMINAL, **(params or {})}
    case = CaseModel.of(grasp)
    contacts = case.grasp.resolved_contacts
    rows = []
    for s in s_values:
        _, res = case.barrier(list(range(1, s + 1)), p["mu"], p["f_min"], p["f_max"], p["eps"])
        f_P = (  # each contact's force in P: R_PC (t1, t2, n components)
            np.full((len(contacts), 3), math.nan)
            if res.f is None
            else palm_forces(contacts, res.f)[0]
        )
        for i, c in enumerate(contacts):
            rows.append(
                {
                    "s": s,
                    "status": res.status.value,
                    "contact": i + 1,
                    "finger": c.finger,
                    "link": c.link,
                    "p_x": c.p_PC[0],
                    "p_y": c.p_PC[1],
                    "p_z": c.p_PC[2],
                    "n_x": c.normal[0],
                    "n_y": c.normal[1],
                    "n_z": c.normal[2],
                    "f_x": f_P[i, 0],
                    "f_y": f_P[i, 1],
                    "f_z": f_P[i, 2],
                }
            )
    return _frame(rows, layout=grasp.name)


def barrier_settings(layout: str, quick: bool = False) -> list[dict]:
    """The parameter sets of the barrier studies (paper Figs. 9, 11, 12, 13 for the cherry;
    18, 19 for the ashtray). Where the paper's values are only in figure legends we choose a
    range around its nominal values, and say so in the report."""
    out = [{"group": "nominal", "label": "mu = 0.5, f_min = 1 N, f_max = 30 N"}]
    if layout == "ashtray":
        mus, base = (1.0, 0.8, 0.6, 0.4), {"f_min": 5.0, "f_max": 30.0}
        # paper Fig. 18b-c print mu = 0.1, likely a typo for 1.0: we use 1.0
        fmin_base, fmax_base = {"mu": 1.0, "f_max": 30.0}, {"mu": 1.0, "f_min": 5.0}
    else:
        mus, base = (0.3, 0.4, 0.5, 0.7, 1.0), {}
        fmin_base, fmax_base = {}, {}
    out += [{"group": "mu", "label": f"mu = {m:g}", "mu": m, **base} for m in mus]
    out += [
        {"group": "f_min", "label": f"f_min = {v:g} N", "f_min": v, **fmin_base}
        for v in (1.0, 2.0, 5.0, 10.0)
    ]
    out += [
        {"group": "f_max", "label": f"f_max = {v:g} N", "f_max": v, **fmax_base}
        for v in (15.0, 20.0, 30.0, 50.0)
    ]
    eps_values = (1e-3, 1e-5, 1e-7) if quick else (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
    out += [{"group": "eps", "label": f"eps = {e:g} N", "eps": e} for e in eps_values]
    out += [
        {"group": "centre", "label": label, "offset": off}
        for label, off in centre_offsets().items()
        if label != "nominal"
    ]
    return out


__all__ = [
    "BARRIER_NOMINAL",
    "CENTRE_OFFSET",
    "EPS_NOMINAL",
    "STIFFNESS_VARIANTS",
    "barrier_settings",
    "barrier_sweep",
    "centre_offsets",
    "centre_sweep",
    "contact_force_picture",
    "engagement",
    "order_sweep",
    "single_synergy_study",
    "subset_study",
    "subset_summary",
    "subsets",
    "synergy_label",
]
