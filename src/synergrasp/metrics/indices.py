"""SynGrasp's grasp quality indices and the manipulability ellipsoids, with explicit units.

The grasp matrix mixes units: its force rows are dimensionless (N of wrench per N of contact
force) and its moment rows are lengths (N·m per N, i.e. m). Singular values of G (and of anything
built from it) therefore depend on the length unit, and a "raw" isotropy compares newtons with
newton-metres. Every index here is computed on the *scaled* grasp matrix

    G_L = diag(I_3, I_3 / L) G                                            (6, c), dimensionless

with a characteristic length ``L`` (m) that is an explicit argument. Its default
(:func:`characteristic_length`) is the largest distance from the object centre E to a contact
point, so that a moment of one contact force about E is at most that force times ``L``.
Because the default scales with the grasp, every index below is independent of the length
unit (a grasp in mm and the same grasp in m give the same numbers); with a fixed ``L`` the
moment rows of G scale with the unit (``L = 1`` reproduces SynGrasp's unscaled values in that
unit).

Hand-dependent indices use the hand-object Jacobian (SynGrasp's ``HO``)

    H_L = (G_L^T)^+ J / L                                                 (6, n), 1/rad

which maps joint velocities (rad/s) to the scaled object twist ``(v_E / L, omega)`` (1/s) that
rigid contacts allow: from ``J q_dot = G^T nu`` (2) and ``G^T nu = L G_L^T (v / L, omega)``.
SynGrasp computes ``HO = ((G G^T)^-1 G) J``, i.e. ``H_1``; ``(G_L^T)^+`` equals its
``(G G^T)^-1 G`` when rank G = 6.

Invariances. Rotating a contact's tangent frame about its normal multiplies G on the right by an
orthogonal block ``Q`` and J on the left by ``Q^T``; ``(Q^T G^T)^+ Q^T J = (G^T)^+ J``, so every
index is invariant. A rigid motion of the whole scene multiplies G and H on the left by
``blockdiag(R, R)``, which keeps every singular value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_array, check_positive
from ..errors import InputError
from ..linalg import RankTol, _tol, null_space, pinv


def characteristic_length(p_PC, p_PE) -> float:
    """Default torque scale ``L`` (m): the largest distance from the object centre to a contact.

    Parameters
    ----------
    p_PC : array_like, shape (k, 3)
        Contact points in P (m).
    p_PE : array_like, shape (3,)
        Object centre E in P (m).
    """
    p = check_array(p_PC, "contact points", (None, 3))
    e = check_array(p_PE, "object centre", (3,))
    L = float(np.max(np.linalg.norm(p - e, axis=1))) if len(p) else 0.0
    if not L > 0.0:
        raise InputError(
            "characteristic length: expected contacts away from the object centre, got every "
            "contact at the centre; pass L explicitly (m)"
        )
    return L


def scaled_grasp_matrix(G, L: float) -> np.ndarray:
    """``G_L = diag(I_3, I_3 / L) G`` (6, c), dimensionless: moment rows divided by ``L`` (m)."""
    G = check_array(G, "G", (6, None))
    L = check_positive(L, "L (characteristic length, m)")
    D = np.concatenate([np.ones(3), np.full(3, 1.0 / L)])
    return D[:, None] * G


def hand_object_jacobian(G, J, L: float, S=None, tol: RankTol | float | None = None):
    """``H_L = (G_L^T)^+ J S / L`` (6, s) in 1/rad (SynGrasp's ``HO`` with ``L = 1``, ``S = I``).

    ``J`` (c, n) m/rad; ``S`` (n, s) optional (identity: joint velocities).
    """
    G_L = scaled_grasp_matrix(G, L)
    J = check_array(J, "J", (G_L.shape[1], None))
    if S is not None:
        S = check_array(S, "S", (J.shape[1], None))
        J = J @ S
    return pinv(G_L.T, tol) @ J / float(L)


def _sv(M: np.ndarray) -> np.ndarray:
    return np.linalg.svd(M, compute_uv=False) if M.size else np.zeros(0)


@dataclass(frozen=True, eq=False)
class SynGraspIndices:
    """SynGrasp's five indices of one grasp, computed on ``G_L`` and ``H_L`` (module doc).

    - ``sigma_min_G``: smallest singular value of ``G_L`` (SGminSVG), dimensionless; 0 when
      rank G < 6. Larger: the weakest wrench direction needs less contact force.
    - ``isotropy_G``: ``sigma_min(G_L) / sigma_max(G_L)`` in [0, 1] (SGgraspIsotropyIndex); 1 is
      isotropic.
    - ``ellipsoid_volume``: ``sqrt(det(H_L H_L^T))`` = product of the six singular values of
      ``H_L``, (1/rad)^6 (SGmanipEllipsoidVolume; SynGrasp's constant ``k_b`` is omitted, as in its
      code). 0 if the hand cannot move the object in some direction.
    - ``dist_singular``: ``sigma_min(H_L)``, 1/rad (SGdistSingularConfiguration).
    - ``unif_transf``: ``sigma_max(H_L) / sigma_min(H_L)`` >= 1 (SGunifTransf; 1 is best,
      ``inf`` at a singular configuration).
    - ``sv_G`` (6,), ``sv_H`` (min(6, n),): the singular values, descending; ``L`` (m).
    """

    sigma_min_G: float
    isotropy_G: float
    ellipsoid_volume: float
    dist_singular: float
    unif_transf: float
    sv_G: np.ndarray
    sv_H: np.ndarray
    L: float


def syngrasp_indices(G, J, L: float, S=None, tol: RankTol | float | None = None):
    """:class:`SynGraspIndices` of ``G`` (6, c), ``J`` (c, n) (m/rad), torque scale ``L`` (m),
    optional synergies ``S`` (n, s) (the indices of ``J S``; SynGrasp uses ``J``)."""
    tol = _tol(tol)
    G_L = scaled_grasp_matrix(G, L)
    H = hand_object_jacobian(G, J, L, S, tol)
    sG = np.concatenate([_sv(G_L), np.zeros(max(0, 6 - min(G_L.shape)))])[:6]
    sH = _sv(H)
    sH6 = np.concatenate([sH, np.zeros(max(0, 6 - sH.size))])[:6]
    thr = tol.threshold(float(sG[0]) if sG.size else 0.0)
    smin_G = float(sG[5]) if sG[5] > thr else 0.0
    h_min = float(sH6[5])
    h_max = float(sH6[0])
    h_ok = h_min > tol.threshold(h_max)
    return SynGraspIndices(
        sigma_min_G=smin_G,
        isotropy_G=smin_G / float(sG[0]) if sG[0] > 0 else 0.0,
        ellipsoid_volume=float(np.prod(sH6)) if h_ok else 0.0,
        dist_singular=h_min if h_ok else 0.0,
        unif_transf=h_max / h_min if h_ok else float("inf"),
        sv_G=sG,
        sv_H=sH,
        L=float(L),
    )


@dataclass(frozen=True, eq=False)
class Manipulability:
    """A manipulability ellipsoid of the synergy-actuated hand (rigid contacts and synergies).

    - ``semi_axes`` (r,), descending; ``directions`` (6, r): unit directions in the scaled
      object space ``(delta p_E / L, delta phi)`` (kinematic) or the scaled wrench space
      ``(f, m / L)`` (force); ``L`` (m);
    - ``commands`` (s, r): the synergy displacement (rad, unit norm) that produces each axis
      (kinematic), or the synergy force that balances it (force).
    """

    semi_axes: np.ndarray
    directions: np.ndarray
    commands: np.ndarray
    L: float


def kinematic_manipulability(G, J, L: float, S=None, tol=None) -> Manipulability:
    """Kinematic manipulability ellipsoid (SGkinManipulability, rigid limit): the scaled object
    displacements ``{du_hat : G^T du = J S dz, ||dz|| <= 1}`` a unit synergy displacement
    produces, after Prattichizzo, Malvezzi, Gabiccini, Bicchi (RAS 2012) with rigid contacts and
    synergies.

    The compatible synergy motions are ``Z_c = null((I - P_G) J S)`` (``P_G`` the projector on
    range(G^T)): the contact motions they cause are rigid-body motions of the object. On them
    ``du_hat = H_L S dz`` (:func:`hand_object_jacobian`), so with ``N_c`` (s, r) an orthonormal
    basis of ``Z_c`` the semi-axes are the singular values of ``H_L S N_c`` (1/rad) and the
    commands ``N_c V``. With rank G < 6 the object motions the contacts do not see are left out
    (least-norm ``du``).
    """
    tol = _tol(tol)
    G_L = scaled_grasp_matrix(G, L)
    J = check_array(J, "J", (G_L.shape[1], None))
    S = np.eye(J.shape[1]) if S is None else check_array(S, "S", (J.shape[1], None))
    JS = J @ S
    Gt_pinv = pinv(G_L.T, tol)
    resid = JS - G_L.T @ (Gt_pinv @ JS)  # (I - P_G) J S
    N_c = null_space(resid, tol, float(np.linalg.norm(JS, 2)) if JS.size else 0.0)
    if N_c.shape[1] == 0:
        return Manipulability(np.zeros(0), np.zeros((6, 0)), np.zeros((S.shape[1], 0)), float(L))
    M = Gt_pinv @ JS @ N_c / float(L)
    U, sm, Vt = np.linalg.svd(M, full_matrices=False)
    return Manipulability(sm, U, N_c @ Vt.T, float(L))


def force_manipulability(G, J, L: float, S=None, tol=None) -> Manipulability:
    """Force manipulability ellipsoid (SGforceManipulability, rigid limit), the kineto-static
    dual of :func:`kinematic_manipulability`: the scaled wrenches ``(f, m / L)`` a unit synergy
    force balances along the same directions, with semi-axes the reciprocals (virtual work:
    ``sigma^T dz = w^T du``)."""
    k = kinematic_manipulability(G, J, L, S, tol)
    pos = k.semi_axes > 0
    inv = np.divide(1.0, k.semi_axes, out=np.full(k.semi_axes.shape, np.inf), where=pos)
    cmd = np.divide(k.commands, k.semi_axes, out=np.zeros_like(k.commands), where=pos)
    return Manipulability(inv, k.directions, cmd, k.L)
