"""Closed-form signed distances between capsules (a hand's links) and primitive objects.

The closing asks for the distance of some 15 link capsules to the object at hundreds of
postures per candidate; coal (:mod:`.collision`) answers each pair in tens of microseconds of
Python overhead. For a capsule (segment ``a b`` (..., 3) in P, radius ``r``, m) against a sphere,
a capsule, a box or a cylinder the signed distance has an exact formula, evaluated here on whole
arrays of segments at once (any leading shape ``...``); coal stays for meshes and is the
independent cross-check of every formula (``tests/test_distance.py``: closed form vs coal to
1e-9 m on seeded random configurations).

Every function returns :class:`SegmentDistances`: the signed distance ``d`` (...,) (m; > 0 apart,
< 0 penetrating), the witness points ``p_link`` and ``p_obj`` (..., 3) on the two surfaces and
the unit normal ``n`` (..., 3) from the link to the object (``p_obj - p_link = d n``; with the
link as coal's shape A and the object as B these are coal's ``p_A``, ``p_B`` and normal), and
``deep`` (...,) bool: where the link's *axis segment* meets the object's solid the formula gives
only the bound ``d <= -r`` (it returns ``-r``) and the exact depth is coal's
(:func:`segment_distances` with ``exact=True`` asks coal for those entries only). The closing
compares distances with the band ``+-tolerance`` only, and ``-r < -tolerance``, so the bound
decides every comparison it makes.

- sphere (centre ``c``, radius ``R``): ``d = |c - q| - r - R``, ``q`` the point of ``a b``
  nearest ``c``; exact in penetration too (a capsule and a sphere are a segment and a point,
  inflated).
- capsule (segment ``a2 b2``, radius ``r2``): ``d = |q2 - q1| - r - r2`` with ``q1, q2`` the
  closest points of the two segments (Ericson, *Real-Time Collision Detection*, 5.1.9); exact
  in penetration too.
- box (half sizes ``h`` (3,) in its frame O): in O the squared distance of ``a + t (b - a)`` to
  the box is a convex piecewise quadratic in ``t``, whose pieces end where a coordinate crosses
  ``+-h_i``; its minimum is at an end of a piece or at a piece's stationary point, all of which
  are evaluated (15 candidates). ``d = sqrt(min) - r``.
- cylinder (radius ``R``, half length ``H``, axis O's z): the distance of ``a + t (b - a)`` to
  the solid cylinder is convex in ``t``; its minimiser is found by bisection on the sign of the
  derivative (50 halvings: ``t`` to 1e-15), then ``d = dist - r``; the search needs it only
  near the band (``cutoff``): farther, the distance to the capsule around the cylinder's axis
  is a lower bound that decides its comparisons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.geometry import Geom, GeomKind

#: Object kinds with a closed form against a capsule.
CLOSED_FORM = (GeomKind.SPHERE, GeomKind.CAPSULE, GeomKind.BOX, GeomKind.CYLINDER)
_BISECTIONS = 50
#: Squared distance (m^2) below which the axis segment counts as inside the object (1e-12 m).
_DEEP2 = 1e-24


@dataclass(frozen=True)
class SegmentDistances:
    """Signed distances of capsules to an object (see the module docstring for the fields)."""

    d: np.ndarray
    p_link: np.ndarray
    p_obj: np.ndarray
    n: np.ndarray
    deep: np.ndarray


def _dot(u, v):
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def _rotate_T(R, w):
    """``R^T w`` for rotations R (..., 3, 3) and vectors w (..., 3) (broadcast)."""
    return np.stack([_dot(R[..., :, j], w) for j in range(3)], -1)


def _rotate(R, w):
    """``R w`` for rotations R (..., 3, 3) and vectors w (..., 3) (broadcast)."""
    return np.stack([_dot(R[..., i, :], w) for i in range(3)], -1)


def _unit(w, dist):
    """``w / dist`` where ``dist > 0``, else P's z (a degenerate, measure-zero case)."""
    safe = np.where(dist > 0, dist, 1.0)[..., None]
    return np.where((dist > 0)[..., None], w / safe, np.array([0.0, 0.0, 1.0]))


