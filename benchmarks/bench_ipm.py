"""The compiled interior-point method with and without iterative refinement, in one run.

The synergy subsets of the six-contact power grasp (``examples/grasps/power_six_contacts.toml``)
that are force-closure at mu = 0.5 and 0.9 — the instances a sweep hands to the compiled method
(the others are decided by the closure certificates) — the GFO programs (34) of each cost (the
grasp file's f_min = 1 N, f_max = 30 N), stacked by e_s as the batched path builds them, solved by
``solve_cone_batch`` with ``refine=1`` (the default: one refinement step per Newton solve) and
``refine=0`` (the method before the eta2 / mu = 0.9 fix; with it the scaling's safety net
reports NOT_INTERIOR where the compiled code used to divide by zero). Printed per case: wall
time of each (best of ``--repeat``), their ratio, and how many instances end in each status
(every status but ``converged`` goes to the Clarabel path in a sweep). Run:
``PYTHONPATH=src python benchmarks/bench_ipm.py``
"""

from __future__ import annotations

import argparse
import collections
import itertools
import time
from pathlib import Path

import numpy as np

from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.batch.ipm import STATUS_NAMES, solve_cone_batch
from synergrasp.forces.batch.programs import gfo_stack
from synergrasp.forces.batch.solve import batched_force_closure
from synergrasp.forces.cones import contact_cones
from synergrasp.io.grasp_file import load_grasp

GRASP = Path(__file__).parents[1] / "examples" / "grasps" / "power_six_contacts.toml"


def programs(g, model, E, subsets, cost, mu):
    """The stacked GFO programs, one per e_s group (what batched_gfo solves)."""
    cones = contact_cones(g.contact_types, mu, g.mu_t)
    # grouped by e_s and the rows of W (eta2: one per engaged synergy), as batched_gfo does
    rows = [len(subsets[i]) if cost == "eta2" else 0 for i in range(len(E))]
    key = np.array([(Eb.shape[1], r) for Eb, r in zip(E, rows, strict=True)])
    out = []
    for k in np.unique(key, axis=0):
        idx = np.nonzero(np.all(key == k, axis=1))[0]
        Es = np.stack([E[i] for i in idx])
        f0 = np.zeros((idx.size, cones.c))
        if cost == "finf":
            WE = Wf0 = None
        else:
            Ws = []
            for i in idx:
                W = {"f2": np.eye(cones.c), "tau2": model.J.T}.get(cost)
                W = g.S_full[:, list(subsets[i])].T @ model.J.T if W is None else W
                Ws.append(W / np.linalg.norm(W, 2))
            WE = np.stack([W @ Eb for W, Eb in zip(Ws, Es, strict=True)])
            Wf0 = np.zeros(WE.shape[:2])
        out.append(gfo_stack(cones, Es, f0, g.f_min, g.f_max, WE, Wf0))
    return out


def run(progs, refine):
    counts = collections.Counter()
    for p in progs:
        _, _, _, st, _ = solve_cone_batch(p.G, p.h, p.c, p.l, p.q, refine=refine)
        counts.update(STATUS_NAMES[int(s)] for s in st)
    return counts


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    g = load_grasp(GRASP)
    model = shared_model(g.G, g.J, g.K)
    subsets = [t for k in range(1, 16) for t in itertools.combinations(range(15), k)]
    E_all, _ = subset_bases(model, g.S_full, subsets)
    fc = {}
    for mu in (0.5, 0.9):
        cl = batched_force_closure(E_all, g.contact_types, mu, g.mu_t, model.rank_G)
        fc[mu] = [i for i in range(len(subsets)) if cl.status[i] == "force_closure"]
        print(f"mu = {mu}: {len(fc[mu])} force-closure subsets of {len(subsets)}")
    warm = programs(g, model, [E_all[i] for i in fc[0.5][:50]], subsets, "f2", 0.5)
    run(warm, 1), run(warm, 0)  # compile / load the cache
    print(f"best of {args.repeat}")
    print(f"{'cost':>5} {'mu':>4} {'refine=1 s':>10} {'refine=0 s':>10} {'ratio':>6}  statuses")
    for cost, mu in itertools.product(("f2", "finf", "tau2", "eta2"), (0.5, 0.9)):
        E = [E_all[i] for i in fc[mu]]
        progs = programs(g, model, E, [subsets[i] for i in fc[mu]], cost, mu)
        t, counts = {}, {}
        for refine in (1, 0):
            best = np.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                counts[refine] = run(progs, refine)
                best = min(best, time.perf_counter() - t0)
            t[refine] = best
        print(
            f"{cost:>5} {mu:4.1f} {t[1]:10.2f} {t[0]:10.2f} {t[1] / t[0]:6.2f}  "
            f"refine=1 {dict(counts[1])}  refine=0 {dict(counts[0])}"
        )


if __name__ == "__main__":
    main()
