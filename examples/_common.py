"""Shared command-line handling of the example scripts: the grasp to use and where to write."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from synergrasp.io.grasp_file import builtin_grasp_path

#: Environment variable naming the output directory (the ``--out`` argument wins).
OUT_ENV = "SYNERGRASP_EXAMPLES_OUT"


def parse_args(description: str, default_grasp: str = "precision_sphere", extra=None):
    """``--out DIR`` (default ``$SYNERGRASP_EXAMPLES_OUT`` or a new temporary directory) and
    ``--grasp GRASP.toml`` (default a grasp shipped with the package)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", help=f"output directory (default: ${OUT_ENV} or a temporary one)")
    p.add_argument("--grasp", help=f"grasp file (default: the built-in {default_grasp!r})")
    if extra is not None:
        extra(p)
    args = p.parse_args()
    out = args.out or os.environ.get(OUT_ENV) or tempfile.mkdtemp(prefix="synergrasp-example-")
    args.out = Path(out)
    args.out.mkdir(parents=True, exist_ok=True)
    args.grasp = Path(args.grasp) if args.grasp else builtin_grasp_path(default_grasp)
    return args


def figure(*shape, **kw):
    """A bare matplotlib Figure and axes (no pyplot state, works headless)."""
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained", **kw)
    return fig, fig.subplots(*shape) if shape else fig.add_subplot()