def _finish(q_link, q_obj, r, r_obj, deep) -> SegmentDistances:
    """From the closest points of the axis segment and of the object's core shape."""
    w = q_obj - q_link
    dist = np.sqrt(_dot(w, w))
    n = _unit(w, dist)
    d = np.where(deep, -r, dist - r - r_obj)
    return SegmentDistances(d, q_link + np.asarray(r)[..., None] * n, q_obj - r_obj * n, n, deep)


def nearest_on_segments(a, b, c):
    """The point (..., 3) of each segment ``a b`` nearest ``c`` (..., 3) and its ``t`` (...,)."""
    u = b - a
    t = np.clip(_dot(c - a, u) / _dot(u, u), 0.0, 1.0)
    return a + t[..., None] * u, t


def segment_sphere(a, b, r, c, R: float) -> SegmentDistances:
    """Capsule ``a b`` (..., 3) of radius ``r`` against the sphere of centre ``c`` (..., 3), ``R`` (m)."""
    c = np.broadcast_to(np.asarray(c, float), np.shape(a))
    q, _ = nearest_on_segments(a, b, c)
    return _finish(q, c, r, R, np.zeros(np.shape(a)[:-1], bool))


def closest_between_segments(a1, b1, a2, b2):
    """Closest points ``q1`` on ``a1 b1`` and ``q2`` on ``a2 b2`` (..., 3) (Ericson 5.1.9;
    parallel segments take ``s = 0``). Both segments have nonzero length."""
    d1, d2, r0 = b1 - a1, b2 - a2, a1 - a2
    A, E, F = _dot(d1, d1), _dot(d2, d2), _dot(d2, r0)
    C, B = _dot(d1, r0), _dot(d1, d2)
    den = A * E - B * B
    par = den <= 1e-14 * A * E
    s = np.where(par, 0.0, np.clip((B * F - C * E) / np.where(par, 1.0, den), 0.0, 1.0))
    t = (B * s + F) / E
    s = np.where(t < 0, np.clip(-C / A, 0.0, 1.0), np.where(t > 1, np.clip((B - C) / A, 0, 1), s))
    t = np.clip(t, 0.0, 1.0)
    return a1 + s[..., None] * d1, a2 + t[..., None] * d2


def segment_capsule(a, b, r, a2, b2, r2: float) -> SegmentDistances:
    """Capsule ``a b`` (..., 3), radius ``r``, against the capsule ``a2 b2`` (..., 3), ``r2`` (m)."""
    shape = np.shape(a)
    q1, q2 = closest_between_segments(a, b, np.broadcast_to(a2, shape), np.broadcast_to(b2, shape))
    return _finish(q1, q2, r, r2, np.zeros(shape[:-1], bool))


def _in_frame(X_PO, a, b):
    """``a``, ``b`` (..., 3) in the frame of the pose(s) ``X_PO`` ((..., ) 4, 4)."""
    R, p = X_PO[..., :3, :3], X_PO[..., :3, 3]
    return _rotate_T(R, a - p), _rotate_T(R, b - p)


def _to_P(X_PO, v):
    return _rotate(X_PO[..., :3, :3], v) + X_PO[..., :3, 3]


