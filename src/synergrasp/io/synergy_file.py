"""Synergy files: a synergy matrix with the mean posture it is centred on.

Two formats, chosen by the file's suffix:

- **NPZ** (``.npz``, written by ``synergrasp synergies --out S.npz``): arrays ``S`` (n, s) rad
  per unit activation, ``q_mean`` (n,) rad, optional ``coordinate_names`` (n,) and
  ``explained_variance`` (s,) rad²;
- **CSV**, labelled: a header row (first cell ``synergy``, then the n coordinate names), one row
  per synergy (``S1, ...`` then n numbers: the synergy's column of S) and a row labelled
  ``mean`` (the mean posture, rad). Lines starting with ``#`` are comments.

A CSV of numbers only (n rows, one column per synergy) is the older format: it has no mean
posture, which :func:`synergrasp.io.grasp_file.build_synergies` accepts only when the grasp file
gives the posture explicitly.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GraspFileError


@dataclass(frozen=True, eq=False)
class SynergyFile:
    """What a synergy file holds: ``S`` (n, s), ``q_mean`` (n,) or None, ``coordinate_names``
    (n names or ()), ``explained_variance`` (s,) or None."""

    S: np.ndarray
    q_mean: np.ndarray | None
    coordinate_names: tuple[str, ...] = ()
    explained_variance: np.ndarray | None = None


def _float(v: str, where: str) -> float:
    try:
        return float(v)
    except ValueError:
        raise GraspFileError(f"{where}: expected a number, got {v!r}") from None


def _read_csv(path: Path, source: str) -> SynergyFile:
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    rows = [[c.strip() for c in r] for r in rows]
    if not rows:
        raise GraspFileError(f"{source}: expected a table of numbers, got an empty file")
    try:
        float(rows[0][0])
        labelled = False
    except ValueError:
        labelled = True
    if not labelled:  # the older format: n rows x s columns, numbers only, no mean
        M = np.array([[_float(v, f"{source}: row {i + 1}") for v in r] for i, r in enumerate(rows)])
        if len({len(r) for r in rows}) != 1:
            raise GraspFileError(f"{source}: expected a rectangular table of numbers")
        return SynergyFile(S=M, q_mean=None)
    names = tuple(rows[0][1:])
    syn, mean = [], None
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(names) + 1:
            raise GraspFileError(
                f"{source}: row {i}: expected a label and {len(names)} numbers (one per "
                f"coordinate of the header), got {len(r)} cells"
            )
        vals = [_float(v, f"{source}: row {i} ({r[0]})") for v in r[1:]]
        if r[0].lower() == "mean":
            mean = np.array(vals)
        else:
            syn.append(vals)
    if not syn:
        raise GraspFileError(f"{source}: expected at least one synergy row, got none")
    return SynergyFile(S=np.array(syn).T, q_mean=mean, coordinate_names=names)


def load_synergy_file(path, source: str | None = None) -> SynergyFile:
    """Read a synergy file (module doc); errors name ``source`` (default: the file name)."""
    path = Path(path)
    source = source or path.name
    if not path.is_file():
        raise GraspFileError(f"{source}: file {path.name!r} not found")
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                if "S" not in z:
                    raise GraspFileError(f"{source}: expected an array 'S' in the NPZ file")
                S = np.array(z["S"], dtype=float)
                q = np.array(z["q_mean"], dtype=float) if "q_mean" in z else None
                names = (
                    tuple(str(s) for s in z["coordinate_names"]) if "coordinate_names" in z else ()
                )
                var = (
                    np.array(z["explained_variance"], float) if "explained_variance" in z else None
                )
        except (OSError, ValueError) as exc:
            raise GraspFileError(f"{source}: cannot read the NPZ file ({exc})") from None
        return SynergyFile(S=S, q_mean=q, coordinate_names=names, explained_variance=var)
    return _read_csv(path, source)


def save_synergy_file(path, S, q_mean, coordinate_names=(), explained_variance=None) -> Path:
    """Write ``S`` (n, s) and ``q_mean`` (n,) as NPZ (``.npz``) or labelled CSV (otherwise)."""
    path = Path(path)
    S = np.asarray(S, dtype=float)
    q_mean = np.asarray(q_mean, dtype=float)
    names = tuple(coordinate_names) or tuple(f"q{i + 1}" for i in range(S.shape[0]))
    if path.suffix.lower() == ".npz":
        extra = {} if explained_variance is None else {"explained_variance": explained_variance}
        np.savez(path, S=S, q_mean=q_mean, coordinate_names=np.array(names), **extra)
        return path
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        fh.write("# synergrasp synergy file: one row per synergy (rad per unit activation), ")
        fh.write("then the mean posture (rad); columns: hand coordinates\n")
        w.writerow(["synergy", *names])
        for j in range(S.shape[1]):
            w.writerow([f"S{j + 1}", *(repr(float(v)) for v in S[:, j])])
        w.writerow(["mean", *(repr(float(v)) for v in q_mean)])
    return path
