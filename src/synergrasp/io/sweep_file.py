"""Sweep files: a grasp file and the axes to vary, in TOML, validated by pydantic.

Example (every field but ``grasp`` is optional)::

    name = "power_all_subsets"
    grasp = "grasps/power_six_contacts.toml"   # relative to this file
    chunk_size = 4096                          # problems per chunk, >= 1000

    [subsets]
    mode = "all"            # "all": every non-empty subset of `from`
                            # "first": S1..Sk for each k in `k`
                            # "size": every subset of `from` with a size in `k`
    from = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]   # 1-based; default: all synergies

    [axes]                  # each a list; default: the grasp file's value
    k_ss = [0.1]            # N·m/rad
    k_stru = [1000.0]       # N/m
    offsets = [[0.0, 0.0, 0.0]]    # m, added to the object centre (palm frame), or a grid:
    # offsets = { x = [-0.01, 0.01, 21], z = [-0.01, 0.01, 21] }   # [start, stop, count] each
    mu = [1.0]
    f_min = [0.1]           # N
    f_max = [inf]           # N; inf: no bound
    costs = ["f2"]          # f2, finf, tau2, eta2

The sweep is the Cartesian product of the axes and the subsets. ``offsets`` is either the list of
offsets or a grid of ranges: each of ``x``, ``y``, ``z`` (m, palm frame) is ``[start, stop,
count]``, ``count`` evenly spaced values from ``start`` to ``stop`` inclusive (``numpy.linspace``;
``count = 1`` needs ``start = stop``), an omitted coordinate is 0, and the grid's points are every
combination, ``x`` varying slowest and ``z`` fastest (at most :data:`MAX_GRID` points). Errors
name the file and the field: ``sweep.toml: subsets.k: ...``.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import GraspFileError
from ..model.grasp import Grasp
from ..model.sanity import check_mu, check_reach, check_stiffness
from .grasp_file import load_grasp
from .grasp_schema import _format_validation

#: Least number of problems in a chunk (unless the whole sweep is smaller).
MIN_CHUNK = 1000
#: Most points of an offset grid.
MAX_GRID = 1_000_000
_RANGE = "[start, stop, count] (start, stop in m; count an integer >= 1)"


def _axis_range(name: str, r) -> np.ndarray:
    """The values of one range ``[start, stop, count]`` of an offset grid."""
    ok = isinstance(r, (list, tuple)) and len(r) == 3
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
    if not ok or not isinstance(r[2], int) or r[2] < 1 or not np.all(np.isfinite(r[:2])):
        raise ValueError(f"{name}: expected {_RANGE}, got {r!r}")
    start, stop, count = float(r[0]), float(r[1]), int(r[2])
    if count == 1 and start != stop:
        raise ValueError(
            f"{name}: expected start = stop for count 1 (one value), got [{start}, {stop}, 1]; "
            "give count >= 2 for a range"
        )
    return np.linspace(start, stop, count)


def expand_offset_grid(grid) -> list[list[float]]:
    """The points ``[x, y, z]`` (m) of an offset grid ``{x = [start, stop, count], ...}``
    (see the module doc: ``x`` slowest, ``z`` fastest, omitted coordinates 0)."""
    if not isinstance(grid, dict) or not grid:
        raise ValueError(
            f"expected a list of [x, y, z] offsets or a table of ranges x, y, z = {_RANGE}, "
            f"got {grid!r}"
        )
    extra = sorted(set(grid) - {"x", "y", "z"})
    if extra:
        raise ValueError(
            f"expected ranges named x, y or z = {_RANGE}, got {', '.join(map(repr, extra))}"
        )
    axes = [_axis_range(k, grid[k]) if k in grid else np.zeros(1) for k in ("x", "y", "z")]
    n = math.prod(a.size for a in axes)
    if n > MAX_GRID:
        raise ValueError(f"expected at most {MAX_GRID} grid points, got {n}; use coarser ranges")
    return [list(p) for p in itertools.product(*(a.tolist() for a in axes))]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _finite_list(v):
    if not np.all(np.isfinite(np.asarray(v, dtype=float))):
        raise ValueError(f"expected finite numbers, got {v}")
    return v


class SubsetSpec(_Model):
    """Which synergy subsets to engage."""

    mode: Literal["all", "first", "size"] = Field(
        "all", description="'all' subsets of `from`, the 'first' k, or every subset of a 'size'."
    )
    k: list[Annotated[int, Field(ge=1)]] | None = Field(
        None, description="'first': numbers of synergies; 'size': subset sizes."
    )
    from_: list[Annotated[int, Field(ge=1)]] | None = Field(
        None, alias="from", description="Synergies (1-based) the subsets are drawn from."
    )

    @model_validator(mode="after")
    def _consistent(self):
        if self.mode == "all" and self.k is not None:
            raise ValueError("mode 'all' takes no 'k' (it uses every size)")
        if self.mode in ("first", "size") and not self.k:
            raise ValueError(f"mode {self.mode!r} needs 'k', a non-empty list of sizes")
        if self.mode == "first" and self.from_ is not None:
            raise ValueError("mode 'first' takes no 'from' (it engages S1..Sk)")
        for name, v in (("k", self.k), ("from", self.from_)):
            if v is not None and len(set(v)) != len(v):
                raise ValueError(f"'{name}' has repeated entries: {v}")
        return self


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class AxesSpec(_Model):
    """The values to sweep; each omitted axis takes the grasp file's value."""

    k_ss: list[Annotated[float, Field(gt=0)]] | None = Field(
        None, min_length=1, description="Joint stiffness values (N·m/rad)."
    )
    k_stru: list[Annotated[float, Field(gt=0)]] | None = Field(
        None, min_length=1, description="Contact stiffness values (N/m)."
    )
    offsets: list[Vec3] | None = Field(
        None,
        min_length=1,
        description="Object-centre offsets (m, palm frame) added to the centre: a list of "
        "[x, y, z], or a grid of ranges {x = [start, stop, count], y = ..., z = ...} (omitted "
        "coordinates 0; every combination, x slowest, z fastest).",
    )
    mu: list[Annotated[float, Field(gt=0)]] | None = Field(
        None, min_length=1, description="Friction coefficients."
    )
    f_min: list[Annotated[float, Field(ge=0)]] | None = Field(
        None, min_length=1, description="Least normal forces (N)."
    )
    f_max: list[Annotated[float, Field(gt=0)]] | None = Field(
        None, min_length=1, description="Largest contact forces (N); inf for no bound."
    )
    costs: list[Literal["f2", "finf", "tau2", "eta2"]] = Field(
        ["f2"], min_length=1, description="GFO costs (34): ||f||_2, max|f_j|, ||tau||_2, ||eta||_2."
    )

    _finite = field_validator("k_ss", "k_stru", "offsets", "mu", "f_min")(
        lambda v: v if v is None else _finite_list(v)
    )

    @field_validator("offsets", mode="before")
    @classmethod
    def _grid(cls, v):
        return expand_offset_grid(v) if isinstance(v, dict) else v


