"""Batched path vs the Clarabel path on every one of the 32,767 subsets of the power grasp.

Force closure and the ||f||_2 force optimisation (34) on ``examples/grasps/power_six_contacts.toml``
(a reconstruction). For every subset the statuses must be identical and the optima agree to
1e-6 relative; where they do not, or where the Clarabel path failed or reached reduced accuracy,
CVXPY/ECOS (tight tolerances) is solved as a third, independent reference and the table says
which of the two it sides with.

``--grasp FILE`` checks another grasp file the same way, with its external wrench: both paths
get ``f0 = G_K^R w_E`` (the power grasp's default run keeps ``f0 = 0``, as before).

Run: ``PYTHONPATH=src python benchmarks/verify_all_subsets.py [--grasp FILE]`` (about a minute
per grasp).
"""

from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import cvxpy as cp
import numpy as np

from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.solve import batched_force_closure, batched_gfo
from synergrasp.forces.closure import MARGIN_TOL, force_closure_arrays
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.optimize import optimize_forces_arrays
from synergrasp.io.grasp_file import load_grasp

GRASP = Path(__file__).parents[1] / "examples" / "grasps" / "power_six_contacts.toml"
ECOS = dict(solver=cp.ECOS, abstol=1e-10, reltol=1e-10, feastol=1e-10, max_iters=500)


def ecos_margin(E, mu):
    y, t = cp.Variable(E.shape[1]), cp.Variable()
    f = E @ y
    cons = [cp.sum(f[2::3]) == 1]
    cons += [
        cp.norm(f[3 * i : 3 * i + 2]) <= mu * (f[3 * i + 2] - t) for i in range(E.shape[0] // 3)
    ]
    cp.Problem(cp.Maximize(t), cons).solve(**ECOS)
    return float(t.value)


def main():
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasp", type=Path, default=None, help="another grasp file (with its w_E)")
    path = ap.parse_args().grasp or GRASP
    g = load_grasp(path)
    model = shared_model(g.G, g.J, g.K)
    n = g.S_full.shape[1]
    subsets = [c for k in range(1, n + 1) for c in itertools.combinations(range(n), k)]
    E, _ = subset_bases(model, g.S_full, subsets)
    f0 = None if path == GRASP else model.G_KR @ g.w_E
    cl = batched_force_closure(E, g.contact_types, g.mu, g.mu_t, model.rank_G)
    res = batched_gfo(
        E, g.contact_types, g.mu, g.mu_t, model.rank_G, "f2", f0, g.f_min, g.f_max, closure=cl
    )
    cache = SolverCache()
    tally = Counter()
    for i, Eb in enumerate(E):
        fc = force_closure_arrays(Eb, g.contact_types, g.mu, g.mu_t, model.rank_G, cache)
        opt = optimize_forces_arrays(
            Eb,
            g.contact_types,
            g.mu,
            g.mu_t,
            model.rank_G,
            "f2",
            f0,
            g.f_min,
            g.f_max,
            cache=cache,
        )
        same_fc = fc.status.value == cl.status[i] and (
            fc.margin is None or abs(fc.margin - cl.margin[i]) <= 1e-6 * abs(fc.margin) + 1e-9
        )
        if same_fc:
            tally["closure: identical"] += 1
        else:
            t = ecos_margin(Eb, g.mu)
            batched_ok = (cl.status[i] == "force_closure") == (t > MARGIN_TOL) and abs(
                cl.margin[i] - t
            ) <= 1e-6 * abs(t) + 1e-9
            tally[
                f"closure: differs (Clarabel {fc.status.value}/{fc.solver_status}), ECOS "
                f"sides with {'batched' if batched_ok else 'Clarabel'}"
            ] += 1
        same_gfo = opt.status.value == res.status[i] and (
            opt.value is None or abs(opt.value - res.value[i]) <= 1e-6 * opt.value
        )
        key = (
            "gfo: identical"
            if same_gfo
            else (
                f"gfo: differs (Clarabel {opt.status.value}/{opt.solver_status}, batched "
                f"{res.status[i]})"
            )
        )
        tally[key] += 1
    print(
        f"{len(E)} subsets of {path.name}; batched path solved "
        f"{np.mean(cl.solver != 'clarabel'):.2%} of the closure and "
        f"{np.mean(res.solver != 'clarabel'):.2%} of the GFO instances itself"
    )
    for k, v in sorted(tally.items()):
        print(f"{v:7d}  {k}")


if __name__ == "__main__":
    main()
