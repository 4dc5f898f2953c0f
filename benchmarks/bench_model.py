"""Building the grasp model (FK, G, J, K, E_s): the stacked builders beside the reference path.

    PYTHONPATH=src python benchmarks/bench_model.py [--repeat N] [--postures B]
    PYTHONPATH=src python benchmarks/bench_model.py --growth --contacts 6,20,30,40,50,60

Every figure is printed beside its baseline measured in the same run, and the ratio
(baseline / figure: > 1 means the new path is faster). Times are wall-clock medians.

(1) The cherry (the paper's precision grasp, ``synergrasp/data/grasps/cherry.toml``: the
    paradigmatic hand, 20 joints / 15 coordinates, 3 hard-finger contacts by the nearest-point
    rule, all 15 synergies), from the loaded grasp: FK, contact placement, G, J, K and E_s.
    New: ``grasp_model(grasp)``. Baselines: the reference functions (``ContactSpec.resolve``,
    ``grasp_matrix``, ``hand_jacobian``, ``contact_stiffness``, ``internal_forces(...).E_s``,
    with the hand's one-posture kinematics cache cleared so every repetition does its FK), and
    the path users call (``dataclasses.replace(grasp)``, i.e. a validated Grasp, then
    ``.G``, ``.J``, ``.K``, ``.internal_forces().E_s``). SynGrasp under Octave: 23-26 ms for
    the same work, QUOTED from issue 13, NOT MEASURED (Octave and SynGrasp cannot be installed
    on this machine).
(2) Postures per second for the planner's inner loop: B postures around the cherry's, contacts
    fixed to their links, ``build_postures`` vs a loop of single builds (the reference functions
    per posture, timed on a subset, and ``build_postures`` with B = 1).
(3) The sweep's 21 x 21 grid of object-centre offsets (+-10 mm in x and z, 441 centres):
    ``build_offsets`` vs a loop of ``dataclasses.replace(grasp, p_PE=p)`` + G, J, K, E_s (the
    sweep's path) and vs a loop of ``grasp_model``.
(4) Growth with the size of the grasp: seeded random grasps (``synergrasp.model.random``),
    c = 3..30 hard-finger contacts on a hand of ceil(c / 2) fingers x 3 joints (30 joints at
    20 contacts, as in the issue), one model build each: ``grasp_model`` and the reference
    path (validated Grasp + G, J, K + ``internal_forces()``, all subspaces), with each one's
    ratio to its own c = 6 figure (``--contacts`` lists other c: the ratios are then over 6
    if listed, else over the first c listed; ``--growth`` prints only this table).

Before timing, the script checks the new path's G, J, K against the reference (1e-12) and E_s's
projector (1e-9).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import numpy as np
from bench_solve_growth import contacts_arg  # --contacts, as the solve's growth table

from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model._threads import blas_single_thread
from synergrasp.model.batch import LinkContacts, build_offsets, build_postures, grasp_model
from synergrasp.model.contacts import Contact
from synergrasp.model.grasp_matrix import grasp_matrix
from synergrasp.model.hand_jacobian import hand_jacobian
from synergrasp.model.random import random_grasp, random_hand
from synergrasp.model.stiffness import contact_stiffness
from synergrasp.model.subspaces import internal_forces

#: SynGrasp under Octave on this machine for the same cherry build, from issue 13 (quoted).
SYNGRASP_OCTAVE_MS = (23.0, 26.0)


def _once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _times(fn, repeat: int) -> list[float]:
    fn()  # warm-up
    return [_once(fn) for _ in range(repeat)]


def median_s(fn, repeat: int) -> float:
    """Median wall-clock seconds of ``fn()`` over ``repeat`` runs (after one warm-up)."""
    return statistics.median(_times(fn, repeat))


def best_s(fn, repeat: int) -> float:
    """Least wall-clock seconds of ``fn()`` over ``repeat`` runs: the least-disturbed run, for the
    growth table, whose figures are compared with each other across the run."""
    return min(_times(fn, repeat))


def row(label: str, fig: float, base: float, unit: str, base_label: str, rate=False) -> None:
    """One line: figure | baseline | ratio (the new path's speed-up: base/fig for times,
    fig/base for rates)."""
    ratio = fig / base if rate else base / fig
    print(f"  {label:<30} {fig:>10.4g} {unit:<4} | {base_label:<36} {base:>10.4g} | {ratio:6.1f}x")


def reference_build(grasp, S):
    """The reference functions on the grasp's specs, FK not cached."""
    hand = grasp.hand
    hand.__dict__.pop("_last_kin", None)
    contacts = [s.resolve(hand, grasp.posture, grasp.p_PE) for s in grasp.contacts]
    G = grasp_matrix(contacts, grasp.p_PE)
    J = hand_jacobian(hand, grasp.posture, contacts)
    K = contact_stiffness(J, np.eye(G.shape[1]) / grasp.k_stru, grasp.C_q_matrix)
    return G, J, K, internal_forces(G, J, K, S).E_s


