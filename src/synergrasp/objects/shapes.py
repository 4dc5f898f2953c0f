"""Objects to grasp: a collision shape placed in the palm frame, with optional mass.

:class:`GraspObject` is one :class:`~synergrasp.model.geometry.Geom` (sphere, cylinder, box,
capsule or triangle mesh) whose ``X_FG`` is the pose ``X_PO`` of the object frame O in the palm
frame P, plus an optional mass and centre of mass, from which gravity gives the wrench
``w_E = G f`` the contact forces must exert (:meth:`GraspObject.w_E`). The object centre E about which
moments are taken is the centre of mass unless given.

Meshes are read with ``trimesh`` (STL, OBJ, PLY, ...): :func:`mesh_geom`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import cast

import numpy as np

from ..checks import check_nonnegative, check_transform, check_vector
from ..errors import InputError
from ..model.geometry import Geom, GeomKind
from ..model.sanity import check_size

#: Standard gravity (m/s^2).
G0 = 9.80665


def pose(p_PO=(0.0, 0.0, 0.0), R_PO=None) -> np.ndarray:
    """The pose ``X_PO`` (4, 4) of position ``p_PO`` (3,) m and rotation ``R_PO`` (3, 3)."""
    X = np.eye(4)
    X[:3, 3] = check_vector(p_PO, "object position", 3)
    if R_PO is not None:
        X[:3, :3] = np.asarray(R_PO, float)
    return check_transform(X, "object pose")


def mesh_geom(path, scale: float = 1.0, X_PO=None, name: str = "") -> Geom:
    """A mesh :class:`Geom` read by trimesh from ``path`` (STL, OBJ, PLY, ...).

    ``scale`` multiplies the file's coordinates (0.001 for a file in mm) to give metres.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputError(f"object mesh: file {str(path)!r} not found; give a path to a mesh file")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError(f"object mesh {path.name!r}: cannot read it as a mesh ({exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"object mesh {path.name!r}: expected triangles, got none")
    scale = float(scale)
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"object mesh scale: expected a number > 0, got {scale}")
    return Geom(
        GeomKind.MESH,
        np.zeros(0),
        np.eye(4) if X_PO is None else X_PO,
        np.asarray(mesh.vertices, float) * scale,
        np.asarray(mesh.faces, np.int64),
        name or path.stem,
    )


def _mesh_centre_of_mass(geom: Geom) -> np.ndarray:
    import trimesh

    mesh = trimesh.Trimesh(geom.vertices, geom.faces, process=False)
    if not mesh.is_watertight:
        raise InputError(
            f"object {geom.name or 'mesh'!r}: the mesh is not closed, so its centre of mass is "
            "undefined; give the object's centre_of_mass or centre"
        )
    return np.asarray(mesh.center_mass, float)


def _extent(g: Geom) -> float:
    """The largest extent (m) of a shape: a diameter, a length or a bounding-box diagonal."""
    if g.kind is GeomKind.MESH:
        V = cast(np.ndarray, g.vertices)  # a mesh Geom always has vertices (Geom checks it)
        return float(np.linalg.norm(np.ptp(V, axis=0)))
    if g.kind is GeomKind.BOX:
        return float(2.0 * np.linalg.norm(g.size))
    if g.kind is GeomKind.SPHERE:
        return float(2.0 * g.size[0])
    r, h = g.size
    return float(2.0 * (h + r) if g.kind is GeomKind.CAPSULE else 2.0 * max(h, r))


