"""One grasp, many synergy selections: the records the study tables are made of.

:class:`CaseModel` holds a grasp and what does not depend on the synergy selection (G, J, K,
the contact cones); :meth:`CaseModel.evaluate` takes a 1-based synergy subset and returns the
table rows for it: the subspace dimension e_s, force closure (Definition 1) and the optimum of
each requested GFO cost (34). :meth:`CaseModel.barrier` minimises V (35)-(42).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..forces.barrier import BarrierResult, barrier_quality_arrays
from ..forces.closure import ClosureStatus, force_closure_arrays
from ..forces.cones import ContactCones, contact_cones
from ..forces.optimize import GFOStatus, optimize_forces_arrays
from ..model.grasp import Grasp
from ..model.subspaces import InternalForces, internal_forces

#: The GFO costs of (34), by the names used in the tables: ||f||_2, ||f||_inf (component-wise),
#: ||tau||_2 (tau = J^T f), ||eta||_2 (eta = S^T J^T f).
COSTS = ("f2", "finf", "tau2", "eta2")


def synergy_label(subset: Sequence[int]) -> str:
    """``[5, 6, 7]`` → ``"S5,S6,S7"``."""
    return ",".join(f"S{i}" for i in subset)


def _cell(v) -> float:
    """A float for a table cell; NaN where the result has no value (its status says why)."""
    return math.nan if v is None else float(v)


@dataclass(frozen=True, eq=False)
class CaseModel:
    """A grasp prepared for sweeps over synergy selections.

    Build it with :meth:`of` (optionally with ``dataclasses.replace`` changes such as
    ``k_ss=``, ``k_stru=``, ``p_PE=``; a moved centre re-places the nearest-rule contacts).
    """

    grasp: Grasp

    @classmethod
    def of(cls, grasp: Grasp, **changes) -> CaseModel:
        return cls(replace(grasp, **changes) if changes else grasp)

    @cached_property
    def G(self) -> np.ndarray:
        """Grasp matrix (6, c)."""
        return self.grasp.G

    @cached_property
    def J(self) -> np.ndarray:
        """Hand Jacobian (c, n), m/rad."""
        return self.grasp.J

    @cached_property
    def K(self) -> np.ndarray:
        """Contact stiffness (c, c), N/m."""
        return self.grasp.K

    @cached_property
    def cones(self) -> ContactCones:
        g = self.grasp
        return contact_cones(g.contact_types, g.mu, g.mu_t)

    def cones_mu(self, mu: float) -> ContactCones:
        g = self.grasp
        return contact_cones(g.contact_types, mu, g.mu_t)

    @property
    def k(self) -> int:
        """Number of contacts."""
        return self.cones.k

    def internal(self, subset: Sequence[int]) -> InternalForces:
        """Internal-force subspaces with the 1-based synergy ``subset``."""
        S = self.grasp.synergy_matrix(subset=list(subset))
        return internal_forces(self.G, self.J, self.K, S)

    def f0(self, model: InternalForces) -> np.ndarray:
        """``G_K^R w_E`` (c,), N: the particular solution of (11)."""
        return model.G_KR @ self.grasp.w_E

    def evaluate(
        self,
        subset: Sequence[int],
        costs: Sequence[str] = COSTS,
        f_min: float | None = None,
        f_max: float | None = None,
    ) -> list[dict]:
        """Rows for one synergy selection: one per cost (or one with ``cost = ""`` if none).

        Columns: ``synergies`` (label), ``s``, ``e_s``, ``closure`` (status), ``margin``,
        ``cost``, ``status``, ``value`` (the optimal cost; N for f2/finf, N·m for tau2/eta2),
        ``f_norm2`` (N), ``f_norm_inf`` (N), ``f_n_min`` (least normal force, N).
        """
        g = self.grasp
        f_min = g.f_min if f_min is None else f_min
        f_max = g.f_max if f_max is None else f_max
        model = self.internal(subset)
        cl = force_closure_arrays(model.E_s, g.contact_types, g.mu, g.mu_t, model.rank_G)
        base = {
            "synergies": synergy_label(subset),
            "s": len(subset),
            "e_s": model.e_s,
            "closure": cl.status.value,
            "margin": _cell(cl.margin),
        }
        if not costs:
            return [{**base, "cost": "", "status": cl.status.value, "value": math.nan}]
        rows = []
        f0 = self.f0(model)
        for cost in costs:
            if cl.status is ClosureStatus.FORCE_CLOSURE:
                res = optimize_forces_arrays(
                    model.E_s,
                    g.contact_types,
                    g.mu,
                    g.mu_t,
                    model.rank_G,
                    cost,
                    f0,
                    f_min,
                    f_max,
                    J=self.J,
                    S=model.S,
                )
                status, value, f = res.status.value, res.value, res.f
            else:  # the paper's curves are undefined where the grasp is not force-closure
                status, value, f = GFOStatus.NOT_FORCE_CLOSURE.value, None, None
            rows.append(
                {
                    **base,
                    "cost": cost,
                    "status": status,
                    "value": _cell(value),
                    "f_norm2": math.nan if f is None else float(np.linalg.norm(f)),
                    "f_norm_inf": math.nan if f is None else float(np.max(np.abs(f))),
                    "f_n_min": math.nan if f is None else float(f[self.cones.normal].min()),
                }
            )
        return rows

    def barrier(
        self, subset: Sequence[int], mu: float, f_min: float, f_max: float, eps: float
    ) -> tuple[dict, BarrierResult]:
        """Minimise V (35) with the synergies ``subset`` (:mod:`synergrasp.forces.barrier`, Newton);
        the table row and the full result.

        Row columns: ``synergies``, ``s``, ``e_s``, ``status``, ``V`` (1/N²), ``V_f``, ``V_m``,
        ``V_M``, ``quality`` (1/V, N²), ``Theta`` (rad), ``theta_i``, ``psi_f_i``, ``psi_m_i``,
        ``psi_M_i`` (N) for contacts i = 1..k, ``iterations``. Without a strictly feasible force
        V is not defined (the paper's curves stop): status ``no_strictly_feasible_start``, NaN.
        """
        g = self.grasp
        model = self.internal(subset)
        res = barrier_quality_arrays(
            model.E_s,
            g.contact_types,
            mu,
            g.mu_t,
            model.rank_G,
            f_min,
            f_max,
            eps,
            f0=self.f0(model),
        )
        row = {
            "synergies": synergy_label(subset),
            "s": len(subset),
            "e_s": model.e_s,
            "status": res.status.value,
            "V": _cell(res.V),
            "V_f": _cell(res.V_f),
            "V_m": _cell(res.V_m),
            "V_M": _cell(res.V_M),
            "quality": _cell(res.quality),
            "Theta": _cell(res.Theta),
            "iterations": res.iterations,
        }
        fric = {c: j for j, c in enumerate(res.friction_contacts)}
        for i in range(self.k):
            row[f"theta_{i + 1}"] = math.nan if res.theta is None else float(res.theta[i])
            row[f"psi_f_{i + 1}"] = (
                math.nan if res.psi_f is None or i not in fric else float(res.psi_f[fric[i]])
            )
            row[f"psi_m_{i + 1}"] = math.nan if res.psi_m is None else float(res.psi_m[i])
            row[f"psi_M_{i + 1}"] = math.nan if res.psi_M is None else float(res.psi_M[i])
        return row, res
