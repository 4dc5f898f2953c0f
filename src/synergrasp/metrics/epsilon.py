"""The Ferrari-Canny epsilon: the largest origin-centred ball in the grasp wrench space.

Ferrari and Canny (ICRA 1992) measure a grasp by the radius ``epsilon`` of the largest ball
about the origin inside the set ``W`` of wrenches the contacts can apply with bounded force;
``epsilon`` is the least wrench magnitude, over all directions, that a unit-bounded grasp can
resist in the worst direction, and ``epsilon > 0`` iff the grasp is force-closure (every
contact force in its friction cone, all contacts used — the hand and synergies play no part).
Two force bounds, each with normal forces in newtons:

- **L1** (``Q_1``): ``sum_i f_n,i <= 1``; ``W_1 = conv(union_i W_i)``;
- **L-infinity** (``Q_inf``): ``f_n,i <= 1`` for every contact; ``W_inf = W_1 ⊕ ... ⊕ W_k``
  (Minkowski sum of each contact's ``conv({0} ∪ W_i)``),

with ``W_i = {G_i f_i : f_i in FC_i, f_n,i = 1}`` the contact's unit-normal-force wrenches.
Wrenches are scaled, ``(f, m / L)``, with the characteristic length ``L`` (m) of
:mod:`.indices`, so ``epsilon`` is in newtons per newton of normal force (dimensionless) and is
unchanged by the length unit when ``L`` scales with it (the default does).

Linearised cones (:func:`ferrari_canny_linearised`): a hard finger's cone is replaced by the
inscribed pyramid of ``m`` edges ``(mu cos a_j, mu sin a_j, 1)``, ``a_j = 2 pi j / m`` from the
contact frame's ``t1``; a soft finger's elliptic cone (33) by ``m`` points of a Fibonacci
lattice on its unit sphere ``(f_t1/mu, f_t2/mu, m_n/mu_t)``; a frictionless contact is its
normal. ``W`` becomes a polytope whose facets qhull finds (:class:`scipy.spatial.ConvexHull`);
``epsilon`` is the least distance from the origin to a facet plane. Because the m-edge pyramid
lies between the cones of friction ``mu cos(pi/m)`` and ``mu``, for hard fingers
``epsilon_exact(mu cos(pi/m)) <= epsilon_m <= epsilon_exact(mu)``: it converges as ``m`` grows,
and does not depend on the tangent frame beyond that bracket.

Exact cones (:func:`~synergrasp.metrics.epsilon_exact.ferrari_canny_exact`, in :mod:`.epsilon_exact`): ``epsilon = min_{||u|| = 1} h_W(u)`` with the support
function ``h_W(u) = max_{w in W} u^T w``. For one contact ``h_i(u) = a_n + ||Lambda a_t||``
with ``a = (D G_i)^T u`` and ``Lambda = diag(mu, mu[, mu_t])`` (a frictionless contact: ``a_n``);
``h_1 = max_i h_i`` and ``h_inf = sum_i max(0, h_i)``. The sphere minimisation is local
(SLSQP on the epigraph, started from the normals of the nearest facets of the linearised hull),
and the value reported is the support at the minimiser evaluated by a cone program (Clarabel,
:func:`support_cone_program`) — the exact cones, no linearisation. When the origin lies outside
``W`` the minimum is ``-dist(0, W)``, reported as ``signed`` (``value`` is then 0).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_array, check_positive, parse_choice
from ..errors import InputError
from ..model.contacts import ContactType
from .indices import scaled_grasp_matrix

#: Default number of edges of a linearised friction cone.
M_DEFAULT = 8
#: Largest number of Minkowski-sum points ``prod_i (m_i + 1)`` the L-infinity hull is built from;
#: beyond it the L-infinity value is found by local minimisation instead (``method = "local"``).
#: Measured on the six-contact power grasp with m = 4 (15,625 points): hull 40 s, local search
#: 0.14 s, same value to 1e-15; three contacts with m = 16 (4,913 points): hull 44 s.
LINF_HULL_MAX = 4096
#: ``epsilon`` at or below this (relative to the largest primitive wrench) is not force-closure.
EPS_TOL = 1e-9


class WrenchNorm(enum.Enum):
    """The force bound of the wrench space; ``value`` is the name used in JSON and the CLI."""

    L1 = "l1"
    LINF = "linf"

    @classmethod
    def parse(cls, value) -> WrenchNorm:
        return parse_choice(cls, value, "wrench norm")


@dataclass(frozen=True, eq=False)
class Epsilon:
    """A Ferrari-Canny epsilon.

    - ``value``: ``epsilon >= 0`` (N per N of normal force, wrenches scaled ``(f, m / L)``);
    - ``signed``: the least facet-plane distance (linearised) or ``min_u h_W(u)`` (exact);
      negative when the origin is outside ``W``;
    - ``force_closure``: ``value`` above :data:`EPS_TOL` (relative);
    - ``direction`` (d,): the unit scaled wrench direction ``u`` of the weakest resistance, or
      None when ``W`` is not full-dimensional;
    - ``norm`` (WrenchNorm), ``m`` (edges; None for exact cones), ``L`` (m), ``method``
      (``"qhull"`` or ``"socp"``), ``reason`` (one sentence).
    """

    value: float
    signed: float
    force_closure: bool
    direction: np.ndarray | None
    norm: WrenchNorm
    m: int | None
    L: float
    method: str
    reason: str


def _blocks(G, types):
    types = tuple(ContactType.parse(t) for t in types)
    c = sum(t.size for t in types)
    if G.shape[1] != c:
        raise InputError(
            f"G: expected {c} columns for contacts of types "
            f"{', '.join(t.value for t in types)}, got {G.shape[1]}"
        )
    out, o = [], 0
    for t in types:
        out.append((t, G[:, o : o + t.size]))
        o += t.size
    return out


def _fibonacci_sphere(m: int) -> np.ndarray:
    """``m`` nearly uniform unit vectors (m, 3) (golden-angle spiral)."""
    i = np.arange(m) + 0.5
    z = 1.0 - 2.0 * i / m
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def primitive_forces(type, mu: float, mu_t: float, m: int) -> np.ndarray:
    """Contact-frame forces (c_i, m_i) with unit normal force on the linearised cone's boundary.

    Hard finger: ``(mu cos a_j, mu sin a_j, 1)``, ``a_j = 2 pi j / m`` (m of them); soft finger:
    ``(mu x, mu y, 1, mu_t z)`` for ``m`` Fibonacci points ``(x, y, z)`` of the unit sphere;
    frictionless: ``(1,)``.
    """
    t = ContactType.parse(type)
    if t is ContactType.FRICTIONLESS:
        return np.ones((1, 1))
    if t is ContactType.HARD_FINGER:
        a = 2.0 * math.pi * np.arange(m) / m
        return np.vstack([mu * np.cos(a), mu * np.sin(a), np.ones(m)])
    p = _fibonacci_sphere(m)
    return np.vstack([mu * p[:, 0], mu * p[:, 1], np.ones(m), mu_t * p[:, 2]])


def _check_m(m) -> int:
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 3:
        raise InputError(f"m: expected a whole number of cone edges >= 3, got {m!r}")
    return int(m)


def _scaled_rows(G, L, rows) -> np.ndarray:
    """``G_L`` (6, c), or its wrench ``rows`` (d, c) (e.g. ``(0, 1, 5)``: a planar grasp's
    ``f_x, f_y, m_z``)."""
    G_L = scaled_grasp_matrix(G, L)
    if rows is None:
        return G_L
    rows = [int(r) for r in rows]
    if len(set(rows)) != len(rows) or not all(0 <= r < 6 for r in rows) or len(rows) < 2:
        raise InputError(f"rows: expected distinct wrench rows 0..5 (at least 2), got {rows}")
    return G_L[rows]


def primitive_wrenches(G, types, mu, mu_t, L, m: int = M_DEFAULT, rows=None) -> list[np.ndarray]:
    """Per contact, the scaled wrenches (d, m_i) of :func:`primitive_forces`: ``D G_i f_ij``
    (``d = 6``, or ``len(rows)``)."""
    G_L = _scaled_rows(G, L, rows)
    mu, mu_t = check_positive(mu, "mu"), check_positive(mu_t, "mu_t")
    m = _check_m(m)
    return [B @ primitive_forces(t, mu, mu_t, m) for t, B in _blocks(G_L, types)]


def _hull(points: np.ndarray):
    """``ConvexHull`` of (N, d) points, or None if they do not span d dimensions."""
    from scipy.spatial import ConvexHull, QhullError

    d = points.shape[1]
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv.size < d or sv[d - 1] <= 1e-10 * max(sv[0], 1e-300):
        return None
    try:
        return ConvexHull(points)
    except QhullError:
        # a "wide merge" topology error on nearly degenerate input (many coplanar points, e.g.
        # soft-finger lattices with m >= 128): qhull's joggle option perturbs the input by about
        # 1e-11 relative and always returns simplicial facets
        return ConvexHull(points, qhull_options="QJ")


def _minkowski_vertices(sets: Sequence[np.ndarray]) -> np.ndarray:
    """Vertices (N, d) of ``conv(P_1) ⊕ ... ⊕ conv(P_k)``, each ``P_i`` (N_i, d), pruned to the
    hull's vertices whenever the partial sum spans d dimensions (qhull)."""
    d = sets[0].shape[1]
    acc = np.zeros((1, d))
    for P in sets:
        acc = (acc[:, None, :] + P[None, :, :]).reshape(-1, d)
        h = _hull(acc)
        if h is not None:
            acc = acc[h.vertices]
    return acc