def segment_box(a, b, r, X_PO, h) -> SegmentDistances:
    """Capsule ``a b`` (..., 3) in P, radius ``r``, against the box of half sizes ``h`` (3,) at
    pose ``X_PO`` ((..., ) 4, 4) (see the module docstring)."""
    h = np.asarray(h, float)
    pa, pb = _in_frame(X_PO, a, b)
    u = pb - pa
    with np.errstate(divide="ignore", invalid="ignore"):
        ends = np.concatenate([(-h - pa) / u, (h - pa) / u], axis=-1)  # (..., 6)
    ends = np.where(np.isfinite(ends), np.clip(ends, 0.0, 1.0), 0.0)
    T = np.sort(
        np.concatenate([np.zeros_like(ends[..., :1]), ends, np.ones_like(ends[..., :1])], -1), -1
    )
    lo, hi = T[..., :-1], T[..., 1:]  # (..., 7) pieces
    mid = 0.5 * (lo + hi)
    pm = pa[..., None, :] + mid[..., None] * u[..., None, :]  # (..., 7, 3)
    target = np.clip(pm, -h, h)  # +-h where outside, the coordinate itself inside
    out = np.abs(pm) > h
    uu = np.where(out, u[..., None, :] ** 2, 0.0).sum(-1)
    lin = np.where(out, u[..., None, :] * (pa[..., None, :] - target), 0.0).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(uu > 0, -lin / uu, mid)
    ts = np.clip(np.where(np.isfinite(ts), ts, mid), lo, hi)
    cand = np.concatenate([T, ts], -1)  # (..., 15)
    pc = pa[..., None, :] + cand[..., None] * u[..., None, :]
    f = ((pc - np.clip(pc, -h, h)) ** 2).sum(-1)
    k = np.argmin(f, -1)[..., None]
    t = np.take_along_axis(cand, k, -1)[..., 0]
    p = pa + t[..., None] * u
    q = np.clip(p, -h, h)
    deep = np.take_along_axis(f, k, -1)[..., 0] <= _DEEP2
    return _finish(_to_P(X_PO, p), _to_P(X_PO, q), r, 0.0, deep)


def _cylinder_point(p, R, H):
    """Nearest point (..., 3) of the solid cylinder (O's frame) to each point p (..., 3)."""
    rho = np.sqrt(p[..., 0] ** 2 + p[..., 1] ** 2)
    scale = np.where(rho > R, R / np.where(rho > 0, rho, 1.0), 1.0)
    return np.stack([p[..., 0] * scale, p[..., 1] * scale, np.clip(p[..., 2], -H, H)], -1)


def segment_cylinder(a, b, r, X_PO, R: float, H: float, cutoff=None) -> SegmentDistances:
    """Capsule ``a b`` (..., 3) in P, radius ``r``, against the solid cylinder of radius ``R``
    and half length ``H`` (axis O's z) at pose ``X_PO`` (4, 4) (see the module docstring).

    With ``cutoff`` (m), an entry whose lower bound (the distance to the capsule of radius
    ``R`` around the cylinder's axis, which contains the cylinder) exceeds ``cutoff`` keeps
    that bound (a value above ``cutoff``; its witnesses are the capsule's) and skips the
    bisection."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis = X_PO[..., :3, 2] * H
    out = segment_capsule(a, b, r, X_PO[..., :3, 3] - axis, X_PO[..., :3, 3] + axis, R)
    todo = np.ones(out.d.shape, bool) if cutoff is None else out.d <= cutoff
    if not np.any(todo):
        return out
    X_sub = np.broadcast_to(X_PO, todo.shape + (4, 4))[todo]
    pa, pb = _in_frame(X_sub, a[todo], b[todo])
    u = pb - pa
    lo, hi = np.zeros(len(pa)), np.ones(len(pa))
    for _ in range(_BISECTIONS):  # the derivative of the convex distance changes sign once
        m = 0.5 * (lo + hi)
        p = pa + m[:, None] * u
        slope = _dot(p - _cylinder_point(p, R, H), u)  # (1/2) d/dt of the squared distance
        up = slope > 0
        hi, lo = np.where(up, m, hi), np.where(up, lo, m)
    t = 0.5 * (lo + hi)
    cand = np.stack([np.zeros_like(t), t, np.ones_like(t)], -1)  # the ends where f is flat
    pc = pa[:, None, :] + cand[..., None] * u[:, None, :]
    f = ((pc - _cylinder_point(pc, R, H)) ** 2).sum(-1)
    k = np.argmin(f, -1)[:, None]
    t = np.take_along_axis(cand, k, -1)[:, 0]
    p = pa + t[:, None] * u
    deep = np.take_along_axis(f, k, -1)[:, 0] <= _DEEP2
    rr = np.broadcast_to(np.asarray(r, float), todo.shape)[todo]
    sub = _finish(_to_P(X_sub, p), _to_P(X_sub, _cylinder_point(p, R, H)), rr, 0.0, deep)
    fields = [np.array(v, copy=True) for v in (out.d, out.p_link, out.p_obj, out.n, out.deep)]
    for full, part in zip(fields, (sub.d, sub.p_link, sub.p_obj, sub.n, sub.deep), strict=True):
        full[todo] = part
    return SegmentDistances(*fields)


def segment_distances(
    a, b, r, obj: Geom, exact: bool = False, cutoff: float | None = None, X_PO=None
) -> SegmentDistances:
    """Capsules ``a b`` (..., 3) in P of radius ``r`` (m; a number or an array (...,)) against
    the primitive ``obj`` (a kind of :data:`CLOSED_FORM`), placed in P by ``obj.X_FG`` or by
    ``X_PO`` (..., 4, 4), one pose per capsule (broadcast: the same object at other poses).

    ``exact=True`` replaces the bound of ``deep`` entries by coal's signed distance and
    witnesses (:func:`~.collision.proximity`); ``cutoff`` (m, a cylinder only) lets entries
    beyond it keep a lower bound above it (:func:`segment_cylinder`)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    X = obj.X_FG if X_PO is None else np.asarray(X_PO, float)
    s = obj.size
    if obj.kind is GeomKind.SPHERE:
        res = segment_sphere(a, b, r, X[..., :3, 3], float(s[0]))
    elif obj.kind is GeomKind.CAPSULE:
        axis = X[..., :3, 2] * float(s[1])
        res = segment_capsule(a, b, r, X[..., :3, 3] - axis, X[..., :3, 3] + axis, float(s[0]))
    elif obj.kind is GeomKind.BOX:
        res = segment_box(a, b, r, X, s)
    elif obj.kind is GeomKind.CYLINDER:
        res = segment_cylinder(a, b, r, X, float(s[0]), float(s[1]), cutoff)
    else:
        raise ValueError(f"no closed form for a capsule against a {obj.kind.value}")
    if exact and np.any(res.deep):
        res = _exact_deep(a, b, r, obj, X, res)
    return res


