"""A grasp: hand, posture, object centre, contacts, synergies, stiffness and force limits.

:class:`Grasp` is an immutable value; ``dataclasses.replace(grasp, p_PE=...)`` gives the same
grasp with the object moved, contacts placed by the nearest-point rule recomputed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import cast

import numpy as np

from ..checks import (
    check_array,
    check_nonnegative,
    check_positive,
    check_rotation,
    check_tau_max,
    check_vector,
)
from ..errors import InputError
from ..linalg import RankTol
from .contacts import (
    Contact,
    ContactType,
    check_contacts,
    contact_at_fraction,
    contact_label,
    contact_nearest_to_centre,
    contact_offsets,
)
from .grasp_matrix import grasp_matrix
from .hand import Hand
from .hand_jacobian import hand_jacobian
from .sanity import check_grasp
from .stiffness import K_SS_NOMINAL, K_STRU_NOMINAL, check_spd, contact_stiffness
from .subspaces import InternalForces, internal_forces
from .synergies import SynergyBasis, select_synergies


@dataclass(frozen=True, eq=False)
class ContactSpec:
    """How to place one contact: explicitly, or by the paper's nearest-point rule.

    With ``p_PC`` omitted the contact is the point of the limb nearest to the object centre,
    normal towards the centre (:func:`~synergrasp.model.contacts.contact_nearest_to_centre`). With
    ``p_PC`` (3,) in P (m) give either ``R_PC`` (3, 3) or ``normal`` (3,) (into the object).
    With ``fraction`` in [0, 1] (SynGrasp's ``SGaddContact`` alpha) the contact is the point
    ``a + fraction (b - a)`` of the limb segment ``a -> b`` (0: the link's base joint, 1: its
    end), moving with the posture; its normal is ``normal`` (3,) in P if given, else towards the
    object centre (as SynGrasp's ``SGmakeObject``).
    """

    finger: str
    link: int | str
    type: ContactType = ContactType.HARD_FINGER
    p_PC: np.ndarray | None = None
    R_PC: np.ndarray | None = None
    normal: np.ndarray | None = None
    fraction: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "type", ContactType.parse(self.type))
        label = contact_label(self.finger, self.link)
        if self.fraction is not None:
            t = float(self.fraction)
            if not 0.0 <= t <= 1.0 or self.p_PC is not None or self.R_PC is not None:
                raise InputError(
                    f"{label}: fraction: expected a number in [0, 1] (0: link base, 1: link end) "
                    f"and no point or frame, got fraction {self.fraction!r}"
                )
            object.__setattr__(self, "fraction", t)
            if self.normal is not None:
                object.__setattr__(self, "normal", check_vector(self.normal, f"{label} normal", 3))
            return
        if self.p_PC is None:
            if self.R_PC is not None or self.normal is not None:
                raise InputError(f"{label}: a frame or normal needs a point; give 'point' too")
            return
        object.__setattr__(self, "p_PC", check_vector(self.p_PC, f"{label} point", 3))
        if (self.R_PC is None) == (self.normal is None):
            raise InputError(f"{label}: expected exactly one of a frame or a normal with the point")
        if self.R_PC is not None:
            object.__setattr__(self, "R_PC", check_rotation(self.R_PC, f"{label} frame"))

    @property
    def nearest(self) -> bool:
        """True if placed by the nearest-point rule."""
        return self.p_PC is None and self.fraction is None

    def resolve(self, hand: Hand, x, p_PE) -> Contact:
        """The :class:`Contact` for posture ``x`` (n,) and object centre ``p_PE`` (3,)."""
        if self.fraction is not None:
            return contact_at_fraction(
                hand, x, self.finger, self.link, self.fraction, p_PE, self.type, self.normal
            )
        if self.nearest:
            return contact_nearest_to_centre(hand, x, self.finger, self.link, p_PE, self.type)
        hand.resolve_link(self.finger, self.link)
        p_PC = cast(np.ndarray, self.p_PC)  # not nearest, no fraction: __post_init__ checked it
        if self.R_PC is not None:
            return Contact(self.finger, self.link, p_PC, self.R_PC, self.type)
        return Contact.from_normal(self.finger, self.link, p_PC, self.normal, self.type)


@dataclass(frozen=True, eq=False)
class Grasp:
    """Everything the model needs about one grasp (SI units, palm frame P).

    Attributes
    ----------
    hand : Hand
    posture : ndarray, shape (n,)
        Hand coordinates at the grasp (rad).
    p_PE : ndarray, shape (3,)
        Object centre E in P (m); moments are taken about it.
    contacts : tuple of ContactSpec or Contact
    synergies : SynergyBasis or ndarray, shape (n, n_syn)
        The full synergy matrix; :meth:`synergy_matrix` selects columns.
    k_stru : float
        Contact (structural) stiffness (N/m); used when ``C_s`` is not given, as
        ``C_s = I / k_stru`` (7). A soft finger's torsional component gets the same diagonal entry
        (then in rad/(N·m)); give ``C_s`` to set it separately.
    k_ss : float
        Joint stiffness (N·m/rad); used when ``C_q`` is not given.
    C_s : ndarray, shape (c, c), optional
        Structural compliance (m/N).
    C_q : ndarray, shape (n, n), optional
        Joint compliance (rad/(N·m)).
    mu : float
        Friction coefficient (> 0).
    mu_t : float
        Torsional friction coefficient of soft fingers (m): the elliptic cone (33) is
        ``sqrt((f_t1^2 + f_t2^2) / mu^2 + m_n^2 / mu_t^2) <= f_n``. Default 1.0, the paper's value
        (whose unit the paper does not state).
    f_min : float
        Least normal force (N), >= 0.
    f_max : float
        Largest contact force magnitude (N), ``inf`` for none; ``f_min <= f_max``.
    w_E : ndarray, shape (6,)
        External wrench to balance: force (N) then moment about E (N·m), in P.
    name : str
    tau_max : ndarray, shape (n,), optional
        Torque limit of every hand coordinate (N·m; ``inf`` for an unlimited one; a number is
        used for all): the force programs keep ``|(J^T f)_j| <= tau_max_j``. With coupled joints
        (one coordinate driving several joints) ``(J^T f)_j`` is the coordinate's combined
        effort, i.e. the limit of the actuator that drives it (see
        :mod:`synergrasp.forces.problem`). None: no limits.
    k_z : float
        Synergy stiffness (N·m per unit activation), ``K_z = k_z I``; ``inf`` (default): rigid
        synergies, the paper's model. Finite: K becomes SynGrasp's equivalent stiffness
        (:mod:`synergrasp.model.compliance`), which depends on the synergies engaged.
    """

    hand: Hand
    posture: np.ndarray
    p_PE: np.ndarray
    contacts: tuple
    synergies: SynergyBasis | np.ndarray | None = None
    k_stru: float = K_STRU_NOMINAL
    k_ss: float = K_SS_NOMINAL
    C_s: np.ndarray | None = None
    C_q: np.ndarray | None = None
    mu: float = 1.0
    mu_t: float = 1.0
    f_min: float = 0.1
    f_max: float = math.inf
    w_E: np.ndarray = field(default_factory=lambda: np.zeros(6))
    name: str = "grasp"
    tau_max: np.ndarray | None = None
    k_z: float = math.inf
    _S_full: np.ndarray = field(init=False, repr=False, compare=False)  # set in __post_init__

    def __post_init__(self):
        if not isinstance(self.hand, Hand):
            raise InputError(f"hand: expected a Hand, got {type(self.hand).__name__}")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("posture", self.hand.check_coordinates(self.posture))
        set_("p_PE", check_vector(self.p_PE, "object centre", 3))
        set_("w_E", check_vector(self.w_E, "w_E", 6))
        set_("k_stru", check_positive(self.k_stru, "k_stru"))
        set_("k_ss", check_positive(self.k_ss, "k_ss"))
        set_("mu", check_positive(self.mu, "mu"))
        set_("mu_t", check_positive(self.mu_t, "mu_t"))
        set_("f_min", check_nonnegative(self.f_min, "f_min"))
        if not float(self.k_z) > 0.0:
            raise InputError(f"k_z: expected a synergy stiffness > 0 (inf: rigid), got {self.k_z}")
        set_("k_z", float(self.k_z))
        f_max = float(self.f_max)
        if math.isnan(f_max) or f_max <= 0.0:
            raise InputError(f"f_max: expected a number > 0 (or inf for no limit), got {f_max}")
        if self.f_min > f_max:
            raise InputError(f"f_min, f_max: expected f_min <= f_max, got {self.f_min} > {f_max}")
        set_("f_max", f_max)
        specs = tuple(self.contacts)
        if not specs:
            raise InputError("contacts: expected at least one contact, got none")
        for c in specs:
            if not isinstance(c, Contact | ContactSpec):
                raise InputError(
                    f"contacts: expected Contact or ContactSpec, got {type(c).__name__}"
                )
        set_("contacts", specs)
        n = self.hand.n
        set_("tau_max", check_tau_max(self.tau_max, n))
        syn = self.synergies
        if syn is None:
            syn = np.eye(n)
        S_full = (
            syn.S if isinstance(syn, SynergyBasis) else check_array(syn, "synergies", (None, None))
        )
        if S_full.shape[0] != n:
            raise InputError(
                f"synergies: expected a matrix with {n} rows (one per hand coordinate "
                f"{', '.join(self.hand.coordinate_names)}), got {S_full.shape[0]} rows"
            )
        set_("_S_full", S_full)
        if self.C_q is not None:
            set_("C_q", check_spd(self.C_q, "C_q", n))
        c = int(sum(ContactType.parse(s.type).size for s in specs))
        if self.C_s is not None:
            set_("C_s", check_spd(self.C_s, "C_s", c))
        check_grasp(self)  # warnings for likely unit mistakes; errors for impossible contacts

    # ---- resolved model quantities -------------------------------------------------------
    @cached_property
    def resolved_contacts(self) -> tuple[Contact, ...]:
        """The contacts at this posture and object centre."""
        out = []
        for s in self.contacts:
            out.append(
                s if isinstance(s, Contact) else s.resolve(self.hand, self.posture, self.p_PE)
            )
        return check_contacts(self.hand, out)

    @property
    def S_full(self) -> np.ndarray:
        """The full synergy matrix (n, n_syn)."""
        return self._S_full

    @property
    def n(self) -> int:
        return self.hand.n

    @property
    def c(self) -> int:
        return int(contact_offsets(self.resolved_contacts)[-1])

    @property
    def contact_types(self) -> tuple[ContactType, ...]:
        return tuple(c.type for c in self.resolved_contacts)

    @cached_property
    def G(self) -> np.ndarray:
        """Grasp matrix (6, c) (43)-(46)."""
        return grasp_matrix(self.resolved_contacts, self.p_PE)

    @cached_property
    def J(self) -> np.ndarray:
        """Hand Jacobian (c, n) in the hand's coordinates (48)-(52)."""
        return hand_jacobian(self.hand, self.posture, self.resolved_contacts)

    @property
    def C_s_matrix(self) -> np.ndarray:
        """Structural compliance (c, c), m/N: ``C_s`` or ``I / k_stru`` (7)."""
        return self.C_s if self.C_s is not None else np.eye(self.c) / self.k_stru

    @property
    def C_q_matrix(self) -> np.ndarray:
        """Joint compliance (n, n), rad/(N·m): ``C_q`` or ``I / k_ss`` (7)."""
        return self.C_q if self.C_q is not None else np.eye(self.n) / self.k_ss

    @cached_property
    def K(self) -> np.ndarray:
        """Contact stiffness (c, c), N/m (6)."""
        return contact_stiffness(self.J, self.C_s_matrix, self.C_q_matrix)

    def synergy_matrix(self, first: int | None = None, subset: Sequence[int] | None = None):
        """``S`` (n, s): the first ``first`` synergies or a 1-based ``subset`` (all if neither)."""
        return select_synergies(self.S_full, first=first, subset=subset)

    def internal_forces(
        self,
        first: int | None = None,
        subset: Sequence[int] | None = None,
        S=None,
        tol: RankTol | float | None = None,
    ) -> InternalForces:
        """The internal-force subspaces (11)-(18) with the chosen synergies (or matrix ``S``)."""
        if S is None:
            S = self.synergy_matrix(first, subset)
        elif first is not None or subset is not None:
            raise InputError("synergies: give S, first or subset, not several")
        return internal_forces(self.G, self.J, self.K_with(S), S, tol)

    def K_with(self, S) -> np.ndarray:
        """Contact stiffness (c, c) N/m with synergies ``S`` (n, s) engaged: ``K`` (6) for rigid
        synergies (``k_z = inf``), else SynGrasp's ``K_eq`` with ``K_z = k_z I``."""
        if math.isinf(self.k_z):
            return self.K
        from .compliance import equivalent_contact_stiffness

        return equivalent_contact_stiffness(
            self.J, self.C_s_matrix, self.C_q_matrix, np.asarray(S, float), self.k_z
        )