def _not_full(norm, m, L, method, why) -> Epsilon:
    return Epsilon(0.0, 0.0, False, None, norm, m, float(L), method, why)


def ferrari_canny_linearised(
    G, types, mu: float, mu_t: float, L: float, m: int = M_DEFAULT, norm="l1", rows=None
) -> Epsilon:
    """Ferrari-Canny epsilon with cones linearised by ``m`` edges (module doc), by qhull.

    Parameters
    ----------
    G : array_like, shape (6, c)
        Grasp matrix (43)-(46) of contacts of ``types`` (columns in contact frames).
    types : sequence of ContactType or str, length k
    mu, mu_t : float
        Friction (dimensionless) and soft-finger torsional friction (m) coefficients.
    L : float
        Torque scale (m): wrenches are ``(f, m / L)``.
    m : int
        Edges per cone (>= 3).
    norm : "l1" or "linf"
    rows : sequence of int, optional
        Keep only these wrench rows (a planar grasp in the x-y plane: ``(0, 1, 5)``, wrenches
        ``(f_x, f_y, m_z / L)``); all six by default.
    """
    norm = WrenchNorm.parse(norm)
    G = check_array(G, "G", (6, None))
    W = primitive_wrenches(G, types, mu, mu_t, L, m, rows)
    d = W[0].shape[0]
    l1_pts = np.hstack(W).T
    scale = float(np.max(np.linalg.norm(l1_pts, axis=1)))
    if norm is WrenchNorm.LINF and math.prod(w.shape[1] + 1 for w in W) > LINF_HULL_MAX:
        return _linf_local(W, l1_pts, scale, m, L)
    pts = (
        l1_pts
        if norm is WrenchNorm.L1
        else _minkowski_vertices([np.vstack([np.zeros(d), w.T]) for w in W])
    )
    hull = _hull(pts)
    if hull is None:
        return _not_full(norm, m, L, "qhull", f"the wrench space is not {d}-dimensional")
    off = -hull.equations[:, -1]
    j = int(np.argmin(off))
    return _result(float(off[j]), scale, hull.equations[j, :d].copy(), norm, int(m), L, "qhull")