def grasp_path(grasp):
    g = dataclasses.replace(grasp)
    return g.G, g.J, g.K, g.internal_forces().E_s


def check(m, G, J, K, E):
    assert np.abs(m.G - G).max() < 1e-12 and np.abs(m.J - J).max() < 1e-12
    assert np.abs(m.K - K).max() < 1e-12 * np.abs(K).max()
    assert m.E_s.shape == E.shape and np.abs(m.E_s @ m.E_s.T - E @ E.T).max() < 1e-9


def cherry(args) -> None:
    g = load_grasp(builtin_grasp_path("cherry"))
    check(grasp_model(g), *reference_build(g, g.S_full))
    new = median_s(lambda: grasp_model(g), args.repeat)
    ref = median_s(lambda: reference_build(g, g.S_full), args.repeat)
    user = median_s(lambda: grasp_path(g), args.repeat)
    print("(1) the cherry: FK, G, J, K, E_s from the loaded grasp (c = 9, n = 15, s = 15)")
    row("grasp_model(grasp)", 1e3 * new, 1e3 * ref, "ms", "reference functions")
    row("grasp_model(grasp)", 1e3 * new, 1e3 * user, "ms", "Grasp path (replace + properties)")
    lo, hi = SYNGRASP_OCTAVE_MS
    print(
        f"  SynGrasp/Octave {lo:g}-{hi:g} ms (quoted from issue 13, not measured): "
        f"{lo / (1e3 * new):.1f}-{hi / (1e3 * new):.1f}x; target <= 1.1 ms"
    )


