"""Friction cones of a set of contacts, as the cone programs see them (MODEL.md (32)-(33)).

A contact force ``f`` (c,) holds each contact's components in its own contact frame (see
:mod:`synergrasp.model.contacts`). Every cone is written as a Lorentz (second-order) cone
``{(u_0, u_1:) : ||u_1:|| <= u_0}`` of a *cone vector* ``u = T f`` that reorders and scales the
components, contact by contact:

- hard finger (PCWF, (32)): ``u_i = (f_n, f_t1 / mu, f_t2 / mu)``, i.e. ``||f_t|| <= mu f_n``;
- soft finger (SF, elliptic (33)): ``u_i = (f_n, f_t1 / mu, f_t2 / mu, m_n / mu_t)``, i.e.
  ``sqrt((f_t1² + f_t2²)/mu² + m_n²/mu_t²) <= f_n``;
- frictionless point: ``u_i = (f_n,)`` in the nonnegative cone, ``f_n >= 0``.

The first entry of each contact's block of ``u`` is its normal force. The *cone residual* of a
contact, ``||u_1:|| - u_0`` (N), is how far the force is outside its cone: ``<= 0`` inside,
``< 0`` strictly inside (for a frictionless contact ``-f_n``).

:class:`ContactCones` holds all of this for one tuple of contact types and friction coefficients;
:func:`clarabel_cones` turns a list of cone blocks into Clarabel's cone list. The closure margin
program (:mod:`synergrasp.forces.closure`), the force optimisation (:mod:`synergrasp.forces.optimize`) and the
barrier's phase-1 program (:mod:`synergrasp.forces.barrier`) share them.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_positive
from ..errors import InputError
from ..model.contacts import ContactType

#: Cone block kinds for :func:`clarabel_cones`.
ZERO, NONNEG, SOC = "zero", "nonneg", "soc"


@dataclass(frozen=True, eq=False)
class ContactCones:
    """The composite friction cone of ``k`` contacts (``c`` force components in all).

    Attributes
    ----------
    types : tuple of ContactType, length k
    mu : float
        Friction coefficient (> 0, dimensionless).
    mu_t : float
        Torsional friction coefficient of soft fingers (m): ``|m_n| <= mu_t f_n`` alone.
    sizes : ndarray, shape (k,)
        Components per contact (3, 4 or 1).
    offsets : ndarray, shape (k + 1,)
        Start of each contact's components in ``f``; ``offsets[-1] == c``.
    normal : ndarray, shape (k,)
        Index in ``f`` of each contact's normal component ``f_n``.
    perm, scale : ndarray, shape (c,)
        The cone vector is ``u = scale * f[perm]``; contact ``i``'s block of ``u`` occupies the
        same rows ``offsets[i]:offsets[i+1]`` and starts with ``f_n`` (``scale`` 1).
    force_rows : ndarray, shape (3 * k_friction + k_frictionless,)
        Rows of ``f`` holding forces (N), i.e. every component except soft-finger ``m_n``;
        ``force_owner`` (same shape) is the contact each belongs to.
    """

    types: tuple
    mu: float
    mu_t: float
    sizes: np.ndarray
    offsets: np.ndarray
    normal: np.ndarray
    perm: np.ndarray
    scale: np.ndarray
    force_rows: np.ndarray
    force_owner: np.ndarray

    @property
    def k(self) -> int:
        """Number of contacts."""
        return len(self.types)

    @functools.cached_property
    def c(self) -> int:
        """Number of force components (cached: read several times per solve)."""
        return int(self.offsets[-1])

    @property
    def owner(self) -> np.ndarray:
        """Contact index of each component of ``f``, shape (c,)."""
        return np.repeat(np.arange(self.k), self.sizes)

    @functools.cached_property
    def pattern(self) -> tuple:
        """The contact types as values: what fixes a cone program's sparsity pattern."""
        return tuple(t.value for t in self.types)

    def cone_blocks(self) -> list[tuple[str, int]]:
        """One ``(kind, size)`` block per contact, in the order of ``u``."""
        return [(NONNEG, 1) if t is ContactType.FRICTIONLESS else (SOC, t.size) for t in self.types]

    def cone_matrix(self) -> np.ndarray:
        """``T`` (c, c) with ``u = T f`` (dense; for checks and independent solvers)."""
        T = np.zeros((self.c, self.c))
        T[np.arange(self.c), self.perm] = self.scale
        return T

    def cone_vector(self, f) -> np.ndarray:
        """``u = T f`` (c,) for a force ``f`` (c,) (or (c, m) for m forces)."""
        f = np.asarray(f, dtype=float)
        return (self.scale * f[self.perm].T).T

    def normal_forces(self, f) -> np.ndarray:
        """``f_n`` (k,) N of every contact."""
        return np.asarray(f, dtype=float)[self.normal]

    def cone_residuals(self, f) -> np.ndarray:
        """Per-contact cone residual ``||u_1:|| - u_0`` (k,) in N: ``<= 0`` inside the cone.

        Hard finger ``||f_t||/mu - f_n``; soft finger
        ``sqrt((f_t1² + f_t2²)/mu² + m_n²/mu_t²) - f_n``; frictionless ``-f_n``. A stack of
        forces ``f`` (B, c) gives (B, k).
        """
        f = np.asarray(f, dtype=float)
        first = self.offsets[:-1]
        u = self.scale * f[..., self.perm]
        sq = u * u
        sq[..., first] = 0.0
        return np.sqrt(np.add.reduceat(sq, first, axis=-1)) - u[..., first]

    def normal_residuals(self, f, f_min: float) -> np.ndarray:
        """``f_n - f_min`` (k,) N: ``>= 0`` where the least normal force is met."""
        return self.normal_forces(f) - float(f_min)

    def force_norms(self, f) -> np.ndarray:
        """``||(f_t1, f_t2, f_n)||`` (k,) N of every contact (soft-finger ``m_n`` excluded); a
        stack of forces ``f`` (B, c) gives (B, k)."""
        f = np.asarray(f, dtype=float)
        sq = f[..., self.force_rows] ** 2
        if sq.ndim == 1:  # one force: the per-solve path
            return np.sqrt(np.bincount(self.force_owner, sq, minlength=self.k))
        lead = sq.shape[:-1]
        m = math.prod(lead)
        bins = (np.arange(m)[:, None] * self.k + self.force_owner).ravel()
        out = np.bincount(bins, sq.reshape(m, -1).ravel(), minlength=m * self.k)
        return np.sqrt(out.reshape(*lead, self.k))

    @functools.cached_property
    def slices(self) -> tuple[slice, ...]:
        """Each contact's components in ``f``."""
        o = self.offsets.tolist()
        return tuple(slice(a, b) for a, b in itertools.pairwise(o))

    def split(self, f) -> tuple[np.ndarray, ...]:
        """``f`` (c,) cut into one array of components per contact."""
        f = np.asarray(f, dtype=float)
        return tuple(f[s] for s in self.slices)


