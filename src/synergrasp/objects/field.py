"""The signed distances of a hand's links to one object over many postures at once.

:class:`LinkField` answers the closing's only question, "how far is each link from the object
at each of these B postures", for a whole batch: for the capsules of a DH hand
(:class:`~.links.CapsuleLinks`) against a primitive object it takes the link poses of all B
postures in one call (:func:`~.links.link_poses_batch`) and the closed forms of
:mod:`.distance` on arrays (B, S); any other link-shape source or object (meshes, a model file's
own shapes) goes posture by posture through :func:`~.search.link_distances` (coal where there is
no closed form). Links are in the order of :func:`~.search.link_distances` (first appearance in
the source's output); a link with several shapes takes the nearest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..model.hand import Hand
from .distance import CLOSED_FORM, segment_distances
from .links import CapsuleLinks, LinkShape
from .search import LinkDistance, link_distances
from .shapes import GraspObject


class LinkField:
    """Distances of the links of ``shapes`` to ``obj`` over batches of postures.

    Parameters
    ----------
    hand : Hand
    shapes : link-shape source (``shapes(x) -> sequence of LinkShape``)
    obj : GraspObject
    x : array_like (n,)
        A posture, to read the links of a generic source (their names, fingers and limbs).
    tolerance : float
        The contact band (m): the fast path's bound ``-r`` for a capsule whose axis is inside
        the object decides every comparison with ``+-tolerance`` only if ``r > tolerance``, so a
        thinner capsule takes the exact path.

    Attributes
    ----------
    names : tuple of str
        The links, in order; ``fingers`` and ``links`` give each one's DH finger and limb (or
        tree link), as :class:`~.links.LinkShape` does.
    evaluated : int
        Postures whose distances were computed so far.
    """

    def __init__(self, hand: Hand, shapes, obj: GraspObject, x, tolerance: float):
        self.shapes, self.obj, self.evaluated, self.tolerance = shapes, obj, 0, float(tolerance)
        self.fast = (
            isinstance(shapes, CapsuleLinks)
            and shapes.hand is hand
            and obj.geom.kind in CLOSED_FORM
            and shapes.radius > tolerance
        )
        if self.fast:
            labels = shapes.labels()
        else:
            seen: dict[str, tuple] = {}
            for s in shapes(x):
                seen.setdefault(s.name, (s.name, s.finger, s.link))
            labels = tuple(seen.values())
        self.names = tuple(n for n, _, _ in labels)
        self.fingers = tuple(f for _, f, _ in labels)
        self.links = tuple(lk for _, _, lk in labels)

    def distances(self, X) -> np.ndarray:
        """Signed distances (B, L) (m) of the links at postures ``X`` (B, n): exact in the band
        ``[-r, tolerance]``; below it an entry may be the bound ``-r``, above it a lower bound
        above the tolerance (:mod:`.distance`): every comparison with ``+-tolerance`` exact."""
        X = np.atleast_2d(X)
        self.evaluated += len(X)
        if self.fast:
            a, b = self.shapes.segments(X)
            r = self.shapes.radius
            return segment_distances(a, b, r, self.obj.geom, cutoff=self.tolerance).d
        index = {n: i for i, n in enumerate(self.names)}
        D = np.full((len(X), len(self.names)), np.inf)
        for k, x in enumerate(X):
            for ld in link_distances(self._shapes(x), self.obj):
                D[k, index[ld.name]] = ld.distance
        return D

    def centres(self, X) -> tuple[np.ndarray, tuple[str, ...]]:
        """Every shape's centre (B, S, 3) in P (m) at postures ``X`` (B, n) (a capsule's
        midpoint, a placed shape's origin) and the link each shape belongs to."""
        X = np.atleast_2d(X)
        if self.fast:
            a, b = self.shapes.segments(X)
            return (a + b) / 2, self.names
        return shape_centres(self.shapes, X)

    def link_distances(self, x) -> tuple[LinkDistance, ...]:
        """Every link's exact signed distance, witness points and normal at posture ``x`` (n,),
        as :func:`~.search.link_distances` gives them."""
        self.evaluated += 1
        if not self.fast:
            return link_distances(self._shapes(x), self.obj)
        a, b = self.shapes.segments(np.asarray(x, float)[None])
        res = segment_distances(a[0], b[0], self.shapes.radius, self.obj.geom, exact=True)
        return tuple(
            LinkDistance(name, f, lk, float(res.d[i]), res.p_obj[i], res.p_link[i], res.n[i])
            for i, (name, f, lk) in enumerate(
                zip(self.names, self.fingers, self.links, strict=True)
            )
        )

    def _shapes(self, x) -> Sequence[LinkShape]:
        return self.shapes(x)


def shape_centres(shapes, X) -> tuple[np.ndarray, tuple[str, ...]]:
    """The origins (B, S, 3) in P (m) of the shapes ``shapes(x)`` at postures ``X`` (B, n) and
    the link each shape belongs to (posture by posture)."""
    out = [shapes(x) for x in X]
    C = np.array([[s.geom.X_FG[:3, 3] for s in shp] for shp in out])
    return C, tuple(s.name for s in out[0])


#: What :func:`~.closing.close_hand` takes as a link-shape source.
ShapeSource = Callable[[np.ndarray], Sequence[LinkShape]]
