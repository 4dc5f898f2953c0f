"""Which synergies make this grasp force-closure?

Force closure (paper Definition 1) with each synergy alone, and with the first k synergies for
k = 1..n, by the margin program of ``synergrasp.forces.closure``: the margin t* is the largest
fraction of the total normal force by which some controllable internal force E_s y clears every
friction cone (force-closure iff t* > MARGIN_TOL). Writes ``closure_by_synergies.csv`` and
``closure_by_synergies.png`` and prints the answer.

Reconstruction: the posture and object centre of the example grasps are not the paper's.

    python examples/closure_by_synergies.py [--out DIR] [--grasp GRASP.toml]
"""

from __future__ import annotations

import csv

import numpy as np
from _common import figure, parse_args

from synergrasp.forces.closure import force_closure
from synergrasp.io.grasp_file import load_grasp


def main() -> None:
    args = parse_args(__doc__.splitlines()[0])
    grasp = load_grasp(args.grasp)
    n_syn = grasp.S_full.shape[1]
    rows = []
    for i in range(1, n_syn + 1):
        r = force_closure(grasp, subset=[i])
        rows.append(("alone", f"S{i}", r.status.value, r.margin, r.e_s))
    for k in range(1, n_syn + 1):
        r = force_closure(grasp, first=k)
        rows.append(("first", f"S1..S{k}", r.status.value, r.margin, r.e_s))
    with (args.out / "closure_by_synergies.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["selection", "synergies", "status", "margin", "e_s"])
        w.writerows(rows)

    alone = [r for r in rows if r[0] == "alone"]
    first = [r for r in rows if r[0] == "first"]
    fig, (a1, a2) = figure(1, 2, figsize=(10, 3.5))
    for ax, sel, title in ((a1, alone, "one synergy alone"), (a2, first, "the first k synergies")):
        m = np.array([np.nan if r[3] is None else r[3] for r in sel])
        ax.bar(
            range(1, len(sel) + 1),
            m,
            color=["seagreen" if r[2] == "force_closure" else "indianred" for r in sel],
        )
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xlabel("synergy" if sel is alone else "k")
        ax.set_ylabel("margin t* (fraction of sum f_n)")
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"{grasp.name}: force closure by synergies (reconstructed grasp)", fontsize=10)
    fig.savefig(args.out / "closure_by_synergies.png", dpi=120)

    ok = [r[1] for r in alone if r[2] == "force_closure"]
    print(f"force-closure with one synergy alone: {', '.join(ok) if ok else 'none'}")
    k_min = next((k for k, r in enumerate(first, 1) if r[2] == "force_closure"), None)
    print(f"smallest k with S1..Sk force-closure: {k_min}")
    print(f"wrote {args.out / 'closure_by_synergies.csv'} and the figure")


if __name__ == "__main__":
    main()
