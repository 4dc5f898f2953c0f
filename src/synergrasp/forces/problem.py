"""The force problem: everything the force programs need about one grasp and synergy selection.

A :class:`ForceProblem` is a frozen value built and validated once — from a
:class:`~synergrasp.model.grasp.Grasp` and a synergy selection (:func:`force_problem`,
:meth:`ForceProblem.from_grasp`) or from plain arrays (:meth:`ForceProblem.from_arrays`) — and
then taken, unchecked, by every program: force closure (:func:`synergrasp.forces.closure.solve_closure`,
Definition 1), the force optimisation with each cost (:func:`synergrasp.forces.optimize.solve_gfo`,
(34)), the barrier (:func:`synergrasp.forces.barrier.solve_barrier`, (35)-(42)) and the batched
path (:mod:`synergrasp.forces.batch`, one problem per instance). The public functions of those
modules (``force_closure``, ``optimize_forces_arrays``, ...) build one and call the program.

What it holds (c force components, k contacts, e_s internal-force coordinates, n hand
coordinates, s synergies; contact frames for forces, the palm frame P for the model)::

    f = f0 + E_s y                       (11)   the contact forces of internal coordinates y
    f in every friction cone (cones)     (32)-(33)
    f_n,i >= f_min,  ||f_i|| <= f_max    (34)
    |tau_j| <= tau_max_j,  tau = J^T f   joint-torque limits, one per hand coordinate

Torque limits. ``tau = J^T f`` (n,) N·m is the generalised force the contact forces load each
*hand coordinate* with (``J`` is the hand Jacobian in the hand's coordinates, (48)-(52)). For a
hand whose coordinates are its joints that is each joint's torque. For coupled joints (a
coordinate ``x_j`` driving several joints, ``q = C x + q_0``) it is the combined effort
``sum_i C_ij tau_i`` on the coordinate — the load of the actuator (or tendon) that drives it,
not of each joint; a limit per joint of a coupled group is not expressible here. ``tau_max_j``
is ``inf`` for an unlimited coordinate; the barrier index V (35) has no torque term and ignores
the limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import (
    check_array,
    check_nonnegative,
    check_rank_G,
    check_tau_max,
    check_vector,
)
from ..errors import InputError
from ..model.subspaces import InternalForces
from .cones import ContactCones, contact_cones


@dataclass(frozen=True, eq=False)
class ForceProblem:
    """One force problem (see the module doc). Build it with :func:`force_problem`,
    :meth:`from_grasp` or :meth:`from_arrays`, which validate; the constructor itself trusts
    its arguments (the programs never check them again).

    Attributes
    ----------
    cones : ContactCones
        Contact types, ``mu`` and ``mu_t`` (:mod:`synergrasp.forces.cones`).
    E_s : ndarray, shape (c, e_s)
        Basis of the active internal forces (N per unit coordinate), contact frames.
    rank_G : int
        Rank of the grasp matrix (< 6: not force-closure, no solve).
    f0 : ndarray, shape (c,)
        Particular force ``G_K^R w_E (+ P_s z)`` (N) (11).
    f_min : float
        Least normal force (N), >= 0.
    f_max : float
        Largest contact force norm (N); ``inf`` for none.
    J : ndarray, shape (c, n), or None
        Hand Jacobian (m/rad): gives ``tau``, the costs tau2/eta2 and the torque limits.
    S : ndarray, shape (n, s), or None
        Synergy matrix (rad per unit synergy): gives ``eta`` and the cost eta2.
    tau_max : ndarray, shape (n,), or None
        Torque limit of every hand coordinate (N·m, ``inf``: none); None for no limits.
    model : InternalForces or None
        The grasp-level subspaces this problem came from (:meth:`from_grasp`; None from arrays).
    """

    cones: ContactCones
    E_s: np.ndarray
    rank_G: int
    f0: np.ndarray
    f_min: float = 0.1
    f_max: float = math.inf
    J: np.ndarray | None = None
    S: np.ndarray | None = None
    tau_max: np.ndarray | None = None
    model: InternalForces | None = None

    @property
    def c(self) -> int:
        return self.cones.c

    @property
    def k(self) -> int:
        return self.cones.k

    @property
    def e(self) -> int:
        """``e_s``, the number of internal-force coordinates."""
        return int(self.E_s.shape[1])

    @property
    def has_f_max(self) -> bool:
        return math.isfinite(self.f_max)

    @property
    def tau_rows(self) -> tuple[int, ...]:
        """Hand coordinates with a finite torque limit (() without limits)."""
        if self.tau_max is None:
            return ()
        return tuple(int(j) for j in np.nonzero(np.isfinite(self.tau_max))[0])

    @property
    def infeasible_means_not_closure(self) -> bool:
        """Whether an infeasible GFO alone proves the grasp not force-closure: ``f0 = 0``,
        ``f_min > 0`` and no upper limit (``f_max``, ``tau_max``). A force-closure grasp has an
        internal force strictly inside every cone (Definition 1), and that force scaled until
        every ``f_n >= f_min`` is feasible, since the cones are cones and nothing bounds it."""
        return self.f_min > 0 and not self.has_f_max and not self.tau_rows and not np.any(self.f0)

    def structural_reason(self) -> str | None:
        """Why the grasp cannot be force-closure without solving anything (None if it may be)."""
        return structural_reason(self.rank_G, self.e)

    def tau(self, f) -> np.ndarray | None:
        """``J^T f`` (n,) N·m, or None without ``J``."""
        return None if self.J is None else self.J.T @ f

    @classmethod
    def from_arrays(
        cls,
        E_s,
        types: Sequence,
        mu: float,
        mu_t: float,
        rank_G: int,
        f0=None,
        f_min: float = 0.1,
        f_max: float = math.inf,
        J=None,
        S=None,
        tau_max=None,
    ) -> ForceProblem:
        """A validated problem from arrays (shapes and units as the attributes; ``types`` the
        contact types, ``mu`` > 0, ``mu_t`` > 0 in m, ``f0`` zero if omitted; ``tau_max`` a
        number for every coordinate or (n,), which needs ``J``)."""
        cones = contact_cones(types, mu, mu_t)
        E_s = _float_rows(E_s, "E_s", cones.c, 2)
        f0 = np.zeros(cones.c) if f0 is None else _float_rows(f0, "f0", cones.c, 1)
        f_min, f_max = check_limits(f_min, f_max)
        if J is not None:
            J = check_array(J, "J", (cones.c, None))
            if S is not None:
                S = check_array(S, "S", (J.shape[1], None))
        elif S is not None:
            S = check_array(S, "S", (None, None))
        if tau_max is not None:
            if J is None:
                raise InputError(
                    "tau_max: torque limits need the hand Jacobian J (c x n), got none; pass J"
                )
            tau_max = check_tau_max(tau_max, J.shape[1])
        if not (type(rank_G) is int and 0 <= rank_G <= 6):  # the common case without the ABC test
            rank_G = check_rank_G(rank_G)
        if cls is not ForceProblem:
            return cls(cones, E_s, rank_G, f0, f_min, f_max, J, S, tau_max)
        # the frozen dataclass's fields written into the new object's dictionary instead of ten
        # object.__setattr__ calls (about 1.5 us per solve): the same object, no __post_init__
        out = object.__new__(ForceProblem)
        d = out.__dict__
        d["cones"], d["E_s"], d["rank_G"], d["f0"], d["f_min"] = cones, E_s, rank_G, f0, f_min
        d["f_max"], d["J"], d["S"], d["tau_max"], d["model"] = f_max, J, S, tau_max, None
        return out

    @classmethod
    def from_grasp(
        cls,
        grasp,
        first: int | None = None,
        subset: Sequence[int] | None = None,
        S=None,
        z=None,
    ) -> ForceProblem:
        """The problem of ``grasp`` (its ``mu``, ``mu_t``, ``f_min``, ``f_max``, ``w_E`` and
        ``tau_max``) with the first ``first`` synergies, a 1-based ``subset`` or a synergy
        matrix ``S`` (n, s) (all synergies if none is given), and an optional preload ``z``
        (p_s,) on the passive internal forces ``P_s``. The grasp validated its own fields."""
        model = grasp.internal_forces(first=first, subset=subset, S=S)
        return cls(
            contact_cones(grasp.contact_types, grasp.mu, grasp.mu_t),
            model.E_s,
            model.rank_G,
            particular_force(model, grasp.w_E, z),
            grasp.f_min,
            grasp.f_max,
            model.J,
            model.S,
            getattr(grasp, "tau_max", None),
            model,
        )


#: The problem of a grasp and a synergy selection: :meth:`ForceProblem.from_grasp`.
force_problem = ForceProblem.from_grasp


def structural_reason(rank_G: int, e_s: int) -> str | None:
    """Why a grasp cannot be force-closure without solving anything (None if it may be)."""
    if rank_G < 6:
        return f"rank G = {rank_G} < 6: some object wrenches cannot be resisted by the contacts"
    if e_s < 1:
        return "e_s = 0: the synergies control no internal force"
    return None


def check_limits(f_min, f_max) -> tuple[float, float]:
    """``(f_min, f_max)`` as floats: ``f_min >= 0`` finite, ``f_max > 0`` or inf (None: inf),
    ``f_min <= f_max``."""
    if not (isinstance(f_min, float) and math.isfinite(f_min) and f_min >= 0.0):
        f_min = check_nonnegative(f_min, "f_min")  # the slow path, with its error message
    f_max = math.inf if f_max is None else float(f_max)
    if math.isnan(f_max) or f_max <= 0.0:
        raise InputError(f"f_max: expected a number > 0 (N) or inf for none, got {f_max}")
    if f_min > f_max:
        raise InputError(f"f_min, f_max: expected f_min <= f_max, got {f_min} > {f_max}")
    return f_min, f_max


#: numpy's float64 dtype (an array of another float64 dtype object, e.g. with metadata, takes
#: the general path of :func:`_float_rows`: the same result).
_FLOAT64 = np.dtype(np.float64)


def _float_rows(x, name: str, rows: int, ndim: int) -> np.ndarray:
    """:func:`~synergrasp.checks.check_array` of ``x`` with shape ``(rows,)`` (``ndim`` 1) or
    ``(rows, any)`` (2): a float64 copy, finite. An ndarray already of that dtype and shape
    with finite entries is copied without the general path (its conversion and shape test:
    about 1.5 instead of 3.7 us for the power grasp's E_s, per solve); anything else, every
    error message included, goes through ``check_array``."""
    if (
        type(x) is np.ndarray
        and x.dtype is _FLOAT64  # identity: a dtype comparison converts its other side first
        and x.ndim == ndim
        and x.shape[0] == rows
        and np.count_nonzero(np.isfinite(x)) == x.size  # .all() is a ufunc reduction: slower
    ):
        return x.copy()
    return check_array(x, name, (rows,) if ndim == 1 else (rows, None))


def particular_force(model, w_E=None, z=None) -> np.ndarray:
    """``f0 = G_K^R w_E + P_s z`` (c,) N (11) for an :class:`InternalForces` model."""
    f0 = np.zeros(model.c) if w_E is None else model.G_KR @ check_vector(w_E, "w_E", 6)
    if z is not None:
        z = check_vector(z, "preload z", model.p_s)
        f0 = f0 + model.P_s @ z
    return f0


__all__ = [
    "ForceProblem",
    "check_limits",
    "force_problem",
    "particular_force",
    "structural_reason",
]
