"""The optimal grasping forces as synergies are engaged (the paper's Section 5 figures).

For s = 1..n synergies engaged in order, the optimum of each cost of the grasping-force
optimisation (34): ||f||_2 and ||f||_inf (N), ||tau||_2 and ||eta||_2 (N·m). The paper plots
these against s for its cherry and ashtray grasps; this reproduces the kind of figure for the
grasp given (by default the reconstructed precision grasp). Writes ``cost_vs_synergies.csv``,
``cost_vs_synergies.png`` and the interactive page ``grasp.html`` of the grasp with its f2
optimal forces for s = 1..n.

Reconstruction: the paper's postures and object positions are not published; the numbers are
not the paper's.

    python examples/cost_vs_synergies.py [--out DIR] [--grasp GRASP.toml]
"""

from __future__ import annotations

import csv

import numpy as np
from _common import figure, parse_args

from synergrasp.forces.optimize import Cost, optimize_forces
from synergrasp.io.grasp_file import load_grasp, load_grasp_file
from synergrasp.view import grasp_figure, write_html


def main() -> None:
    args = parse_args(__doc__.splitlines()[0])
    grasp = load_grasp(args.grasp)
    n_syn = grasp.S_full.shape[1]
    table = {c: [optimize_forces(grasp, c, first=s) for s in range(1, n_syn + 1)] for c in Cost}
    with (args.out / "cost_vs_synergies.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["s", *(f"{c.value}_value" for c in Cost), *(f"{c.value}_status" for c in Cost)])
        for s in range(n_syn):
            w.writerow(
                [
                    s + 1,
                    *(table[c][s].value for c in Cost),
                    *(table[c][s].status.value for c in Cost),
                ]
            )
    fig, axes = figure(1, 4, figsize=(14, 3.2))
    units = {Cost.F2: "N", Cost.FINF: "N", Cost.TAU2: "N·m", Cost.ETA2: "N·m"}
    for ax, c in zip(axes, Cost, strict=True):
        v = [np.nan if r.value is None else r.value for r in table[c]]
        ax.plot(range(1, n_syn + 1), v, "o-")
        ax.set_xlabel("synergies engaged s")
        ax.set_title(f"{c.value} ({units[c]})", fontsize=9)
    fig.suptitle(f"{grasp.name}: optimal cost against synergies (reconstructed grasp)", fontsize=10)
    fig.savefig(args.out / "cost_vs_synergies.png", dpi=120)
    radius = load_grasp_file(args.grasp).object.radius
    write_html(grasp_figure(grasp, cost=Cost.F2, object_radius=radius), args.out / "grasp.html")
    for c in Cost:
        v = [r.value for r in table[c]]
        print(f"{c.value}: s=1 {v[0]:.4g}, s={n_syn} {v[-1]:.4g}")
    print(f"wrote {args.out / 'cost_vs_synergies.csv'}, the figure and grasp.html")


if __name__ == "__main__":
    main()