@dataclass(frozen=True, eq=False)
class GraspObject:
    """An object in the palm frame P.

    Attributes
    ----------
    geom : Geom
        Its shape; ``geom.X_FG`` is ``X_PO``, the object frame O in P (m).
    mass : float or None
        Mass (kg); with it, gravity contributes to :meth:`wrench`.
    p_OCoM : ndarray (3,) or None
        Centre of mass in O (m); default the origin of O for primitives (their centre) and the
        volume centroid of a closed mesh.
    p_PE : ndarray (3,) or None
        Object centre E in P (m) about which moments are taken; default the centre of mass.
    name : str
    """

    geom: Geom
    mass: float | None = None
    p_OCoM: np.ndarray | None = None
    p_PE: np.ndarray | None = None
    name: str = ""

    def __post_init__(self):
        if not isinstance(self.geom, Geom):
            raise InputError(f"object geom: expected a Geom, got {type(self.geom).__name__}")
        if self.mass is not None:
            object.__setattr__(self, "mass", check_nonnegative(self.mass, "object mass"))
        if self.p_OCoM is not None:
            object.__setattr__(
                self, "p_OCoM", check_vector(self.p_OCoM, "object centre of mass", 3)
            )
        if self.p_PE is not None:
            object.__setattr__(self, "p_PE", check_vector(self.p_PE, "object centre", 3))
        check_size(_extent(self.geom), f"object {self.name or self.geom.kind.value!r}")

    @property
    def X_PO(self) -> np.ndarray:
        """Pose (4, 4) of the object frame O in P (m)."""
        return self.geom.X_FG

    @cached_property
    def p_PCoM(self) -> np.ndarray:
        """Centre of mass (3,) in P (m); a mesh's is computed once (trimesh's mass properties)."""
        p_O = self.p_OCoM
        if p_O is None:
            p_O = (
                _mesh_centre_of_mass(self.geom) if self.geom.kind is GeomKind.MESH else np.zeros(3)
            )
        return self.X_PO[:3, :3] @ p_O + self.X_PO[:3, 3]

    @property
    def centre(self) -> np.ndarray:
        """The object centre E (3,) in P (m): ``p_PE`` if given, else the centre of mass."""
        return self.p_PE if self.p_PE is not None else self.p_PCoM

    def w_E(self, g_P=(0.0, 0.0, -G0)) -> np.ndarray:
        """The wrench w_E (6,) the contact forces must exert to hold the object against gravity.

        In the convention of (1), ``w_E = G f``: the force (N) then moment about E (N·m), in P,
        that the contacts apply. Gravity applies ``m g`` at the centre of mass, so
        ``w_E = -(m g, (p_CoM - p_E) × m g)``; the moment is zero when E is the centre of mass.
        ``g_P`` (3,) is gravity in P (m/s^2); the default assumes P's z axis points up. Zero
        without a mass.
        """
        g = check_vector(g_P, "gravity", 3)
        if self.mass is None:
            return np.zeros(6)
        f = self.mass * g
        return -np.concatenate([f, np.cross(self.p_PCoM - self.centre, f)])

    def surface(self, resolution: int = 3) -> tuple[np.ndarray, np.ndarray]:
        """The object's surface as triangles in P (:func:`geom_surface` of its shape)."""
        return geom_surface(self.geom, resolution)


def geom_surface(geom: Geom, resolution: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A shape's surface as triangles for drawing: vertices (V, 3) in F (m), faces (T, 3).

    Primitives are tessellated by trimesh (an icosphere of subdivision ``resolution``, cylinders
    and capsules with ``8 * resolution`` segments); meshes are their own triangles. The vertices
    are placed by ``geom.X_FG``.
    """
    import trimesh

    g, s = geom, geom.size
    if g.kind is GeomKind.MESH:
        V, F = g.vertices, g.faces
    else:
        if g.kind is GeomKind.SPHERE:
            m = trimesh.creation.icosphere(subdivisions=resolution, radius=s[0])
        elif g.kind is GeomKind.CAPSULE:
            m = trimesh.creation.capsule(height=2 * s[1], radius=s[0], count=[8 * resolution] * 2)
        elif g.kind is GeomKind.CYLINDER:
            m = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=8 * resolution)
        else:
            m = trimesh.creation.box(extents=2 * s)
        V, F = np.asarray(m.vertices, float), np.asarray(m.faces, int)
    X = g.X_FG
    return V @ X[:3, :3].T + X[:3, 3], np.asarray(F, int)


def sphere(radius: float, p_PO=(0.0, 0.0, 0.0), R_PO=None, **kw) -> GraspObject:
    """A sphere of ``radius`` (m) centred at ``p_PO`` (3,) in P (m), frame rotated by ``R_PO``."""
    return GraspObject(
        Geom(GeomKind.SPHERE, np.array([radius]), pose(p_PO, R_PO), name="sphere"), **kw
    )


def cylinder(radius: float, length: float, p_PO=(0.0, 0.0, 0.0), R_PO=None, **kw) -> GraspObject:
    """A cylinder of ``radius`` and full ``length`` (m), axis the z of ``R_PO`` (3, 3)."""
    g = Geom(GeomKind.CYLINDER, np.array([radius, length / 2]), pose(p_PO, R_PO), name="cylinder")
    return GraspObject(g, **kw)


def capsule(radius: float, length: float, p_PO=(0.0, 0.0, 0.0), R_PO=None, **kw) -> GraspObject:
    """A capsule of ``radius`` and straight part ``length`` (m), axis the z of ``R_PO``."""
    g = Geom(GeomKind.CAPSULE, np.array([radius, length / 2]), pose(p_PO, R_PO), name="capsule")
    return GraspObject(g, **kw)


def box(size, p_PO=(0.0, 0.0, 0.0), R_PO=None, **kw) -> GraspObject:
    """A box of edge lengths ``size`` (3,) (m) along O's axes, centred at ``p_PO``."""
    half = check_vector(size, "box size", 3) / 2
    return GraspObject(Geom(GeomKind.BOX, half, pose(p_PO, R_PO), name="box"), **kw)
