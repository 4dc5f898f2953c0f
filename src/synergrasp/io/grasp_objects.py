"""Grasp files' object shapes and contacts from geometry: the ``[object]`` shape keys and the
``[contact_search]`` table (built here; :mod:`.grasp_file` calls these).

``[object] shape = "sphere" | "cylinder" | "box" | "capsule" | "mesh"`` with ``radius``,
``length`` (full), ``size`` (box edge lengths), ``mesh = "path"`` (relative to the grasp file;
``mesh_scale`` to metres), ``position`` and ``rotation`` (R_PO) in P, and optionally ``mass``,
``centre_of_mass`` (in O) and ``gravity`` (in P). ``[contact_search] mode = "geometry"`` finds the
contacts at the posture; ``mode = "close"`` closes the hand from it along ``synergy`` (1-based)
or ``direction`` first (:func:`synergrasp.objects.close_hand`). The hand's link shapes are
:func:`synergrasp.objects.link_shapes`: its own, or for a DH hand capsules of ``[hand]
link_radius`` around its limbs; ``palm_contacts = true`` lets a model-file hand's palm give
contacts.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from ..errors import GraspFileError, SynergraspError
from ..model.contacts import ContactType
from ..model.hand import Hand
from .grasp_schema import GraspFile


@dataclass(frozen=True)
class SearchOutcome:
    """What ``[contact_search]`` found: the posture (n,) (rad) the contacts are at, the contacts,
    and the search's own result (a ``GeometryContacts`` or, closing, a ``ClosingResult``)."""

    posture: np.ndarray
    contacts: tuple
    result: object


def build_object(gf: GraspFile, base_dir: Path, source: str):
    """The :class:`~synergrasp.objects.GraspObject` of ``[object]``, or ``None`` without a shape."""
    spec = gf.object
    if spec.shape is None:
        return None
    from .. import objects

    R = None if spec.rotation is None else np.array(spec.rotation)
    kw = {
        "mass": spec.mass,
        "p_OCoM": None if spec.centre_of_mass is None else np.array(spec.centre_of_mass),
        "p_PE": None if spec.centre is None else np.array(spec.centre),
        "name": spec.name,
    }
    # ObjectSpec's validator requires each shape's keys (radius, length, size, mesh)
    radius, length = cast(float, spec.radius), cast(float, spec.length)
    try:
        p = spec.position
        if spec.shape == "sphere":
            return objects.sphere(radius, p, R, **kw)
        if spec.shape == "cylinder":
            return objects.cylinder(radius, length, p, R, **kw)
        if spec.shape == "capsule":
            return objects.capsule(radius, length, p, R, **kw)
        if spec.shape == "box":
            return objects.box(spec.size, p, R, **kw)
        geom = objects.mesh_geom(
            base_dir / cast(str, spec.mesh), spec.mesh_scale, objects.shapes.pose(p, R)
        )
        obj = objects.GraspObject(geom, **kw)
        obj.centre  # noqa: B018  (an open mesh without a centre fails here)
        return obj
    except SynergraspError as exc:
        raise GraspFileError(f"{source}: object: {exc}") from None


def object_w_E(gf: GraspFile, obj) -> np.ndarray:
    """Gravity's share of w_E (6,) (N, N·m): zero without ``mass`` (see ``GraspObject.w_E``)."""
    spec = gf.object
    if spec.mass is None:
        return np.zeros(6)
    if obj is not None:
        return obj.w_E(spec.gravity)
    return np.concatenate([-spec.mass * np.array(spec.gravity), np.zeros(3)])


def search_contacts(gf: GraspFile, hand: Hand, obj, x, S_full, source: str) -> SearchOutcome:
    """Run ``[contact_search]`` from posture ``x`` (n,) (rad); errors name the file and field."""
    from .. import objects

    cs = gf.contact_search
    if cs is None:
        raise GraspFileError(
            f"{source}: contact_search: expected a [contact_search] table, got none"
        )
    t = ContactType.parse(gf.forces.contact_type)
    shapes = objects.link_shapes(hand, gf.hand.link_radius, cs.palm_contacts)
    try:
        if cs.mode == "geometry":
            res = objects.contacts_from_geometry(shapes(x), obj, cs.tolerance, t)
            found, posture = res, x
        else:
            if cs.synergy is not None:
                if cs.synergy > S_full.shape[1]:
                    raise GraspFileError(
                        f"{source}: contact_search.synergy: expected 1..{S_full.shape[1]}, "
                        f"got {cs.synergy}"
                    )
                d = S_full[:, cs.synergy - 1]
            else:
                direction = cast(list[float], cs.direction)  # mode 'close': synergy or direction
                if len(direction) != hand.n:
                    raise GraspFileError(
                        f"{source}: contact_search.direction: expected {hand.n} numbers (one "
                        f"per coordinate), got {len(direction)}"
                    )
                d = np.array(direction)
            closing = objects.close_hand(
                hand, shapes, obj, x, d, cs.tolerance, t, max_travel=cs.max_travel, sign=cs.sign
            )
            res, posture = closing.contacts, closing.posture
            found = closing
    except GraspFileError:
        raise
    except SynergraspError as exc:
        raise GraspFileError(f"{source}: contact_search: {exc}") from None
    if res.penetrating:
        raise GraspFileError(
            f"{source}: contact_search: links penetrate the object beyond the tolerance of "
            f"{cs.tolerance * 1e3:.3g} mm: {res.describe_penetration()}; move the object, open "
            "the posture or use mode = 'close'"
        )
    if not res.contacts:
        near = min(res.links, key=lambda ld: ld.distance)
        raise GraspFileError(
            f"{source}: contact_search: no link touches the object (nearest: {near.name}, "
            f"{near.distance * 1e3:.3g} mm away); move the object or use mode = 'close'"
        )
    return SearchOutcome(posture, res.contacts, found)
