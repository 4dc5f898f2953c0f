"""What does each synergy do to the hand?

For each of the first N synergies, the velocity of every fingertip per unit synergy activation
(m/rad of activation) at the grasp's posture, from the forward kinematics (central differences
of q_r = q_0 + S sigma, paper (8); the hand is free, no contact forces). Writes
``synergy_motion.csv`` (one row per synergy and finger) and ``synergy_motion.png`` (fingertip
speed per finger and synergy), and prints which finger each synergy moves most.

Reconstruction: the paradigmatic hand's link lengths are SynGrasp's, not the paper's.

    python examples/synergy_motion.py [--out DIR] [--grasp GRASP.toml] [--synergies N]
"""

from __future__ import annotations

import csv

import numpy as np
from _common import figure, parse_args

from synergrasp.io.grasp_file import load_grasp
from synergrasp.model.kinematics import limb_segment


def fingertips(grasp, x) -> dict[str, np.ndarray]:
    """Each finger's tip (3,) in P (m) at coordinates x."""
    frames = grasp.hand.finger_frames(x)
    return {f.name: limb_segment(f, frames[f.name], f.n_joints)[1] for f in grasp.hand.fingers}


def tip_velocities(grasp, n_synergies: int, h: float = 1e-6) -> np.ndarray:
    """(N, fingers, 3) fingertip velocity per unit activation of synergy i (m per unit)."""
    S = grasp.S_full
    out = np.zeros((n_synergies, len(grasp.hand.fingers), 3))
    for i in range(n_synergies):
        plus = fingertips(grasp, grasp.posture + h * S[:, i])
        minus = fingertips(grasp, grasp.posture - h * S[:, i])
        out[i] = [(plus[f] - minus[f]) / (2 * h) for f in plus]
    return out


def main() -> None:
    args = parse_args(
        __doc__.splitlines()[0],
        extra=lambda p: p.add_argument("--synergies", type=int, default=6, metavar="N"),
    )
    grasp = load_grasp(args.grasp)
    N = min(args.synergies, grasp.S_full.shape[1])
    V = tip_velocities(grasp, N)
    names = [f.name for f in grasp.hand.fingers]
    speed = np.linalg.norm(V, axis=2)
    with (args.out / "synergy_motion.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["synergy", "finger", "vx_m", "vy_m", "vz_m", "speed_m"])
        for i in range(N):
            for j, nm in enumerate(names):
                w.writerow([i + 1, nm, *V[i, j].round(9), round(float(speed[i, j]), 9)])
    fig, ax = figure(figsize=(7, 4))
    width = 0.8 / len(names)
    for j, nm in enumerate(names):
        ax.bar(
            np.arange(1, N + 1) + (j - len(names) / 2 + 0.5) * width,
            1e3 * speed[:, j],
            width,
            label=nm,
        )
    ax.set_xlabel("synergy")
    ax.set_ylabel("fingertip speed (mm per unit activation)")
    ax.set_title(f"{grasp.name}: what each synergy does to the fingertips (reconstructed hand)")
    ax.legend(fontsize=8)
    fig.savefig(args.out / "synergy_motion.png", dpi=120)
    for i in range(N):
        j = int(np.argmax(speed[i]))
        print(f"S{i + 1}: moves the {names[j]} most ({1e3 * speed[i, j]:.1f} mm per unit)")
    print(f"wrote {args.out / 'synergy_motion.csv'} and {args.out / 'synergy_motion.png'}")


if __name__ == "__main__":
    main()
