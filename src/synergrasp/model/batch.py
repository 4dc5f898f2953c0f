"""Building many grasp models at once: over postures (a planner's inner loop), over object
centres or contact sets (sweeps), and one grasp fast.

Three builders return a :class:`GraspModelBatch` of B stacked models, each the grasp matrix G
(43)-(46), the hand Jacobian J (48)-(52), the contact stiffness K (6) and the active
internal-force basis E_s (12)-(13) (formulas: :mod:`synergrasp.model.batch_core`):

- :func:`build_postures`: one hand, B postures ``X`` (B, n), contacts fixed to links in link
  coordinates (:class:`LinkContacts`, e.g. :meth:`LinkContacts.from_grasp`), B or one object
  centre;
- :func:`build_offsets`: one grasp, B object centres ``p_PE`` (B, 3): what
  ``dataclasses.replace(grasp, p_PE=p)`` gives for each p (contacts placed by the nearest-point or
  fraction rule re-placed, contacts given in P kept), its forward kinematics done once;
- :func:`build_contact_sets`: one posture, B contact sets given in P (points, frames).

:func:`grasp_model` is the single build of a :class:`~synergrasp.model.grasp.Grasp` by the same
code (B = 1), equal to ``grasp.G``, ``grasp.J``, ``grasp.K`` and ``grasp.internal_forces().E_s``
to round-off (``tests/test_model_batch.py``).

Inputs are checked once here, at the public boundary; the kernels take checked arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..checks import ROTATION_TOL, check_array
from ..errors import InputError
from ..linalg import RankTol, _tol
from ._threads import blas_single_thread
from .batch_core import component_index, stacked_active_basis, stacked_G, stacked_Jq, stacked_K
from .contacts import Contact, ContactType
from .grasp import Grasp
from .hand import Hand
from .placement_batch import ContactPlan, transform_points
from .tree import KinematicTree

#: Instances per stacked evaluation in :func:`build_postures` (its arrays then stay in cache).
CHUNK = 512


@dataclass(frozen=True, eq=False)
class GraspModelBatch:
    """B grasp models with the same contact list (c components, n hand coordinates).

    Attributes
    ----------
    G : ndarray (B, 6, c)
        Grasp matrices (43)-(46): rows force (N) then moment about E (N·m), in P.
    J : ndarray (B, c, n)
        Hand Jacobians in the hand's coordinates (48)-(52), m/rad.
    K : ndarray (B, c, c)
        Contact stiffness (6), N/m.
    E_s : ndarray (B, c, e_max)
        Active internal-force bases (12)-(13), zero-padded: ``E_s[b, :, :e_s[b]]`` has
        orthonormal columns (N per unit coordinate), the columns after ``e_s[b]`` are zero;
        ``e_max = min(c, s)``. :meth:`basis` gives one unpadded.
    e_s : ndarray (B,) int
        ``dim range F_s`` of each instance.
    p_PC : ndarray (B, k, 3)
        Contact points in P (m).
    R_PC : ndarray (B, k, 3, 3)
        Contact frames in P (columns t1, t2, n).
    types : tuple of ContactType, length k
    W : ndarray (B, c, c)
        A square factor of K, ``K = W W^T`` (N^1/2 m^-1/2): what ``G_K^R`` (11) is computed
        from without another factorisation.
    """

    G: np.ndarray
    J: np.ndarray
    K: np.ndarray
    E_s: np.ndarray
    e_s: np.ndarray
    p_PC: np.ndarray
    R_PC: np.ndarray
    types: tuple[ContactType, ...]
    W: np.ndarray

    def __len__(self) -> int:
        return self.G.shape[0]

    def basis(self, b: int) -> np.ndarray:
        """``E_s`` (c, e_s[b]) of instance ``b``."""
        return self.E_s[b, :, : int(self.e_s[b])]


@dataclass(frozen=True, eq=False)
class GraspModel:
    """One grasp's G (6, c), J (c, n) m/rad, K (c, c) N/m and E_s (c, e_s) (see
    :class:`GraspModelBatch`); ``p_PC`` (k, 3) m and ``R_PC`` (k, 3, 3) in P."""

    G: np.ndarray
    J: np.ndarray
    K: np.ndarray
    E_s: np.ndarray
    p_PC: np.ndarray
    R_PC: np.ndarray
    types: tuple[ContactType, ...]


@dataclass(frozen=True, eq=False)
class LinkContacts:
    """k contacts fixed to links: ``links`` (k,) names, points ``p_LC`` (k, 3) (m) and frames
    ``R_LC`` (k, 3, 3) (columns t1, t2, n) in their link's frame L, and their ``types``."""

    links: tuple[str, ...]
    p_LC: np.ndarray
    R_LC: np.ndarray
    types: tuple[ContactType, ...]

    def __post_init__(self):
        k = len(self.links)
        if k == 0:
            raise InputError("contacts: expected at least one contact, got none")
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "p_LC", check_array(self.p_LC, "p_LC", (k, 3)))
        object.__setattr__(self, "R_LC", _rotations(self.R_LC, "R_LC", (k, 3, 3)))
        types = tuple(ContactType.parse(t) for t in self.types)
        if len(types) != k:
            raise InputError(f"types: expected {k} contact types (one per link), got {len(types)}")
        object.__setattr__(self, "types", types)

    @classmethod
    def from_grasp(cls, grasp: Grasp) -> LinkContacts:
        """The grasp's contacts at its posture, fixed to their links."""
        hand = grasp.hand
        names = tuple(hand.resolve_link(c.finger, c.link) for c in grasp.resolved_contacts)
        poses = hand.link_poses(grasp.posture)
        X = np.array([poses[nm] for nm in names])
        R_LP = np.swapaxes(X[:, :3, :3], -1, -2)
        p = np.array([c.p_PC for c in grasp.resolved_contacts])
        R = np.array([c.R_PC for c in grasp.resolved_contacts])
        p_LC = np.einsum("kij,kj->ki", R_LP, p - X[:, :3, 3])
        return cls(names, p_LC, R_LP @ R, grasp.contact_types)


