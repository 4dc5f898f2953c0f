"""Arguments and helpers shared by sub-commands."""

from __future__ import annotations

import json
import sys

import numpy as np

from ..errors import InputError
from ..grasp_file import load_grasp


def add_grasp_argument(p) -> None:
    p.add_argument("grasp", metavar="GRASP.toml", help="grasp file")


def add_synergy_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--synergies", type=int, metavar="N", help="engage the first N synergies")
    g.add_argument(
        "--subset", metavar="I,J,...", help="engage these synergies (1-based), e.g. 1,3,4"
    )


def parse_subset(text: str | None) -> list[int] | None:
    """``"1,3,4"`` → ``[1, 3, 4]``; a clear error for anything else."""
    if text is None:
        return None
    try:
        out = [int(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        raise InputError(
            f"--subset: expected comma-separated synergy numbers like 1,3,4, got {text!r}"
        ) from None
    if not out:
        raise InputError("--subset: expected at least one synergy number")
    return out


def grasp_and_synergies(args):
    """The grasp of ``args.grasp`` and the ``first``/``subset`` selection of the arguments."""
    grasp = load_grasp(args.grasp)
    return grasp, {"first": args.synergies, "subset": parse_subset(args.subset)}


def to_jsonable(obj):
    """Arrays → nested lists, numpy scalars → Python numbers, inf/nan → strings."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not np.isfinite(obj):
        return "inf" if obj > 0 else "-inf" if obj < 0 else "nan"
    return obj


def print_json(obj) -> None:
    json.dump(to_jsonable(obj), sys.stdout, indent=1)
    sys.stdout.write("\n")