class SweepFile(_Model):
    """The whole sweep file."""

    name: str = Field("sweep", description="Name shown in the progress bar and the manifest.")
    description: str = Field("", description="Free text.")
    grasp: str = Field(description="Grasp file, relative to the sweep file.")
    chunk_size: int = Field(4096, ge=MIN_CHUNK, description="Problems per chunk (>= 1000).")
    subsets: SubsetSpec = SubsetSpec()  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults
    axes: AxesSpec = AxesSpec()  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults


@dataclass(frozen=True, eq=False)
class Sweep:
    """A validated sweep: the grasp, the subsets (0-based column tuples) and every axis."""

    spec: SweepFile
    grasp: Grasp
    subsets: tuple[tuple[int, ...], ...]
    offsets: tuple[tuple[float, ...], ...]  # (x, y, z) each, m
    k_stru: tuple[float, ...]
    k_ss: tuple[float, ...]
    mu: tuple[float, ...]
    f_min: tuple[float, ...]
    f_max: tuple[float, ...]
    costs: tuple[str, ...]
    digest: str

    @property
    def axes(self) -> list[tuple[str, tuple]]:
        """The axes, outermost first; subsets vary fastest."""
        return [
            ("offset", self.offsets),
            ("k_stru", self.k_stru),
            ("k_ss", self.k_ss),
            ("mu", self.mu),
            ("f_min", self.f_min),
            ("f_max", self.f_max),
            ("cost", self.costs),
            ("subset", self.subsets),
        ]

    @property
    def n_problems(self) -> int:
        return math.prod(len(v) for _, v in self.axes)

    def chunk_bounds(self) -> np.ndarray:
        """Chunk boundaries (n_chunks + 1,): every chunk has >= chunk_size problems (or all)."""
        N = self.n_problems
        n_chunks = max(1, N // self.spec.chunk_size)
        return np.linspace(0, N, n_chunks + 1).round().astype(np.int64)


def parse_sweep_file(data: dict, source: str = "sweep file") -> SweepFile:
    """Validate a parsed TOML document; :class:`GraspFileError` names the field."""
    try:
        return SweepFile.model_validate(data)
    except ValidationError as err:
        raise GraspFileError(f"{source}: {_format_validation(err, 'sweep-file')}") from None


def _subsets(spec: SubsetSpec, n_syn: int, source: str) -> tuple[tuple[int, ...], ...]:
    def check(name, values):
        for v in values:
            if v > n_syn:
                raise GraspFileError(
                    f"{source}: subsets.{name}: expected synergy numbers 1..{n_syn} (the grasp "
                    f"has {n_syn} synergies), got {v}"
                )

    if spec.k is None and spec.mode != "all":  # SubsetSpec's validator rules this out
        raise GraspFileError(
            f"{source}: subsets.k: expected a list of sizes for mode {spec.mode!r}"
        )
    ks = spec.k or []
    if spec.mode == "first":
        check("k", ks)
        return tuple(tuple(range(k)) for k in ks)
    pool = sorted(spec.from_) if spec.from_ is not None else list(range(1, n_syn + 1))
    check("from", pool)
    sizes = range(1, len(pool) + 1) if spec.mode == "all" else ks
    for k in sizes:
        if k > len(pool):
            raise GraspFileError(
                f"{source}: subsets.k: expected sizes 1..{len(pool)} (the number of synergies in "
                f"'from'), got {k}"
            )
    zero = [p - 1 for p in pool]
    return tuple(c for k in sizes for c in itertools.combinations(zero, k))


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file and its grasp file."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise GraspFileError(f"{path}: file not found") from None
    except OSError as exc:
        raise GraspFileError(f"{path}: cannot read the file ({exc})") from None
    source = path.name
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise GraspFileError(f"{source}: malformed TOML: {exc}") from None
    spec = parse_sweep_file(data, source)
    grasp_path = path.parent / spec.grasp
    if not grasp_path.is_file():
        raise GraspFileError(
            f"{source}: grasp: file {spec.grasp!r} not found (paths are relative to the sweep file)"
        )
    grasp = load_grasp(grasp_path)
    if np.isfinite(grasp.k_z):  # the batched path builds K once per grasp: rigid synergies only
        raise GraspFileError(
            f"{source}: grasp: {spec.grasp!r} sets stiffness.k_z = {grasp.k_z} (compliant "
            "synergies), which sweeps do not support yet; remove k_z (rigid synergies) to sweep"
        )
    subsets = _subsets(spec.subsets, grasp.S_full.shape[1], source)
    ax = spec.axes
    for name, given in (("k_stru", grasp.C_s), ("k_ss", grasp.C_q)):
        if getattr(ax, name) is not None and given is not None:
            raise GraspFileError(
                f"{source}: axes.{name}: the grasp file gives a full compliance matrix "
                f"({'C_s' if name == 'k_stru' else 'C_q'}), so {name} has no effect; drop the axis"
            )
    for m in ax.mu or ():
        check_mu(m, f"{source}: axes.mu")
    for k in ax.k_stru or ():
        check_stiffness(k_stru=k, where=f"{source}: axes.")
    for k in ax.k_ss or ():
        check_stiffness(k_ss=k, where=f"{source}: axes.")
    if ax.offsets:  # one warning for a whole grid, not one per point
        check_reach(grasp.p_PE + np.array(ax.offsets), f"{source}: object centre + axes.offsets")
    f_min = tuple(ax.f_min or (grasp.f_min,))
    f_max = tuple(ax.f_max or (grasp.f_max,))
    if max(f_min) > min(f_max):
        raise GraspFileError(
            f"{source}: axes.f_min, axes.f_max: expected every f_min <= every f_max, got "
            f"f_min = {max(f_min)} > f_max = {min(f_max)}"
        )
    h = hashlib.sha256()
    for part in (text, grasp_path.read_bytes()):
        h.update(hashlib.sha256(part).digest())
    return Sweep(
        spec=spec,
        grasp=grasp,
        subsets=subsets,
        offsets=tuple(tuple(map(float, o)) for o in (ax.offsets or ([0.0, 0.0, 0.0],))),
        k_stru=tuple(ax.k_stru or (grasp.k_stru,)),
        k_ss=tuple(ax.k_ss or (grasp.k_ss,)),
        mu=tuple(ax.mu or (grasp.mu,)),
        f_min=f_min,
        f_max=f_max,
        costs=tuple(ax.costs),
        digest=h.hexdigest(),
    )