def _rotations(R, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``R`` as rotation matrices of ``shape`` (..., 3, 3), or an InputError (as
    :func:`~synergrasp.checks.check_rotation`, to its tolerance)."""
    R = check_array(R, name, shape)
    if R.size:
        err = float(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max())
        det = np.linalg.det(R)
        if err > ROTATION_TOL or np.any(np.abs(det - 1.0) > ROTATION_TOL):
            raise InputError(
                f"{name}: expected rotation matrices (columns t1, t2, n), got max|R^T R - I| = "
                f"{err:.3g}, det between {det.min():.3g} and {det.max():.3g}; give proper rotations"
            )
    return R


def _stiffness(hand: Hand, c: int, k_stru, k_ss, C_s, C_q) -> tuple[np.ndarray, np.ndarray]:
    """``C_s`` (c, c) m/N and ``C_q`` (n, n) rad/(N·m): the matrices if given, else
    ``I / k_stru`` and ``I / k_ss`` (7)."""
    from .stiffness import check_spd, joint_compliance, structural_compliance

    C_s = structural_compliance(c, k_stru) if C_s is None else check_spd(C_s, "C_s", c)
    C_q = joint_compliance(hand.n, k_ss) if C_q is None else check_spd(C_q, "C_q", hand.n)
    return C_s, C_q


def _synergies(hand: Hand, S) -> np.ndarray:
    if S is None:
        return np.eye(hand.n)
    S = check_array(S, "S", (None, None))
    if S.shape[0] != hand.n:
        raise InputError(
            f"S: expected a synergy matrix with {hand.n} rows (one per hand coordinate), got "
            f"{S.shape[0]} rows"
        )
    return S


def _centres(p_PE, B: int) -> np.ndarray:
    p = check_array(p_PE, "object centre p_PE")
    if p.shape == (3,):
        return p[None]
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] not in (1, B):
        raise InputError(
            f"object centre p_PE: expected shape (3,) or ({B}, 3), got {p.shape}; one centre "
            "for all instances or one per instance"
        )
    return p


def _build(hand, z, o, links, types, p_PC, R_PC, p_PE, S, C_s, C_q, k_z, tol) -> GraspModelBatch:
    """The stacked model from checked arrays (the kernels of :mod:`.batch_core`), BLAS on one
    thread (:mod:`._threads`)."""
    with blas_single_thread():
        return _build_kernels(hand, z, o, links, types, p_PC, R_PC, p_PE, S, C_s, C_q, k_z, tol)


def _build_kernels(hand, z, o, links, types, p_PC, R_PC, p_PE, S, C_s, C_q, k_z, tol):
    tree = cast(KinematicTree, hand.tree)
    kidx, cidx = component_index(types)
    B = p_PC.shape[0]
    p_PE = np.broadcast_to(p_PE, (B, 3))
    G = stacked_G(p_PC, R_PC, p_PE, kidx, cidx)
    Jq = stacked_Jq(z, o, tree._moves[links], tree._revolute, p_PC, R_PC, kidx, cidx)
    J = Jq @ cast(np.ndarray, hand.coupling)
    JS = J @ S
    K, W = stacked_K(J, C_s, C_q, JS, k_z)
    E_s, e_s = stacked_active_basis(G, W, JS, tol)
    return GraspModelBatch(G, J, K, E_s, e_s, p_PC, R_PC, tuple(types), W)


def build_postures(
    hand: Hand,
    X,
    contacts: LinkContacts,
    p_PE,
    S=None,
    k_stru: float = 1000.0,
    k_ss: float = 0.1,
    C_s=None,
    C_q=None,
    k_z: float = math.inf,
    tol: RankTol | float | None = None,
) -> GraspModelBatch:
    """G, J, K and E_s at B postures ``X`` (B, n) (rad) with contacts fixed to links.

    ``p_PE`` (3,) or (B, 3) m: the object centre(s) in P. ``S`` (n, s): synergies (identity if
    omitted). Stiffness as :class:`~synergrasp.model.grasp.Grasp`: ``C_s`` (c, c) m/N or
    ``I / k_stru`` (N/m), ``C_q`` (n, n) rad/(N·m) or ``I / k_ss`` (N·m/rad), ``k_z`` the synergy
    stiffness (inf: rigid). Contact points ``p_PC = X_PL p_LC`` and frames ``R_PC = R_PL R_LC``
    move with their links.
    """
    if not isinstance(contacts, LinkContacts):
        raise InputError(f"contacts: expected LinkContacts, got {type(contacts).__name__}")
    tree = cast(KinematicTree, hand.tree)
    links = np.array([tree.link_index(nm) for nm in contacts.links], dtype=int)
    X = check_array(X, "postures", (None, hand.n))
    p_PE = _centres(p_PE, len(X))
    c = int(sum(t.size for t in contacts.types))
    C_s, C_q = _stiffness(hand, c, k_stru, k_ss, C_s, C_q)
    S = _synergies(hand, S)
    tol = _tol(tol)
    parts = []
    for i in range(0, max(len(X), 1), CHUNK):  # chunks that stay in cache
        X_PL, z, o = hand.kinematics_batch(X[i : i + CHUNK])
        Xc = X_PL[:, links]
        p_PC = transform_points(Xc, contacts.p_LC)
        R_PC = Xc[..., :3, :3] @ contacts.R_LC
        P = p_PE if len(p_PE) == 1 else p_PE[i : i + CHUNK]
        parts.append(
            _build(hand, z, o, links, contacts.types, p_PC, R_PC, P, S, C_s, C_q, k_z, tol)
        )
    return _concat(parts)


def _concat(parts: list[GraspModelBatch]) -> GraspModelBatch:
    if len(parts) == 1:
        return parts[0]
    cat = lambda k: np.concatenate([getattr(m, k) for m in parts])  # noqa: E731
    keys = ("G", "J", "K", "E_s", "e_s", "p_PC", "R_PC")
    return GraspModelBatch(*(cat(k) for k in keys), types=parts[0].types, W=cat("W"))


def build_offsets(
    grasp: Grasp, p_PE, S=None, tol: RankTol | float | None = None
) -> GraspModelBatch:
    """G, J, K and E_s of ``grasp`` with its object centre at each of ``p_PE`` (B, 3) m.

    Instance b is ``dataclasses.replace(grasp, p_PE=p_PE[b])``: contacts placed by the
    nearest-point or fraction rule follow the centre, contacts given in P stay. ``S`` (n, s)
    defaults to the grasp's full synergy matrix (as ``grasp.internal_forces()``). The
    plausibility warnings a new ``Grasp`` gives (:mod:`synergrasp.model.sanity`) are not
    repeated per centre; an undefined normal (the centre on a limb) is a ModelError.
    """
    if not isinstance(grasp, Grasp):
        raise InputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    p_PE = check_array(p_PE, "object centres p_PE", (None, 3))
    hand = grasp.hand
    plan = _plan_of(grasp)
    X_PL, z, o = _grasp_kinematics(grasp)
    p_PC, R_PC = plan.place(X_PL, p_PE)
    S = grasp.S_full if S is None else _synergies(hand, S)
    return _build(
        hand,
        z,
        o,
        plan.links,
        plan.types,
        np.ascontiguousarray(p_PC),
        np.ascontiguousarray(R_PC),
        p_PE,
        S,
        _grasp_compliance(grasp, _components(plan)),
        grasp.C_q_matrix,
        grasp.k_z,
        _tol(tol),
    )


def build_grasps(
    grasps: Sequence[Grasp], S=None, tol: RankTol | float | None = None
) -> GraspModelBatch:
    """G, J, K and E_s of B grasps of one hand with the same contact types, stiffness and
    synergies, each with its own posture, contacts (links, points, frames in P) and object
    centre: a planner's closed candidates. Instance b equals :func:`grasp_model` of
    ``grasps[b]`` (with ``S``, default the first grasp's full synergy matrix) to round-off; the
    kinematics of all postures is one call, each instance with its own links' joint masks."""
    grasps = list(grasps)
    if not grasps or not all(isinstance(g, Grasp) for g in grasps):
        raise InputError("grasps: expected a non-empty sequence of Grasp")
    g0 = grasps[0]
    hand = g0.hand
    contacts = [_placed(g) for g in grasps]
    types = tuple(c.type for c in contacts[0])
    for b, (g, cs) in enumerate(zip(grasps, contacts, strict=True)):
        if g.hand is not hand or tuple(c.type for c in cs) != types:
            raise InputError(
                f"grasps[{b}]: expected the hand and contact types of grasps[0] "
                f"({', '.join(t.value for t in types)}), got "
                f"{', '.join(c.type.value for c in cs)}"
                + ("" if g.hand is hand else " on another hand")
            )
    c = int(sum(t.size for t in types))
    C_s, C_q = _grasp_compliance(g0, c), g0.C_q_matrix
    for b, g in enumerate(grasps[1:], 1):
        if _same_stiffness(g, g0):  # one template's values (a planner's candidates)
            continue
        same = g.k_z == g0.k_z and np.array_equal(g.C_q_matrix, C_q)
        if not (same and np.array_equal(_grasp_compliance(g, c), C_s)):
            raise InputError(
                f"grasps[{b}]: expected the stiffness of grasps[0] (k_stru, k_ss, C_s, C_q, "
                "k_z: one template), got other values; build grasps of other stiffness "
                "separately"
            )
    tree = cast(KinematicTree, hand.tree)
    index: dict = {}  # (finger, link) -> tree link, each resolved once

    def link_of(c) -> int:
        key = (c.finger, c.link)
        if key not in index:
            index[key] = tree.link_index(hand.resolve_link(c.finger, c.link))
        return index[key]

    links = np.array([[link_of(c) for c in cs] for cs in contacts])  # (B, k): joint masks
    _, z, o = hand.kinematics_batch(np.array([g.posture for g in grasps]))
    p_PC = np.array([[c.p_PC for c in cs] for cs in contacts])  # (B, k, 3) m, P
    R_PC = np.array([[c.R_PC for c in cs] for cs in contacts])  # (B, k, 3, 3)
    p_PE = np.array([g.p_PE for g in grasps])  # (B, 3) m
    S = g0.S_full if S is None else _synergies(hand, S)
    return _build(hand, z, o, links, types, p_PC, R_PC, p_PE, S, C_s, C_q, g0.k_z, _tol(tol))


def _placed(g: Grasp):
    """The grasp's contacts placed (points and frames in P): as given when they are
    :class:`Contact` already (checked when the grasp was made), else resolved."""
    if all(isinstance(c, Contact) for c in g.contacts):
        return g.contacts
    return g.resolved_contacts


def build_contact_sets(
    grasp: Grasp, p_PC, R_PC, p_PE=None, S=None, tol: RankTol | float | None = None
) -> GraspModelBatch:
    """G, J, K and E_s of ``grasp`` (its hand, posture, links and contact types) with B other
    contact sets: points ``p_PC`` (B, k, 3) m and frames ``R_PC`` (B, k, 3, 3) in P, and object
    centres ``p_PE`` (3,) or (B, 3) m (the grasp's if omitted)."""
    k = len(grasp.contacts)
    p_PC = check_array(p_PC, "contact points p_PC", (None, k, 3))
    R_PC = _rotations(R_PC, "contact frames R_PC", (len(p_PC), k, 3, 3))
    p_PE = _centres(grasp.p_PE if p_PE is None else p_PE, len(p_PC))
    plan = _plan_of(grasp)
    _, z, o = _grasp_kinematics(grasp)
    S = grasp.S_full if S is None else _synergies(grasp.hand, S)
    C_s, C_q = _grasp_compliance(grasp, _components(plan)), grasp.C_q_matrix
    return _build(
        grasp.hand,
        z,
        o,
        plan.links,
        plan.types,
        p_PC,
        R_PC,
        p_PE,
        S,
        C_s,
        C_q,
        grasp.k_z,
        _tol(tol),
    )


def grasp_model(grasp: Grasp, S=None, tol: RankTol | float | None = None) -> GraspModel:
    """One grasp's G, J, K and E_s by the stacked code (B = 1): ``grasp.G``, ``grasp.J``,
    ``grasp.K`` and ``grasp.internal_forces(S=S).E_s`` (S: the full synergy matrix if omitted)
    to round-off, with the contacts placed afresh from the hand (nothing cached on the grasp)."""
    m = build_offsets(grasp, grasp.p_PE[None], S, tol)
    return GraspModel(m.G[0], m.J[0], m.K[0], m.basis(0), m.p_PC[0], m.R_PC[0], m.types)


def _plan_of(grasp: Grasp) -> ContactPlan:
    return ContactPlan.of(grasp.hand, grasp.contacts, grasp.posture, grasp.p_PE)


def _components(plan: ContactPlan) -> int:
    """c, the number of force components of a contact plan."""
    return int(sum(t.size for t in plan.types))


def _same_stiffness(g: Grasp, g0: Grasp) -> bool:
    """Whether ``g`` has ``g0``'s stiffness values themselves (the same ``C_s``, ``C_q``
    objects and equal ``k_stru``, ``k_ss``, ``k_z``): then its compliances are ``g0``'s."""
    return (
        g.C_s is g0.C_s
        and g.C_q is g0.C_q
        and g.k_stru == g0.k_stru
        and g.k_ss == g0.k_ss
        and g.k_z == g0.k_z
    )


def _grasp_compliance(grasp: Grasp, c: int) -> np.ndarray:
    """``grasp.C_s_matrix`` (c, c) m/N without resolving the grasp's contacts."""
    return grasp.C_s if grasp.C_s is not None else np.eye(c) / grasp.k_stru


def _grasp_kinematics(grasp: Grasp):
    return grasp.hand.kinematics_batch(grasp.posture[None])


__all__ = [
    "GraspModel",
    "GraspModelBatch",
    "LinkContacts",
    "build_contact_sets",
    "build_grasps",
    "build_offsets",
    "build_postures",
    "grasp_model",
]
