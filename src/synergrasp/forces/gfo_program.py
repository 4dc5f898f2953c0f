"""The grasping-force optimisation (34) in Clarabel's form: the costs and the program's rows.

Clarabel solves ``min ½ x^T P x + q^T x, A x + s = b, s in K``. For a
:class:`~synergrasp.forces.problem.ForceProblem` and a :class:`Cost`:

- f2, tau2, eta2 are solved as the equivalent QP ``min ½ ||W f||²`` with ``W = I, J^T, S^T J^T``
  (:func:`cost_weight`; same minimiser as ``min ||W f||``; ``P = E_s^T W^T W E_s``), ``x = y``;
  for tau2 and eta2 ``W`` is divided by its Frobenius norm first (same minimiser, an objective
  of order one), and the duals are those of this scaled QP;
- finf as the LP ``min r  s.t.  -r <= f_j <= r``, ``x = (y, r)``;
- rows, in order: the cone vectors ``u = T f`` of all contacts (SOC blocks, a nonnegative row
  per frictionless contact); ``f_n - f_min >= 0`` (k rows); for finf, ``r - f_j >= 0`` then
  ``r + f_j >= 0`` (2c rows); with ``f_max``, per contact the SOC ``(f_max, f_t1, f_t2, f_n)``
  (frictionless: ``(f_max, f_n)``); with torque limits, for the ``t`` limited coordinates
  ``tau_max_j - tau_j >= 0`` then ``tau_max_j + tau_j >= 0`` (2t rows, ``tau = J^T f``).

Without torque limits the rows are exactly those of the program before the limits existed, so
every earlier result is unchanged. Every row is affine in ``f = f0 + E_s y``: a fixed map ``L``
(m, c) of the pattern for the cone, ``f_min``, finf and ``f_max`` rows, ``±J^T`` (data) for the
torque rows.
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..checks import check_array, parse_choice
from ..errors import InputError
from .cones import NONNEG, SOC, ContactCones
from .conic import ConicPattern


class Cost(enum.Enum):
    """The cost ``Psi`` of (34); ``value`` is the name on the command line and in JSON."""

    F2 = "f2"
    FINF = "finf"
    TAU2 = "tau2"
    ETA2 = "eta2"

    @classmethod
    def parse(cls, value) -> Cost:
        """The member named ``value`` (a member, or its name in any case)."""
        if value.__class__ is cls:  # the common cases without parse_choice's general path
            return value
        member = _BY_VALUE.get(value) if value.__class__ is str else None
        return cast(Cost, member) if member is not None else parse_choice(cls, value, "cost")


#: Cost.F2 and Cost.FINF as module constants (reading a member off its enum class costs about
#: 70 ns in Python 3.11, a module global a tenth of it; the fast path tests them per solve).
_F2, _FINF = Cost.F2, Cost.FINF
#: The members by value, for :meth:`Cost.parse` (its ``_value2member_map_`` is a class lookup).
_BY_VALUE = {member.value: member for member in Cost}


def weight_of(cost: Cost, J, S) -> np.ndarray | None:
    """``W`` of validated ``J`` (c, n) / ``S`` (n, s) (see :func:`cost_weight`)."""
    if cost is _F2 or cost is _FINF:  # module constants: an enum member's class lookup is slow
        return None
    if J is None:
        raise InputError(f"cost {cost.value}: expected the hand Jacobian J (c x n), got none")
    if cost is Cost.TAU2:
        return J.T
    if S is None:
        raise InputError("cost eta2: expected the synergy matrix S (n x s), got none")
    return S.T @ J.T


def cost_weight(cost: Cost, c: int, J=None, S=None) -> np.ndarray | None:
    """``W`` (r, c) with ``Psi = ||W f||_2`` (None for f2, meaning ``I``, and for finf):
    ``J^T`` for tau2, ``S^T J^T`` for eta2."""
    if cost in (Cost.TAU2, Cost.ETA2) and J is not None:
        J = check_array(J, "J", (c, None))
        if S is not None:
            S = check_array(S, "S", (J.shape[1], None))
    return weight_of(cost, J, S)


@dataclass(frozen=True, eq=False)
class GFOPlan:
    """The fixed part of the GFO program of one (cost, contacts, mu, mu_t, e_s, f_max bound,
    limited coordinates) pattern, in Clarabel's form with ``x = y`` (or ``(y, r)`` for finf)::

        A = [L E_s, A_extra],   b = -L f0 + b_const(f_min, f_max)   (+ the torque rows)

    ``L`` (m, c) maps a force to the rows (see the module doc for their order), so every row is
    affine in ``f = f0 + E_s y``. ``fmin_rows`` and ``fmax_rows`` are where ``-f_min`` and
    ``f_max`` enter ``b``; ``fmax_duals`` (k, 4) the rows of each contact's ``f_max`` SOC
    (-1 padding for frictionless contacts); ``tau_rows`` the limited hand coordinates, whose
    rows start at ``tau_start`` (zero in ``L``, filled from ``J`` by :meth:`program`).
    """

    cost: Cost
    cones: ContactCones
    e: int
    has_f_max: bool
    blocks: tuple
    L: np.ndarray
    A_extra: np.ndarray
    fmin_rows: np.ndarray
    fmax_rows: np.ndarray
    fmax_duals: np.ndarray
    tau_rows: tuple
    tau_start: int
    pattern: ConicPattern

    @property
    def nvar(self) -> int:
        return self.e + self.A_extra.shape[1]

    def program(self, problem, W=None):
        """Dense ``(P, q, A, b)`` of ``problem`` (a ForceProblem); ``P`` None for finf. ``W``
        (r, c) weights tau2/eta2."""
        E_s, f0 = problem.E_s, problem.f0
        m = self.L.shape[0]
        A = np.empty((m, self.nvar))
        A[:, : self.e] = self.L @ E_s
        A[:, self.e :] = self.A_extra
        b = -(self.L @ f0)
        b[self.fmin_rows] -= problem.f_min
        b[self.fmax_rows] = problem.f_max
        if self.tau_rows:
            rows = list(self.tau_rows)
            Jt = problem.J[:, rows].T  # (t, c)
            t, r = len(rows), self.tau_start
            JtE, Jtf0, lim = Jt @ E_s, Jt @ f0, problem.tau_max[rows]
            A[r : r + t, : self.e] = JtE  # s = tau_max - J^T f >= 0
            A[r + t : r + 2 * t, : self.e] = -JtE  # s = tau_max + J^T f >= 0
            b[r : r + t] = lim - Jtf0
            b[r + t : r + 2 * t] = lim + Jtf0
        if self.cost is Cost.FINF:
            q = np.zeros(self.nvar)
            q[self.e] = 1.0
            return None, q, A, b
        if W is None:
            return E_s.T @ E_s, E_s.T @ f0, A, b
        WE = W @ E_s
        return WE.T @ WE, WE.T @ (W @ f0), A, b

    def tau_duals(self, z: np.ndarray, n: int) -> np.ndarray:
        """Duals (n, 2) of the torque rows (upper ``tau_j <= tau_max_j``, lower
        ``-tau_j <= tau_max_j``; zero for unlimited coordinates) from Clarabel's ``z``."""
        out = np.zeros((n, 2))
        t, r = len(self.tau_rows), self.tau_start
        out[list(self.tau_rows), 0] = z[r : r + t]
        out[list(self.tau_rows), 1] = z[r + t : r + 2 * t]
        return out


