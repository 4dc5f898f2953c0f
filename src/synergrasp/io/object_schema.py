"""The grasp-file schema of the object (``[object]``, with its shape and mass) and of contacts
from geometry (``[contact_search]``); part of :class:`~synergrasp.io.grasp_schema.GraspFile`."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .schema_base import Vec3, _finite, _Model

_SHAPE_KEYS = {
    "sphere": {"radius"},
    "cylinder": {"radius", "length"},
    "capsule": {"radius", "length"},
    "box": {"size"},
    "mesh": {"mesh"},
}


class ObjectSpec(_Model):
    """The object: its centre E (moments are taken about it) and optionally its shape and mass."""

    centre: Vec3 | None = Field(
        None,
        description="Object centre E in the palm frame P (m); required without a shape, "
        "default the centre of mass with one.",
    )
    radius: float | None = Field(
        None,
        gt=0,
        description="Radius (m) of a sphere, cylinder or capsule; without a shape, "
        "the size of the sphere drawn (not in the model).",
    )
    name: str = Field("", description="A label for reports.")
    shape: Literal["sphere", "cylinder", "box", "capsule", "mesh"] | None = Field(
        None, description="The object's shape, for contacts from geometry and drawing."
    )
    length: float | None = Field(
        None,
        gt=0,
        description="Full length (m) of a cylinder or of a capsule's straight part, "
        "along the object's z axis.",
    )
    size: Vec3 | None = Field(None, description="Edge lengths (m) of a box along x, y, z of O.")
    mesh: str | None = Field(
        None, description="Triangle mesh file (STL, OBJ, PLY), relative to the grasp file."
    )
    mesh_scale: float = Field(1.0, gt=0, description="Factor from the mesh file's units to m.")
    position: Vec3 = Field([0.0, 0.0, 0.0], description="Origin of the object frame O in P (m).")
    rotation: Annotated[list[Vec3], Field(min_length=3, max_length=3)] | None = Field(
        None, description="R_PO: rows of the rotation of O in P (identity if not given)."
    )
    mass: float | None = Field(
        None, ge=0, description="Mass (kg); gravity then adds to forces.w_E."
    )
    centre_of_mass: Vec3 | None = Field(
        None,
        description="Centre of mass in O (m); default O's origin (a closed mesh: its "
        "volume centroid).",
    )
    gravity: Vec3 = Field(
        [0.0, 0.0, -9.80665], description="Gravity in P (m/s^2); the default has P's z up."
    )

    _check = field_validator(
        "centre",
        "radius",
        "size",
        "position",
        "rotation",
        "centre_of_mass",
        "gravity",
        "length",
        "mass",
        "mesh_scale",
    )(lambda v: _finite(v) if v is not None else v)

    @model_validator(mode="after")
    def _shape_keys(self):
        given = {k for k in ("radius", "length", "size", "mesh") if getattr(self, k) is not None}
        if self.shape is None:
            placed = {"length", "size", "mesh", "centre_of_mass"} & (given | self.model_fields_set)
            placed |= {"position", "rotation"} & self.model_fields_set
            if self.centre is None:
                raise ValueError("expected 'centre' (or a 'shape' whose centre of mass it is)")
            if placed:
                raise ValueError(f"{', '.join(sorted(placed))} need a 'shape'")
            return self
        need = _SHAPE_KEYS[self.shape]
        if need - given:
            raise ValueError(f"a {self.shape} needs {', '.join(sorted(need - given))}")
        if given - need:
            raise ValueError(f"a {self.shape} takes no {', '.join(sorted(given - need))}")
        return self


class ContactSearchSpec(_Model):
    """Contacts from the geometry of the hand and the object, instead of a [[contacts]] list."""

    mode: Literal["geometry", "close"] = Field(
        description="'geometry': contacts where links touch the object at the posture; 'close': "
        "close the hand from the posture until its links touch."
    )
    synergy: int | None = Field(
        None, ge=1, description="Close along this synergy (1-based column of the synergy matrix)."
    )
    direction: list[float] | None = Field(
        None, description="Close along this direction in the hand's coordinates (rad)."
    )
    sign: Literal[1, -1] | None = Field(
        None, description="Closing sign; default the one that brings the links to the object."
    )
    tolerance: float = Field(
        5e-4,
        gt=0,
        description="A link touches within this distance of the object, either side (m).",
    )
    max_travel: float = Field(
        math.pi / 2, gt=0, description="Largest move of any coordinate while closing (rad)."
    )
    palm_contacts: bool = Field(
        False,
        description="A model-file hand: the palm's links (moved by no joint) give contacts "
        "too (a power grasp); otherwise they are collided and reported only.",
    )

    _check = field_validator("direction", "tolerance", "max_travel")(
        lambda v: _finite(v) if v is not None else v
    )

    @model_validator(mode="after")
    def _how(self):
        if self.mode == "close" and (self.synergy is None) == (self.direction is None):
            raise ValueError("mode 'close' needs exactly one of 'synergy' or 'direction'")
        extra = {"synergy", "direction", "sign", "max_travel"} & self.model_fields_set
        if self.mode == "geometry" and extra:
            raise ValueError(f"mode 'geometry' takes no {', '.join(sorted(extra))}")
        return self
