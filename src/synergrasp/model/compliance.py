"""Compliant synergies, the grasp stiffness matrix and the quasi-static response, as SynGrasp.

The paper's synergies are rigid: the reference posture is ``q_r = S z`` exactly (8). SynGrasp
(Malvezzi and Prattichizzo, ICRA 2014; Prattichizzo, Malvezzi, Bicchi, RSS 2010) adds a
synergy stiffness ``K_z`` (s, s): the actual activation ``z`` differs from the commanded
``z_r`` under the synergy forces ``sigma = S^T tau`` (10)::

    sigma = K_z (z_r - z)                       (synergies, N·m per unit activation)
    tau   = K_q (S z - q)                       (joints (9), N·m)
    lambda = K_c (J q - G^T u)                  (contacts (5), N)
    G lambda + w_ext = 0                        (object equilibrium, (1))

with ``K_c = C_s^-1``, ``K_q = C_q^-1`` and ``C_z = K_z^-1`` (``C_z = 0``: rigid synergies,
the paper's model and the default). The three compliances are in series, so the contact
forces see the equivalent stiffness (SynGrasp's ``Kceq``)::

    K_eq = (C_s + J C_q J^T + J S C_z S^T J^T)^-1                               (c, c) N/m

which is the paper's ``K`` (6) when ``C_z = 0``; every formula of (11)-(31) holds with ``K_eq``
for ``K`` (``lambda = K_eq (J S z_r - G^T u)``). The object's grasp stiffness (SGgraspStiffness,
geometric terms neglected as there) is ``K_G = G K_eq G^T`` (6, 6): ``w_ext = K_G delta u`` for
a held synergy command. Geometric (Hessian) stiffness terms are not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_array, check_vector
from ..errors import InputError
from ..linalg import null_space
from .stiffness import check_spd, check_symmetric


def synergy_compliance(K_z, s: int) -> np.ndarray:
    """``C_z = K_z^-1`` (s, s) from ``K_z``: None or ``inf`` (rigid, ``C_z = 0``), a positive
    number (``K_z = k_z I``) or an (s, s) symmetric positive definite matrix (N·m/rad)."""
    if K_z is None:
        return np.zeros((s, s))
    if np.ndim(K_z) == 0:
        k = float(K_z)
        if not k > 0.0:
            raise InputError(f"K_z: expected a synergy stiffness > 0 (or inf: rigid), got {k}")
        return np.zeros((s, s)) if np.isinf(k) else np.eye(s) / k
    K_z = check_spd(K_z, "K_z", s)
    return np.linalg.inv(K_z)


def equivalent_contact_stiffness(J, C_s, C_q, S, K_z=None) -> np.ndarray:
    """``K_eq = (C_s + J C_q J^T + J S C_z S^T J^T)^-1`` (c, c) N/m (module doc).

    ``J`` (c, n) m/rad; ``C_s`` (c, c) m/N; ``C_q`` (n, n) rad/(N·m); ``S`` (n, s); ``K_z`` as
    :func:`synergy_compliance` (default rigid: the paper's K (6)).
    """
    J = check_array(J, "J", (None, None))
    c, n = J.shape
    C_s = check_spd(C_s, "C_s", c)
    C_q = check_symmetric(C_q, "C_q", n)
    S = check_array(S, "S", (n, None))
    JS = J @ S
    M = C_s + J @ C_q @ J.T + JS @ synergy_compliance(K_z, S.shape[1]) @ JS.T
    M = 0.5 * (M + M.T)
    L = np.linalg.cholesky(M)
    Linv = np.linalg.solve(L, np.eye(c))
    return Linv.T @ Linv


def grasp_stiffness(G, K_eq) -> np.ndarray:
    """``K_G = G K_eq G^T`` (6, 6) (SGgraspStiffness): rows and columns (force N, moment N·m)
    against (displacement m, rotation rad) of the object about E, in P. Symmetric positive
    semidefinite; definite iff rank G = 6."""
    G = check_array(G, "G", (6, None))
    K_eq = check_symmetric(K_eq, "K_eq", G.shape[1])
    KG = G @ K_eq @ G.T
    return 0.5 * (KG + KG.T)


@dataclass(frozen=True, eq=False)
class QuasistaticResponse:
    """SGquasistatic's outputs for a synergy command ``delta_z_r`` (and an external wrench).

    ``delta_u`` (6,) object displacement (m, rad) about E in P; ``delta_lambda`` (c,) contact
    forces (N, contact frames); ``delta_tau`` (n,) joint torques (N·m); ``delta_q`` (n,) actual
    joints (rad); ``delta_sigma`` (s,) synergy forces (N·m); ``delta_z`` (s,) actual
    activations; ``delta_qr`` (n,) reference joints ``S delta_z_r`` (rad).
    """

    delta_u: np.ndarray
    delta_lambda: np.ndarray
    delta_tau: np.ndarray
    delta_q: np.ndarray
    delta_sigma: np.ndarray
    delta_z: np.ndarray
    delta_qr: np.ndarray


def quasistatic_response(G, J, C_s, C_q, S, delta_z_r, K_z=None, w_ext=None):
    """Solve the quasi-static equilibrium of the module doc for ``delta_z_r`` (s,) and an
    external wrench ``w_ext`` (6,) on the object (N, N·m; default 0).

    The unknowns ``(delta_u, delta_lambda, delta_q, delta_z)`` solve the four balance
    equations as one linear system (compliance form, so rigid synergies ``C_z = 0`` are
    regular); nothing from :func:`equivalent_contact_stiffness` is used, which makes it an
    independent check of ``K_G``. Requires rank G = 6 for a unique object motion.
    """
    G = check_array(G, "G", (6, None))
    c = G.shape[1]
    J = check_array(J, "J", (c, None))
    n = J.shape[1]
    C_s, C_q = check_spd(C_s, "C_s", c), check_symmetric(C_q, "C_q", n)
    S = check_array(S, "S", (n, None))
    s = S.shape[1]
    z_r = check_vector(delta_z_r, "delta_z_r", s)
    w = np.zeros(6) if w_ext is None else check_vector(w_ext, "w_ext", 6)
    C_z = synergy_compliance(K_z, s)
    Z = np.zeros
    # rows: contacts (c), joints (n), synergies (s), object (6); columns: u, lambda, q, z
    A = np.block(
        [
            [G.T, C_s, -J, Z((c, s))],
            [Z((n, 6)), C_q @ J.T, np.eye(n), -S],
            [Z((s, 6)), C_z @ S.T @ J.T, Z((s, n)), np.eye(s)],
            [Z((6, 6)), G, Z((6, n)), Z((6, s))],
        ]
    )
    b = np.concatenate([np.zeros(c + n), z_r, -w])
    try:
        x = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        raise InputError(
            "quasistatic_response: the equilibrium has no unique solution (rank G < 6: the "
            "contacts do not fix the object); add contacts"
        ) from None
    du, lam, q, z = np.split(x, np.cumsum([6, c, n]))
    tau = J.T @ lam
    return QuasistaticResponse(
        delta_u=du,
        delta_lambda=lam,
        delta_tau=tau,
        delta_q=q,
        delta_sigma=S.T @ tau,
        delta_z=z,
        delta_qr=S @ z_r,
    )


def grasp_stiffness_of(grasp, first=None, subset=None) -> np.ndarray:
    """``K_G`` (6, 6) of a :class:`~synergrasp.model.grasp.Grasp` with its ``k_z`` and the
    chosen synergies (SGgraspStiffness)."""
    S = grasp.synergy_matrix(first, subset)
    return grasp_stiffness(grasp.G, grasp.K_with(S))


def grasp_quasistatic(grasp, delta_z_r, first=None, subset=None, w_ext=None):
    """:func:`quasistatic_response` of a :class:`~synergrasp.model.grasp.Grasp` (its ``C_s``,
    ``C_q``, ``k_z``) for a command ``delta_z_r`` of the chosen synergies (SGquasistatic)."""
    S = grasp.synergy_matrix(first, subset)
    return quasistatic_response(
        grasp.G, grasp.J, grasp.C_s_matrix, grasp.C_q_matrix, S, delta_z_r, grasp.k_z, w_ext
    )


@dataclass(frozen=True, eq=False)
class RigidBodyMotions:
    """SGrbMotions: the synergy commands that move hand and object without changing any contact
    force (Prattichizzo, Malvezzi, Bicchi, RSS 2010).

    ``Z_rb`` (s, r): orthonormal basis of ``null(F_s)``, ``F_s = (I - G_K^R G) K J S`` (12)-(13),
    so ``r = s - e_s``; ``U_rb`` (6, r): the object displacement ``(G K G^T)^-1 G K J S Z_rb``
    (m, rad) each produces; ``Q_rb`` (n, r): the joint displacement ``S Z_rb`` (rad, no torque).
    """

    Z_rb: np.ndarray
    U_rb: np.ndarray
    Q_rb: np.ndarray


def rigid_body_motions(G, J, K, S, tol=None) -> RigidBodyMotions:
    """:class:`RigidBodyMotions` of ``G`` (6, c), ``J`` (c, n), ``K`` (c, c) N/m (``K`` or
    ``K_eq``), ``S`` (n, s)."""
    from .subspaces import internal_forces

    model = internal_forces(G, J, K, S, tol)
    ref = float(np.linalg.norm(model.K @ model.J @ model.S, 2)) if model.S.size else 0.0
    Z = null_space(model.F_s, model.tol, ref)
    U = model.G_KR.T @ (model.J @ model.S @ Z) if Z.size else np.zeros((6, 0))
    return RigidBodyMotions(Z_rb=Z, U_rb=U, Q_rb=model.S @ Z)
