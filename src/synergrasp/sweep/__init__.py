"""Sweeps: many grasp problems from one grasp file and a product of axes (issue: sweeps at scale).

- :mod:`.spec`: the sweep file (TOML, pydantic) and :func:`load_sweep`;
- :mod:`.chunk`: one chunk of problems solved by the batched path (:mod:`synergrasp.forces.batch`);
- :mod:`.run`: the runner (in-process or Dask), atomic Parquet chunk files, resume.
"""

from ..io.sweep_file import MIN_CHUNK, Sweep, SweepFile, load_sweep, parse_sweep_file
from .chunk import COLUMNS, run_chunk
from .run import read_manifest, read_results, run_sweep
from .summary import summary_table

__all__ = [
    "COLUMNS",
    "MIN_CHUNK",
    "Sweep",
    "SweepFile",
    "load_sweep",
    "parse_sweep_file",
    "read_manifest",
    "read_results",
    "run_chunk",
    "run_sweep",
    "summary_table",
]