def segment_gaps(a, b, r, obj: Geom, cutoff: float | None = None, X_PO=None) -> np.ndarray:
    """``segment_distances(a, b, r, obj, cutoff=cutoff, X_PO=X_PO).d`` (...,) (m) alone, as the
    closing asks for it: against a sphere or a capsule without the witness points and normals
    (the same operations on the same values, so the same distances bit for bit); other
    objects through :func:`segment_distances`."""
    X = obj.X_FG if X_PO is None else np.asarray(X_PO, float)
    if obj.kind is GeomKind.SPHERE or obj.kind is GeomKind.CAPSULE:
        a, b = np.asarray(a, float), np.asarray(b, float)
        s = obj.size
        if obj.kind is GeomKind.SPHERE:
            c = X[..., :3, 3]  # (..., 1, 3) against (..., S, 3): the ufuncs broadcast
            w = c - nearest_on_segments(a, b, c)[0]
        else:
            axis = X[..., :3, 2] * float(s[1])
            o, shape = X[..., :3, 3], np.shape(a)
            a2, b2 = np.broadcast_to(o - axis, shape), np.broadcast_to(o + axis, shape)
            q1, q2 = closest_between_segments(a, b, a2, b2)
            w = q2 - q1
        return np.sqrt(_dot(w, w)) - r - float(s[0])
    return segment_distances(a, b, r, obj, cutoff=cutoff, X_PO=X_PO).d


def _exact_deep(a, b, r, obj: Geom, X, res: SegmentDistances) -> SegmentDistances:
    from dataclasses import replace

    from .collision import coal_shape, proximity
    from .links import capsule_between

    d, pl, po, n = res.d.copy(), res.p_link.copy(), res.p_obj.copy(), res.n.copy()
    target = coal_shape(obj)
    radii = np.broadcast_to(np.asarray(r, float), res.deep.shape)
    poses = np.broadcast_to(X, res.deep.shape + (4, 4))
    for i in zip(*np.nonzero(res.deep), strict=True):
        link = capsule_between(a[i], b[i], float(radii[i]), trusted=True)
        pr = proximity(link, replace(obj, X_FG=np.array(poses[i])), shape_B=target)
        d[i], pl[i], po[i], n[i] = pr.distance, pr.p_A, pr.p_B, pr.n
    return SegmentDistances(d, pl, po, n, res.deep)
