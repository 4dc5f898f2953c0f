"""How stiff must the joints be?

The joint stiffness k_ss enters the contact stiffness K = (C_s + J C_q J^T)^-1 (paper (5)-(7)),
and through K the internal forces the synergies control, E_s = colbasis((I - G_K^R G) K J S).
This sweeps k_ss over four decades (the paper's nominal 0.1 N·m/rad in the middle) and reports,
for the first s = 1, 2, 3 synergies, the force-closure margin (Definition 1) and the least
contact force norm ||f||_2 of the grasping-force optimisation (34). Writes
``joint_stiffness.csv`` and ``joint_stiffness.png``.

Reconstruction: the example grasp's posture and object centre are not the paper's.

    python examples/joint_stiffness.py [--out DIR] [--grasp GRASP.toml]
"""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
from _common import figure, parse_args

from synergrasp.forces.closure import force_closure
from synergrasp.forces.optimize import Cost, optimize_forces
from synergrasp.io.grasp_file import load_grasp

K_SS = np.logspace(-3, 2, 11)  # N·m/rad
SYNERGIES = (1, 2, 3)


def main() -> None:
    args = parse_args(__doc__.splitlines()[0])
    grasp = load_grasp(args.grasp)
    rows = []
    for k_ss in K_SS:
        g = dataclasses.replace(grasp, k_ss=float(k_ss), C_q=None)
        for s in SYNERGIES:
            fc = force_closure(g, first=s)
            opt = optimize_forces(g, Cost.F2, first=s)
            rows.append((float(k_ss), s, fc.status.value, fc.margin, opt.status.value, opt.value))
    with (args.out / "joint_stiffness.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["k_ss_Nm_per_rad", "s", "closure", "margin", "gfo_status", "f2_N"])
        w.writerows(rows)

    fig, (a1, a2) = figure(1, 2, figsize=(10, 3.5))
    for s in SYNERGIES:
        sel = [r for r in rows if r[1] == s]
        k = [r[0] for r in sel]
        a1.semilogx(k, [np.nan if r[3] is None else r[3] for r in sel], "o-", label=f"s = {s}")
        a2.semilogx(k, [np.nan if r[5] is None else r[5] for r in sel], "o-", label=f"s = {s}")
    for ax in (a1, a2):
        ax.axvline(grasp.k_ss, color="grey", ls=":", lw=1)
        ax.set_xlabel("joint stiffness k_ss (N·m/rad)")
        ax.legend(fontsize=8)
    a1.set_ylabel("force-closure margin t*")
    a2.set_ylabel("least ||f||_2 (N), GFO (34)")
    fig.suptitle(f"{grasp.name}: joint stiffness (reconstructed grasp)", fontsize=10)
    fig.savefig(args.out / "joint_stiffness.png", dpi=120)
    for s in SYNERGIES:
        sel = [r for r in rows if r[1] == s]
        fc = [r[0] for r in sel if r[2] == "force_closure"]
        where = (
            "at every k_ss swept"
            if len(fc) == len(sel)
            else f"at k_ss = {', '.join(f'{k:.3g}' for k in fc)} N·m/rad"
            if fc
            else "at no k_ss swept"
        )
        solved = [r for r in sel if r[5] is not None]
        best = min(solved, key=lambda r: r[5]) if solved else None
        tail = f"; least ||f||_2 = {best[5]:.4g} N at k_ss = {best[0]:.3g}" if best else ""
        print(f"s = {s}: force-closure {where}{tail}")
    print(f"wrote {args.out / 'joint_stiffness.csv'} and the figure")


if __name__ == "__main__":
    main()
