"""Collision shapes: the geometry of a hand's links and of an object, as plain values.

One vocabulary for both sides of a contact query (the hand loaders fill it from URDF / MJCF
``<collision>`` and ``<geom>`` elements; the objects layer builds it from a grasp file's
``[object]`` table). Sizes follow MuJoCo's conventions (half sizes, the axis of a capsule or a
cylinder along the shape's own z), so that a model file's numbers pass through unchanged.

A :class:`Geom` is placed by ``X_FG`` (4, 4): the pose of the shape's frame G in the frame F it
is attached to (a link frame L for a hand, the palm frame P for an object), in m.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_array, check_transform
from ..errors import InputError


class GeomKind(enum.Enum):
    """The shape of a :class:`Geom`; ``value`` is the name in grasp files and JSON."""

    SPHERE = "sphere"
    CAPSULE = "capsule"
    CYLINDER = "cylinder"
    BOX = "box"
    MESH = "mesh"


#: Number of size parameters of each kind (m): sphere (radius,); capsule and cylinder
#: (radius, half-length along z); box (half-extents along x, y, z); mesh none.
SIZE_COUNT = {
    GeomKind.SPHERE: 1,
    GeomKind.CAPSULE: 2,
    GeomKind.CYLINDER: 2,
    GeomKind.BOX: 3,
    GeomKind.MESH: 0,
}


@dataclass(frozen=True, eq=False)
class Geom:
    """A collision shape in its own frame G.

    Attributes
    ----------
    kind : GeomKind
    size : ndarray (SIZE_COUNT[kind],)
        Positive half sizes (m), MuJoCo's convention (see :data:`SIZE_COUNT`).
    X_FG : ndarray (4, 4)
        Pose of G in the frame F the shape is attached to (m); identity by default.
    vertices : ndarray (V, 3) or None
        Mesh vertices in G (m); meshes only.
    faces : ndarray (T, 3) of int or None
        Mesh triangles (vertex indices, counter-clockwise seen from outside); meshes only.
    name : str
        The model file's name of the shape, for messages.
    """

    kind: GeomKind
    size: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X_FG: np.ndarray = field(default_factory=lambda: np.eye(4))
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    name: str = ""

    def __post_init__(self):
        kind = GeomKind(self.kind)
        label = f"geom {self.name!r}" if self.name else f"{kind.value} geom"
        size = check_array(self.size, f"{label} size", (SIZE_COUNT[kind],))
        if np.any(size <= 0):
            raise InputError(f"{label} size: expected positive half sizes (m), got {size.tolist()}")
        X = check_transform(self.X_FG, f"{label} pose")
        if kind is GeomKind.MESH:
            if self.vertices is None or self.faces is None:
                raise InputError(f"{label}: expected vertices and faces for a mesh, got none")
            V = check_array(self.vertices, f"{label} vertices", (None, 3))
            F = np.asarray(self.faces)
            if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
                raise InputError(f"{label} faces: expected an integer array (T, 3), got {F.shape}")
            if F.size == 0 or F.min() < 0 or F.max() >= len(V):
                raise InputError(
                    f"{label} faces: expected vertex indices in 0..{len(V) - 1}, got "
                    f"{'no faces' if F.size == 0 else f'{F.min()}..{F.max()}'}"
                )
            object.__setattr__(self, "vertices", V)
            object.__setattr__(self, "faces", F.astype(np.int64))
        elif self.vertices is not None or self.faces is not None:
            raise InputError(f"{label}: vertices and faces are for meshes only")
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "X_FG", X)

    def placed(self, X_PF) -> Geom:
        """The same shape with its pose expressed in P, given the pose ``X_PF`` (4, 4) of F."""
        return Geom(
            self.kind,
            self.size,
            np.asarray(X_PF, float) @ self.X_FG,
            self.vertices,
            self.faces,
            self.name,
        )
