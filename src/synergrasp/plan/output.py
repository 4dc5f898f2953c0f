"""The planner's grasps as grasp files, and re-evaluating a grasp file's quality.

A planned grasp is written as an ordinary grasp file (:mod:`synergrasp.io.grasp_schema`): the
template file's hand, synergies, stiffness and forces tables, the closed posture as explicit
``[posture] values``, and every
contact explicit (point and frame ``R_PC``), so that loading it rebuilds the same
:class:`~synergrasp.model.grasp.Grasp` without a contact search. Floats are written by
``tomli_w`` with Python's shortest round-trip representation, so the file's numbers are the
model's numbers bit for bit. The object's shape and pose (``X_PO``) go into a comment and into
``ranking.json`` beside the files.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..forces.closure import force_closure
from ..io.grasp_file import load_grasp
from .quality import get_quality


def _rebased(path: str, base_dir: Path, out_dir: Path) -> str:
    """A grasp file's relative ``path`` (from ``base_dir``) as seen from ``out_dir``; package
    references (``pkg://``) and absolute paths unchanged."""
    if "://" in path or Path(path).is_absolute():
        return path
    return os.path.relpath((Path(base_dir) / path).resolve(), Path(out_dir).resolve())


def _rel_csv(gf, base_dir: Path, out_dir: Path) -> dict:
    """The ``[synergies]`` table with its files (``csv``, ``file``) relative to ``out_dir``."""
    data = gf.synergies.model_dump(exclude_none=True, exclude_unset=True)
    for key in ("csv", "file"):
        if data.get(key) is not None:
            data[key] = _rebased(data[key], base_dir, out_dir)
    return data


def _hand_table(gf, base_dir: Path, out_dir: Path) -> dict:
    """The ``[hand]`` table with a model file's path relative to ``out_dir``."""
    data = gf.hand.model_dump(exclude_none=True, exclude_unset=True)
    if data.get("file") is not None:
        data["file"] = _rebased(data["file"], base_dir, out_dir)
    return data


def object_table(obj, gravity, name: str = "") -> dict | None:
    """The grasp file's ``[object]`` table of a primitive :class:`GraspObject` (shape, sizes,
    pose, mass): loading it rebuilds the same object, its centre and its weight; None for a
    mesh (the grasp file then gives the centre, and ``w_E`` the weight)."""
    from ..model.geometry import GeomKind

    g, s = obj.geom, obj.geom.size
    kind = g.kind
    t: dict = {"name": name or obj.name or kind.value, "shape": kind.value}
    if kind is GeomKind.SPHERE:
        t["radius"] = float(s[0])
    elif kind in (GeomKind.CYLINDER, GeomKind.CAPSULE):
        t["radius"], t["length"] = float(s[0]), float(2.0 * s[1])
    elif kind is GeomKind.BOX:
        t["size"] = [float(2.0 * v) for v in s]
    else:  # a mesh: its file is not ours to copy; the centre only, the weight in w_E
        return None
    t["position"] = [float(v) for v in g.X_FG[:3, 3]]
    t["rotation"] = [[float(v) for v in row] for row in g.X_FG[:3, :3]]
    if obj.mass is not None:
        t["mass"] = float(obj.mass)
        t["gravity"] = [float(v) for v in gravity]
    if obj.p_OCoM is not None:
        t["centre_of_mass"] = [float(v) for v in obj.p_OCoM]
    if obj.p_PE is not None:
        t["centre"] = [float(v) for v in obj.p_PE]
    return t


def grasp_file_data(
    gf, grasp, obj, gravity, template_w_E, base_dir: Path, out_dir: Path, name: str, note: str
) -> dict:
    """The TOML tables (a dict) of ``grasp`` on the template :class:`GraspFile` ``gf``: the
    object's table (its weight is added to ``template_w_E`` (6,) by the loader, as the planner
    did)."""
    forces = gf.forces.model_dump(exclude_none=True)
    forces["f_max"] = float(grasp.f_max)
    # only what the template set: an unset k_ss lets the loader take a model file's joint
    # stiffness, as the planner's template did (synergrasp.plan.template)
    stiffness = gf.stiffness.model_dump(exclude_none=True, exclude_unset=True)
    stiffness.pop("C_s", None)  # one row per contact of the template: not this grasp's
    contacts = [
        {
            **({"finger": c.finger} if c.finger else {}),  # a tree link is named by itself
            "link": c.link if isinstance(c.link, str) else int(c.link),
            "type": c.type.value,
            "point": [float(v) for v in c.p_PC],
            "frame": [[float(v) for v in row] for row in c.R_PC],
        }
        for c in grasp.resolved_contacts
    ]
    table = object_table(obj, gravity)
    w_E = template_w_E if table is not None else grasp.w_E
    forces["w_E"] = [float(v) for v in w_E]
    if table is None:
        table = {"centre": [float(v) for v in grasp.p_PE], "name": obj.name or "mesh"}
    return {
        "name": name,
        "description": note,
        "hand": _hand_table(gf, base_dir, out_dir),
        "posture": {
            "values": [float(v) for v in grasp.posture],
            "fit_note": "closed by synergrasp plan",
        },
        "object": table,
        "synergies": _rel_csv(gf, base_dir, out_dir),
        "stiffness": stiffness,
        "forces": forces,
        "contacts": contacts,
    }


def write_grasp_file(path: Path, data: dict, header: str) -> None:
    """Write ``data`` as TOML to ``path`` (atomically), ``header`` as comment lines on top."""
    import tomli_w

    from ..io.atomic import atomic_write_bytes

    text = "".join(f"# {line}\n" for line in header.splitlines()) + tomli_w.dumps(data)
    atomic_write_bytes(Path(path), lambda tmp: tmp.write_text(text, "utf-8"))


def requality(grasp, quality, k: int) -> tuple[str, float | None, str]:
    """Re-score a grasp as the planner does: (status, value, reason) with ``k`` synergies."""
    q = get_quality(quality)
    closure = force_closure(grasp, first=k)
    if not closure.is_force_closure:
        return "not_closure", None, closure.reason
    score = q.score(grasp, k, closure, None)
    return ("ok" if score.value is not None else "no_quality"), score.value, score.reason


def reevaluate_file(path, quality, k: int) -> tuple[str, float | None, str]:
    """Load the grasp file ``path`` and :func:`requality` it."""
    return requality(load_grasp(path), quality, k)
