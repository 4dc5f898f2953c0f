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
from typing import cast

import numpy as np

from ..model.hand import Hand
from .distance import CLOSED_FORM, segment_distances, segment_gaps
from .links import CapsuleLinks, LinkShape
from .search import LinkDistance, link_distances
from .shapes import GraspObject


class LinkField:
    """Distances of the links of ``shapes`` to ``obj`` over batches of postures.

    Parameters
    ----------
    hand : Hand
    shapes : link-shape source (``shapes(x) -> sequence of LinkShape``)
    objs : sequence of GraspObject
        The object at one or more poses (the candidates of a population: one shape, several
        poses); each posture of a batch names the object it is measured against.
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

    def __init__(self, hand: Hand, shapes, objs: Sequence[GraspObject], x, tolerance: float):
        self.shapes, self.objs, self.evaluated, self.tolerance = shapes, objs, 0, float(tolerance)
        g0 = objs[0].geom
        self.fast = (
            isinstance(shapes, CapsuleLinks)
            and shapes.hand is hand
            and g0.kind in CLOSED_FORM
            and all(o.geom.kind is g0.kind and _same_size(o.geom.size, g0.size) for o in objs)
            and shapes.radius > tolerance
        )
        self.poses = np.array([o.X_PO for o in objs])
        # (L, n_joints) link reach (CapsuleLinks.reach) bounds the links' motion; None: no bound
        self.reach = None
        if self.fast:
            labels = shapes.labels()
            self.reach = shapes.reach()
        else:
            seen: dict[str, tuple] = {}
            for s in shapes(x):
                seen.setdefault(s.name, (s.name, s.finger, s.link))
            labels = tuple(seen.values())
        self.names = tuple(n for n, _, _ in labels)
        self.fingers = tuple(f for _, f, _ in labels)
        self.links = tuple(lk for _, _, lk in labels)

    def motion(self, x, X) -> np.ndarray:
        """A bound (K, L) (m) on how far any point of each link moves from posture ``x`` (n,)
        to each of ``X`` (K, n) along the straight line between them (fast path only)."""
        C = self.shapes.hand.coupling
        R = cast(np.ndarray, self.reach)  # set on the fast path, the only one that asks
        return (np.abs((X - x) @ C.T) @ R.T) * (1.0 + 1e-9) + 1e-12

    def distances(self, X, rows=None) -> np.ndarray:
        """Signed distances (B, L) (m) of the links at postures ``X`` (B, n): exact in the band
        ``[-r, tolerance]``; below it an entry may be the bound ``-r``, above it a lower bound
        above the tolerance (:mod:`.distance`): every comparison with ``+-tolerance`` exact.
        ``rows`` (B,) int: the object of each posture (default the first)."""
        X = np.atleast_2d(X)
        rows = np.zeros(len(X), int) if rows is None else np.asarray(rows, int)
        self.evaluated += len(X)
        if self.fast:
            a, b = self.shapes.segments(X)
            r, g0, cut = self.shapes.radius, self.objs[0].geom, self.tolerance
            return segment_gaps(a, b, r, g0, cutoff=cut, X_PO=self.poses[rows][:, None])
        index = {n: i for i, n in enumerate(self.names)}
        D = np.full((len(X), len(self.names)), np.inf)
        for k, x in enumerate(X):
            for ld in link_distances(self._shapes(x), self.objs[rows[k]]):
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

    def survey(self, X, rows, S) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """:meth:`distances` (B, L) of postures ``X`` (B, n) against objects ``rows`` and the
        :meth:`centres` (B, K, S, 3) of postures ``S`` (B, K, n), in one forward kinematics on
        the fast path (a closing's first round: its pre-shapes and its sign's postures)."""
        B, K, n = S.shape
        if not self.fast:
            C, names = self.centres(S.reshape(-1, n))
            return self.distances(X, rows), C.reshape(B, K, *C.shape[1:]), names
        self.evaluated += len(X)
        a, b = self.shapes.segments(np.concatenate([X, S.reshape(-1, n)]))
        r, g0, cut = self.shapes.radius, self.objs[0].geom, self.tolerance
        poses = self.poses[np.asarray(rows, int)][:, None]
        D = segment_gaps(a[:B], b[:B], r, g0, cutoff=cut, X_PO=poses)
        C = ((a[B:] + b[B:]) / 2).reshape(B, K, -1, 3)
        return D, C, self.names

    def link_distances(self, X, rows) -> list[tuple[LinkDistance, ...]]:
        """Every link's exact signed distance, witness points and normal at each posture of
        ``X`` (B, n) against object ``rows`` (B,), as :func:`~.search.link_distances` gives them."""
        X = np.atleast_2d(X)
        self.evaluated += len(X)
        if not self.fast:
            return [
                link_distances(self._shapes(x), self.objs[r]) for x, r in zip(X, rows, strict=True)
            ]
        a, b = self.shapes.segments(X)
        poses = self.poses[np.asarray(rows, int)][:, None]
        res = segment_distances(a, b, self.shapes.radius, self.objs[0].geom, True, X_PO=poses)
        labels = list(zip(self.names, self.fingers, self.links, strict=True))
        L = len(labels)
        d = res.d.ravel().tolist()
        # each row (3,) a view, as res.p_obj[k, i] gives it; the frozen LinkDistance set field
        # by field (its __init__'s checks-free assignments, without the per-field call)
        p_obj, p_link, n = (list(a.reshape(-1, 3)) for a in (res.p_obj, res.p_link, res.n))
        out = []
        for k in range(len(X)):
            row = []
            for i, (name, f, lk) in enumerate(labels):
                j = k * L + i
                ld = object.__new__(LinkDistance)
                ld.__dict__.update(
                    name=name,
                    finger=f,
                    link=lk,
                    distance=d[j],
                    p_object=p_obj[j],
                    p_link=p_link[j],
                    n=n[j],
                )
                row.append(ld)
            out.append(tuple(row))
        return out

    def _shapes(self, x) -> Sequence[LinkShape]:
        return self.shapes(x)


def _same_size(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal(a, b)`` of two shapes' sizes (1-D; the same array for the poses of one
    object, where the test is the identity), without its per-call overhead."""
    return a is b or a.tolist() == b.tolist()


def shape_centres(shapes, X) -> tuple[np.ndarray, tuple[str, ...]]:
    """The origins (B, S, 3) in P (m) of the shapes ``shapes(x)`` at postures ``X`` (B, n) and
    the link each shape belongs to (posture by posture)."""
    out = [shapes(x) for x in X]
    C = np.array([[s.geom.X_FG[:3, 3] for s in shp] for shp in out])
    return C, tuple(s.name for s in out[0])


#: What :func:`~.closing.close_hand` takes as a link-shape source.
ShapeSource = Callable[[np.ndarray], Sequence[LinkShape]]