def contact_cones(types: Sequence, mu: float, mu_t: float = 1.0) -> ContactCones:
    """The :class:`ContactCones` of contacts of ``types`` (ContactType or names).

    Cached: the same arguments give the same (immutable) object, so per-pattern data keyed on
    it (:func:`synergrasp.forces.optimize.gfo_plan`) is reused.

    Parameters
    ----------
    types : sequence of ContactType or str, length k
    mu : float
        Friction coefficient (> 0).
    mu_t : float
        Torsional friction coefficient of soft fingers (m, > 0).
    """
    try:
        return _contact_cones(tuple(types), mu, mu_t)
    except TypeError:  # unhashable arguments: build without the cache
        return _contact_cones.__wrapped__(tuple(types), mu, mu_t)


@functools.lru_cache(maxsize=1024)
def _contact_cones(types: tuple, mu, mu_t) -> ContactCones:
    types = tuple(ContactType.parse(t) for t in types)
    if not types:
        raise InputError("contact types: expected at least one contact, got none")
    mu = check_positive(mu, "mu")
    mu_t = check_positive(mu_t, "mu_t")
    sizes = np.array([t.size for t in types], dtype=int)
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    normal = np.array([o + t.normal_index for o, t in zip(offsets, types, strict=False)], int)
    perm, scale, force_rows, force_owner = [], [], [], []
    for i, (o, t) in enumerate(zip(offsets, types, strict=False)):
        if t is ContactType.FRICTIONLESS:
            perm += [o]
            scale += [1.0]
            force_rows += [o]
            force_owner += [i]
            continue
        perm += [o + 2, o, o + 1]
        scale += [1.0, 1.0 / mu, 1.0 / mu]
        if t is ContactType.SOFT_FINGER:
            perm += [o + 3]
            scale += [1.0 / mu_t]
        force_rows += [o, o + 1, o + 2]
        force_owner += [i, i, i]
    return ContactCones(
        types=types,
        mu=mu,
        mu_t=mu_t,
        sizes=sizes,
        offsets=offsets,
        normal=normal,
        perm=np.array(perm, dtype=int),
        scale=np.array(scale),
        force_rows=np.array(force_rows, dtype=int),
        force_owner=np.array(force_owner, dtype=int),
    )


def merge_blocks(blocks: Sequence[tuple[str, int]]) -> list[tuple[str, int]]:
    """Adjacent zero-cone or nonnegative blocks merged into one (SOC blocks kept apart)."""
    out: list[tuple[str, int]] = []
    for kind, size in blocks:
        if size <= 0:
            continue
        if out and kind != SOC and out[-1][0] == kind:
            out[-1] = (kind, out[-1][1] + size)
        else:
            out.append((kind, int(size)))
    return out


def clarabel_cones(blocks: Sequence[tuple[str, int]]) -> list:
    """Clarabel's cone list (``ZeroConeT``, ``NonnegativeConeT``, ``SecondOrderConeT``) for
    ``(kind, size)`` blocks, adjacent zero / nonnegative blocks merged."""
    import clarabel

    make = {
        ZERO: clarabel.ZeroConeT,  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
        NONNEG: clarabel.NonnegativeConeT,  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
        SOC: clarabel.SecondOrderConeT,  # pyright: ignore[reportAttributeAccessIssue]  # clarabel: compiled, no stubs
    }
    return [make[kind](size) for kind, size in merge_blocks(blocks)]
