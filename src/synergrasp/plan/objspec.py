"""The planner's ``--object``: a shape string or a TOML file with an ``[object]`` table.

Shape string: ``SHAPE:key=value,key=value`` with SHAPE one of sphere, cylinder, capsule, box and
keys (SI units, vectors as numbers joined by ``x`` or ``/``):

- ``r`` radius (m; sphere, cylinder, capsule), ``l`` full length (m; cylinder, capsule: the
  straight part), ``size`` edge lengths (m; box, e.g. ``size=0.05x0.06x0.08``);
- ``at`` nominal centre in P (m; default the grasp file's ``[object] centre``);
- ``axis`` the direction in P of the shape's z axis (a cylinder's or capsule's axis; default z);
- ``mass`` (kg; gravity then enters w_E, see :meth:`~synergrasp.objects.GraspObject.w_E`).

Examples: ``sphere:r=0.035``, ``cylinder:r=0.025,l=0.12,axis=1x0x0``, ``box:size=0.05x0.05x0.08,
mass=0.1``.

TOML file: an ``[object]`` table with the grasp file's keys (issue 14): ``shape``, ``radius``,
``length``, ``size``, ``position`` (m), ``axis`` and ``mass``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..objects import GraspObject

SHAPES = {"sphere": ("r",), "cylinder": ("r", "l"), "capsule": ("r", "l"), "box": ("size",)}
_KEYS = {"r", "l", "size", "at", "axis", "mass"}
_TOML = {
    "radius": "r",
    "length": "l",
    "size": "size",
    "position": "at",
    "axis": "axis",
    "mass": "mass",
}


def _number_list(text: str, key: str) -> list[float]:
    parts = text.replace("/", "x").split("x")
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise InputError(
            f"--object {key}: expected numbers joined by 'x' (e.g. 0.05x0.06x0.08), got {text!r}"
        ) from None


def _axis_rotation(axis) -> np.ndarray:
    """A rotation R_PO (3, 3) whose z column is the unit ``axis`` (3,)."""
    from ..objects.links import capsule_between

    z = np.asarray(axis, float)
    if z.shape != (3,) or not np.all(np.isfinite(z)) or np.linalg.norm(z) == 0:
        raise InputError(f"--object axis: expected a nonzero 3-vector, got {axis!r}")
    return capsule_between(np.zeros(3), z / np.linalg.norm(z), 1.0).X_FG[:3, :3]


def build(shape: str, values: dict, centre) -> GraspObject:
    """The :class:`~synergrasp.objects.GraspObject` of ``shape`` and its ``values``."""
    from .. import objects

    if shape not in SHAPES:
        raise InputError(
            f"--object: expected a shape {', '.join(SHAPES)} (mesh objects: give a GraspObject "
            f"to plan_grasps), got {shape!r}"
        )
    missing = [k for k in SHAPES[shape] if k not in values]
    if missing:
        raise InputError(
            f"--object {shape}: expected {', '.join(SHAPES[shape])}, missing {', '.join(missing)}"
            f"; e.g. {example(shape)}"
        )
    at = np.asarray(values.get("at", centre), float)
    if at.shape != (3,):
        raise InputError(f"--object at: expected 3 numbers (m, in P), got {at.size}")
    R = _axis_rotation(values["axis"]) if "axis" in values else None
    kw = {"mass": values.get("mass"), "name": shape}
    if shape == "sphere":
        return objects.sphere(values["r"], at, **kw)
    if shape == "box":
        size = np.asarray(values["size"], float)
        return objects.box(size, at, R, **kw)
    make = objects.cylinder if shape == "cylinder" else objects.capsule
    return make(values["r"], values["l"], at, R, **kw)


def example(shape: str) -> str:
    return {
        "sphere": "sphere:r=0.035",
        "cylinder": "cylinder:r=0.025,l=0.12",
        "capsule": "capsule:r=0.02,l=0.08",
        "box": "box:size=0.05x0.05x0.08",
    }[shape]


def parse_object(spec, centre) -> GraspObject:
    """A GraspObject from a shape string or an ``[object]`` TOML file (module docstring).

    ``centre`` (3,) (m, in P) is the nominal centre when the spec gives none.
    """
    if not isinstance(spec, str):
        from ..objects import GraspObject

        if isinstance(spec, GraspObject):
            return spec
        raise InputError(f"object: expected a shape string or a GraspObject, got {spec!r}")
    if spec.endswith(".toml"):
        return _from_toml(Path(spec), centre)
    shape, _, rest = spec.partition(":")
    values: dict = {}
    for item in filter(None, rest.split(",")):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or key not in _KEYS:
            raise InputError(
                f"--object: expected key=value with a key among {', '.join(sorted(_KEYS))}, got "
                f"{item!r}; e.g. sphere:r=0.035,at=-0.01x0.075x-0.06"
            )
        nums = _number_list(text.strip(), key)
        values[key] = nums[0] if key in ("r", "l", "mass") and len(nums) == 1 else nums
    return build(shape.strip(), values, centre)


def _from_toml(path: Path, centre):
    try:
        data = tomllib.loads(path.read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"--object {path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"--object {path.name}: malformed TOML: {exc}") from None
    table = data.get("object")
    if not isinstance(table, dict) or "shape" not in table:
        raise InputError(f"--object {path.name}: expected an [object] table with 'shape'")
    unknown = set(table) - set(_TOML) - {"shape", "name"}
    if unknown:
        raise InputError(
            f"--object {path.name}: unknown key(s) {', '.join(sorted(unknown))} in [object]; "
            f"expected shape, {', '.join(_TOML)}"
        )
    values = {_TOML[k]: v for k, v in table.items() if k in _TOML}
    return build(str(table["shape"]), values, centre)