def _result(signed, scale, u, norm, m, L, method) -> Epsilon:
    fc = signed > EPS_TOL * scale
    reason = (
        "the origin is inside the wrench space"
        if fc
        else "the origin is on or outside the wrench space's boundary"
    )
    return Epsilon(max(0.0, signed), signed, fc, u, norm, m, float(L), method, reason)


def _linf_local(W, l1_pts, scale, m, L, starts: int = 12) -> Epsilon:
    """L-infinity epsilon of the linearised cones by local minimisation of
    ``h(u) = sum_i max(0, max_j u^T w_ij)`` on the unit sphere (SLSQP on the smooth epigraph
    ``s_i >= u^T w_ij``, ``s_i >= 0``), started from the ``starts`` nearest facet normals of the
    L1 hull and the 12 signed axes; an upper bound of the hull value, equal to it when a start
    lies in the minimiser's basin (checked against the hull on 3-4 contacts in the tests)."""
    from scipy.optimize import minimize

    hull = _hull(l1_pts)
    d = l1_pts.shape[1]
    if hull is None:
        return _not_full(WrenchNorm.LINF, m, L, "local", f"the wrench space is not {d}-dimensional")
    k = len(W)
    Wt = [w.T for w in W]
    rows = np.vstack(
        [np.hstack([-w, np.tile(np.eye(k)[i], (w.shape[0], 1))]) for i, w in enumerate(Wt)]
    )

    def h(u):
        return float(sum(max(0.0, float(np.max(w @ u))) for w in Wt))

    order = np.argsort(-hull.equations[:, -1])[:starts]
    inits = [hull.equations[j, :d] for j in order] + list(np.vstack([np.eye(d), -np.eye(d)]))
    best, u_best = math.inf, None
    for u0 in inits:
        x0 = np.concatenate([u0, [max(0.0, float(np.max(w @ u0))) for w in Wt]])
        res = minimize(
            lambda x: float(np.sum(x[d:])),
            x0,
            jac=lambda x: np.concatenate([np.zeros(d), np.ones(k)]),
            method="SLSQP",
            constraints=[
                {"type": "ineq", "fun": lambda x: rows @ x, "jac": lambda x: rows},
                {
                    "type": "ineq",
                    "fun": lambda x: x[d:],
                    "jac": lambda x: np.hstack([np.zeros((k, d)), np.eye(k)]),
                },
                {
                    "type": "eq",
                    "fun": lambda x: x[:d] @ x[:d] - 1.0,
                    "jac": lambda x: np.concatenate([2 * x[:d], np.zeros(k)]),
                },
            ],
            options={"ftol": 1e-14, "maxiter": 500},
        )
        u = res.x[:d] / np.linalg.norm(res.x[:d])
        val = h(u)
        if val < best:
            best, u_best = val, u
    return _result(best, scale, u_best, WrenchNorm.LINF, m, L, "local")