def postures(args) -> None:
    g = load_grasp(builtin_grasp_path("cherry"))
    lc = LinkContacts.from_grasp(g)
    rng = np.random.default_rng(0)
    X = g.posture + rng.uniform(-0.3, 0.3, (args.postures, g.n))
    kw = dict(S=g.S_full, k_stru=g.k_stru, k_ss=g.k_ss)
    C_s, C_q = np.eye(g.c) / g.k_stru, np.eye(g.n) / g.k_ss

    def one(x):
        poses = g.hand.link_poses(x)
        contacts = [
            Contact("", nm, poses[nm][:3, :3] @ p + poses[nm][:3, 3], poses[nm][:3, :3] @ R, t)
            for nm, p, R, t in zip(lc.links, lc.p_LC, lc.R_LC, lc.types, strict=True)
        ]
        G = grasp_matrix(contacts, g.p_PE)
        J = hand_jacobian(g.hand, x, contacts)
        K = contact_stiffness(J, C_s, C_q)
        return G, J, K, internal_forces(G, J, K, g.S_full).E_s

    m = build_postures(g.hand, X[:20], lc, g.p_PE, **kw)
    for b in range(20):
        check(dataclasses.replace(m, G=m.G[b], J=m.J[b], K=m.K[b], E_s=m.basis(b)), *one(X[b]))
    n_loop = min(300, len(X))
    batch = median_s(lambda: build_postures(g.hand, X, lc, g.p_PE, **kw), max(3, args.repeat // 40))
    loop = median_s(lambda: [one(x) for x in X[:n_loop]], 3) / n_loop
    loop1 = (
        median_s(lambda: [build_postures(g.hand, x[None], lc, g.p_PE, **kw) for x in X[:n_loop]], 3)
        / n_loop
    )
    print(f"(2) postures per second, B = {len(X)} (the planner's inner loop)")
    row(
        "build_postures(hand, X, ...)",
        len(X) / batch,
        1.0 / loop,
        "1/s",
        "loop of reference builds",
        rate=True,
    )
    row(
        "build_postures(hand, X, ...)",
        len(X) / batch,
        1.0 / loop1,
        "1/s",
        "loop of build_postures(B = 1)",
        rate=True,
    )


def offsets(args) -> None:
    g = load_grasp(builtin_grasp_path("cherry"))
    off = np.linspace(-0.01, 0.01, 21)
    dx, dz = np.meshgrid(off, off, indexing="ij")
    P = g.p_PE + np.column_stack([dx.ravel(), np.zeros(dx.size), dz.ravel()])
    m = build_offsets(g, P)
    for b in (0, 220, 440):
        gb = dataclasses.replace(g, p_PE=P[b])
        sub = dataclasses.replace(m, G=m.G[b], J=m.J[b], K=m.K[b], E_s=m.basis(b))
        check(sub, gb.G, gb.J, gb.K, gb.internal_forces().E_s)
    rep = max(3, args.repeat // 40)
    new = median_s(lambda: build_offsets(g, P), rep)
    loop = median_s(lambda: [grasp_path(dataclasses.replace(g, p_PE=p)) for p in P], 3)
    loop1 = median_s(lambda: [grasp_model(dataclasses.replace(g, p_PE=p)) for p in P], 3)
    print("(3) 441 object-centre offsets of the cherry (21 x 21 grid, +-10 mm in x and z)")
    row("build_offsets(grasp, P)", new, loop, "s", "loop: replace + G, J, K, E_s")
    row("build_offsets(grasp, P)", new, loop1, "s", "loop: replace + grasp_model")


def _reference_full(g):
    """The path the issue measured: a validated Grasp, G, J, K and every subspace."""
    r = dataclasses.replace(g)
    return r.G, r.J, r.K, r.internal_forces()


GROWTH_CONTACTS = (3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30)


def growth(args) -> None:
    contacts = args.contacts
    c0 = 6 if 6 in contacts else contacts[0]
    print(
        "(4) one model build on seeded random grasps, c contacts, ceil(c/2) fingers x 3 joints;"
        f" ratios over c = {c0}"
    )
    print(
        "  (best of N runs; grasp_model timed first: the reference's threaded BLAS leaves busy"
        "\n   threads behind; 'ref 1 thr' is the reference with BLAS held at one thread)"
    )
    cases = []
    for c in contacts:
        rng = np.random.default_rng(1000 + c)
        hand = random_hand(rng, n_fingers=math.ceil(c / 2), joints=(3, 3))
        g = random_grasp(rng, hand, c)
        ref_g = dataclasses.replace(g)
        check(grasp_model(g), ref_g.G, ref_g.J, ref_g.K, ref_g.internal_forces().E_s)
        cases.append((c, g, max(5, args.repeat // (4 if c > 15 else 1))))
    new = {c: best_s(lambda g=g: grasp_model(g), rep) for c, g, rep in cases}
    with blas_single_thread():
        ref1 = {c: best_s(lambda g=g: _reference_full(g), max(5, rep // 4)) for c, g, rep in cases}
    ref = {c: best_s(lambda g=g: _reference_full(g), max(5, rep // 4)) for c, g, rep in cases}
    rc = f"/ c={c0}"
    print(
        f"  {'c':>3} {'n':>3} | {'grasp_model ms':>14} {rc:>6} | {'reference ms':>12} "
        f"{rc:>6} | ratio | {'ref 1 thr ms':>12} {rc:>6} | {f'c/{c0}':>5}"
    )
    for c, g, _ in cases:
        print(
            f"  {c:>3} {g.n:>3} | {1e3 * new[c]:>14.3f} {new[c] / new[c0]:>6.2f} | "
            f"{1e3 * ref[c]:>12.3f} {ref[c] / ref[c0]:>6.2f} | {ref[c] / new[c]:4.1f}x | "
            f"{1e3 * ref1[c]:>12.3f} {ref1[c] / ref1[c0]:>6.2f} | {c / c0:5.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--postures", type=int, default=10_000)
    ap.add_argument(
        "--contacts",
        type=contacts_arg,
        default=GROWTH_CONTACTS,
        help="comma-separated contact counts of the growth table (default 3,4,5,6,8,...,30)",
    )
    ap.add_argument("--growth", action="store_true", help="only the growth table (4)")
    args = ap.parse_args()
    print(
        f"bench_model: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; figure | baseline | ratio"
    )
    if args.growth:
        growth(args)
        return
    cherry(args)
    postures(args)
    offsets(args)
    growth(args)


if __name__ == "__main__":
    main()
