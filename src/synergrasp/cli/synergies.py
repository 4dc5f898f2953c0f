"""``synergrasp synergies``: principal synergies of recorded postures (PCA), written to a file."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.synergy_file import save_synergy_file
from ..model.synergy_pca import synergies_from_postures


def register(sub) -> None:
    p = sub.add_parser(
        "synergies",
        help="synergies from recorded postures (PCA) with their mean posture",
        description="Fit k synergies to postures (one per row, rad; an optional header row of "
        "coordinate names) by principal component analysis; write S and the mean posture.",
    )
    p.add_argument("postures", metavar="POSTURES.csv", help="postures, one per row (rad)")
    p.add_argument("-k", type=int, required=True, help="number of synergies")
    p.add_argument("--out", required=True, metavar="S.npz", help="output: .npz or labelled .csv")
    p.add_argument("--weights", metavar="W1,W2,...", help="positive joint weights")
    p.set_defaults(func=run)


def read_postures(path: Path) -> tuple[np.ndarray, tuple[str, ...]]:
    """Postures (N, n) and coordinate names (from a header row, or ()) of a CSV file."""
    try:
        with path.open(newline="") as fh:
            rows = [
                [c.strip() for c in r] for r in csv.reader(fh) if r and not r[0].startswith("#")
            ]
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    names: tuple[str, ...] = ()
    if rows:
        try:
            [float(v) for v in rows[0]]
        except ValueError:
            names, rows = tuple(rows[0]), rows[1:]
    try:
        Q = np.array([[float(v) for v in r] for r in rows])
    except ValueError as exc:
        raise InputError(f"{path.name}: expected numbers (rad) after the header ({exc})") from None
    if Q.ndim != 2 or len({len(r) for r in rows}) != 1:
        raise InputError(f"{path.name}: expected a rectangular table, one posture per row")
    return Q, names


def run(args) -> int:
    Q, names = read_postures(Path(args.postures))
    w = None
    if args.weights:
        try:
            w = np.array([float(v) for v in args.weights.split(",")])
        except ValueError:
            raise InputError(
                f"--weights: expected comma-separated numbers, got {args.weights!r}"
            ) from None
    pca = synergies_from_postures(Q, args.k, w, names)
    out = save_synergy_file(args.out, pca.S, pca.q_mean, names, pca.explained_variance)
    print(f"{Q.shape[0]} postures of {Q.shape[1]} coordinates -> {args.k} synergies in {out}")
    for i, (v, r) in enumerate(zip(pca.explained_variance, pca.explained_ratio, strict=True)):
        print(f"  S{i + 1}: variance {v:.6g} rad^2 ({100 * r:.1f} %)")
    print(f"  total explained: {100 * float(pca.explained_ratio.sum()):.1f} %")
    return 0
