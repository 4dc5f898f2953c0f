"""Signed distance between two collision shapes, by coal (the maintained hpp-fcl).

Every geometric query of :mod:`synergrasp.objects` goes through :func:`proximity`: one code path
for primitives and meshes alike (coal's GJK/EPA for convex pairs, its bounding-volume hierarchy
for non-convex meshes). No distance code of our own.

How each :class:`~synergrasp.model.geometry.Geom` becomes a coal shape (coal's sizes are full
lengths, MuJoCo's and ours half lengths, hence the factors of two):

- sphere ``(r,)`` -> ``coal.Sphere(r)``; capsule / cylinder ``(r, h)`` -> ``coal.Capsule(r, 2h)``
  / ``coal.Cylinder(r, 2h)`` (axis along the shape's z); box ``(hx, hy, hz)`` ->
  ``coal.Box(2hx, 2hy, 2hz)``;
- mesh: a convex mesh (or any mesh with ``convex=True``: a link mesh, which MuJoCo too collides as
  its convex hull) -> ``coal.Convex`` of its hull, whose penetration depth is exact (EPA); a
  non-convex mesh -> ``coal.BVHModelOBBRSS``, whose distance is exact when the shapes are apart
  but whose penetration is measured below the nearest triangle only (coal's BVH-shape query), so
  for a non-convex object the search stops links at the surface (closing) rather than trusting a
  deep penetration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model.geometry import Geom, GeomKind


def _coal():
    try:
        import coal  # pyright: ignore[reportMissingImports]  # under cmeel.prefix (a .pth path pyright does not follow)
    except ImportError:  # pragma: no cover - the objects extra is part of 'all'
        raise InputError(
            "contacts from geometry: the collision library 'coal' is not installed; install "
            "synergrasp[objects]"
        ) from None
    return coal


@dataclass(frozen=True)
class Proximity:
    """The signed distance between shapes A and B and its witness points (all in P, m).

    Attributes
    ----------
    distance : float
        Signed distance (m): > 0 apart, < 0 penetrating (minus the penetration depth).
    p_A, p_B : ndarray (3,)
        Witness points on the surfaces of A and B (m, in P); for touching shapes they coincide.
    n : ndarray (3,)
        Unit normal from A towards B (in P): ``p_B - p_A = distance * n``. With A a finger link and
        B the object it is the object's inward normal at ``p_B``, the contact normal of
        :mod:`synergrasp.model.contacts`.
    """

    distance: float
    p_A: np.ndarray
    p_B: np.ndarray
    n: np.ndarray


#: GJK convergence tolerance given to coal (its default 1e-6 leaves normals against a cylinder
#: 1e-5 off their exact direction; 1e-10 puts them within 1e-9). EPA (penetration) keeps coal's
#: default: tightening it made deep penetrations (20-30 mm) jump by 10 mm between tolerances.
GJK_TOLERANCE = 1e-10

_MESH_CACHE: dict[tuple[int, int, bool], tuple] = {}


def _is_convex(V: np.ndarray, F: np.ndarray) -> bool:
    """True if the closed mesh (V, F) is convex (trimesh's test)."""
    import trimesh

    return bool(trimesh.Trimesh(V, F, process=False).is_convex)


def _mesh_shape(coal, geom: Geom, convex: bool | None):
    key = (id(geom.vertices), id(geom.faces), bool(convex))
    hit = _MESH_CACHE.get(key)
    if hit is not None and hit[0] is geom.vertices:
        return hit[2]
    V, F = np.asarray(geom.vertices, float), np.asarray(geom.faces, np.int64)
    if convex is None:
        convex = _is_convex(V, F)
    if convex:
        pts = coal.StdVec_Vec3s()
        for v in V:
            pts.append(v)
        shape = coal.Convex.convexHull(pts, False, "")
    else:
        shape = coal.BVHModelOBBRSS()
        shape.beginModel(len(F), len(V))
        shape.addVertices(V)
        shape.addTriangles(F)
        shape.endModel()
    if len(_MESH_CACHE) > 256:
        _MESH_CACHE.clear()
    _MESH_CACHE[key] = (geom.vertices, geom.faces, shape)
    return shape


def coal_shape(geom: Geom, convex: bool | None = None):
    """The coal collision geometry of ``geom`` (in its own frame G); see the module docstring.

    ``convex`` applies to meshes: ``True`` collides the convex hull, ``False`` the triangles,
    ``None`` (default) decides by testing the mesh. Mesh shapes are cached per vertex array.
    """
    coal = _coal()
    s = geom.size
    if geom.kind is GeomKind.SPHERE:
        return coal.Sphere(float(s[0]))
    if geom.kind is GeomKind.CAPSULE:
        return coal.Capsule(float(s[0]), 2.0 * float(s[1]))
    if geom.kind is GeomKind.CYLINDER:
        return coal.Cylinder(float(s[0]), 2.0 * float(s[1]))
    if geom.kind is GeomKind.BOX:
        return coal.Box(*(2.0 * s).tolist())
    return _mesh_shape(coal, geom, convex)


def proximity(A: Geom, B: Geom, shape_A=None, shape_B=None) -> Proximity:
    """Signed distance and witness points of shapes ``A`` and ``B``, both placed in P.

    Parameters
    ----------
    A, B : Geom
        Shapes whose ``X_FG`` is their pose in the palm frame P (see :meth:`Geom.placed`).
    shape_A, shape_B : optional
        Their coal geometries, if already built (:func:`coal_shape`); built here otherwise.

    Returns
    -------
    Proximity
        Distance (m), witness points (3,) in P, normal from A to B.
    """
    coal = _coal()
    gA = coal_shape(A) if shape_A is None else shape_A
    gB = coal_shape(B) if shape_B is None else shape_B
    TA = coal.Transform3s(A.X_FG[:3, :3], A.X_FG[:3, 3])
    TB = coal.Transform3s(B.X_FG[:3, :3], B.X_FG[:3, 3])
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = GJK_TOLERANCE
    res = coal.DistanceResult()
    d = float(coal.distance(gA, TA, gB, TB, req, res))
    p_A = np.array(res.getNearestPoint1(), float)
    p_B = np.array(res.getNearestPoint2(), float)
    n = np.array(res.normal, float)
    norm = float(np.linalg.norm(n))
    if not np.isfinite(norm) or norm < 0.5:  # coal leaves it unset only in degenerate cases
        gap = p_B - p_A
        g = float(np.linalg.norm(gap))
        n = gap / g * np.sign(d) if g > 0 and d != 0 else np.array([0.0, 0.0, 1.0])
    else:
        n = n / norm
    return Proximity(d, p_A, p_B, n)