def _layout(cones: ContactCones, cost: Cost, has_f_max: bool):
    """Cone blocks of the GFO program (without the torque rows)."""
    blocks = [*cones.cone_blocks(), (NONNEG, cones.k)]
    if cost is Cost.FINF:
        blocks.append((NONNEG, 2 * cones.c))
    if has_f_max:
        blocks += [(SOC, 2 if t.size == 1 else 4) for t in cones.types]
    return blocks


@functools.lru_cache(maxsize=512)
def gfo_plan(
    cost: Cost, cones: ContactCones, e: int, has_f_max: bool, tau_rows: tuple = ()
) -> GFOPlan:
    """The :class:`GFOPlan` of a pattern (cached)."""
    c, k = cones.c, cones.k
    blocks = _layout(cones, cost, has_f_max)
    tau_start = sum(size for _, size in blocks)
    if tau_rows:
        blocks.append((NONNEG, 2 * len(tau_rows)))
    m = sum(size for _, size in blocks)
    L = np.zeros((m, c))
    L[np.arange(c), cones.perm] = -cones.scale  # cone vectors u = T f
    L[c + np.arange(k), cones.normal] = -1.0  # f_n - f_min >= 0
    r = c + k
    A_extra = np.zeros((m, 1 if cost is Cost.FINF else 0))
    if cost is Cost.FINF:  # r - f_j >= 0, then r + f_j >= 0
        L[r + np.arange(c), np.arange(c)] = 1.0
        L[r + c + np.arange(c), np.arange(c)] = -1.0
        A_extra[r : r + 2 * c, 0] = -1.0
        r += 2 * c
    fmax_rows, fmax_duals = [], -np.ones((k, 4), dtype=int)
    if has_f_max:  # (f_max, f_t1, f_t2, f_n) in SOC
        for i in range(k):
            rows = cones.force_rows[cones.force_owner == i]
            fmax_rows.append(r)
            fmax_duals[i, : 1 + rows.size] = np.arange(r, r + 1 + rows.size)
            L[r + 1 + np.arange(rows.size), rows] = -1.0
            r += 1 + rows.size
    mask = np.hstack([(np.abs(L) @ np.ones((c, e))) != 0.0, A_extra != 0.0])
    mask[tau_start:, :e] = True  # the torque rows: ±J^T E_s, data
    P_mask = None if cost is Cost.FINF else np.ones((e, e), dtype=bool)
    return GFOPlan(
        cost=cost,
        cones=cones,
        e=e,
        has_f_max=has_f_max,
        blocks=tuple(blocks),
        L=L,
        A_extra=A_extra,
        fmin_rows=c + np.arange(k),
        fmax_rows=np.array(fmax_rows, dtype=int),
        fmax_duals=fmax_duals,
        tau_rows=tuple(tau_rows),
        tau_start=tau_start,
        pattern=ConicPattern(mask, blocks, P_mask),
    )
