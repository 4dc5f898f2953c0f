"""All quality indices of one grasp: SynGrasp's, the Ferrari-Canny epsilons and the paper's.

:func:`grasp_metrics` is what ``synergrasp analyze GRASP --metrics`` prints (under ``metrics``
in ``--json``, keys as in :meth:`GraspMetrics.to_dict`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..forces import barrier_quality, force_closure, optimize_forces
from .epsilon import M_DEFAULT, Epsilon, ferrari_canny_linearised
from .epsilon_exact import ferrari_canny_exact
from .indices import (
    Manipulability,
    SynGraspIndices,
    characteristic_length,
    force_manipulability,
    kinematic_manipulability,
    syngrasp_indices,
)


@dataclass(frozen=True, eq=False)
class GraspMetrics:
    """Quality indices of a grasp with a chosen synergy selection (see :func:`grasp_metrics`).

    ``syngrasp`` (SynGraspIndices, with ``J``: every joint), ``epsilon_l1``, ``epsilon_linf``
    (linearised, ``m`` edges), ``epsilon_exact`` (L1, exact cones), ``epsilon_exact_linf``,
    ``kinematic``, ``force`` (Manipulability of ``J S``), the paper's indices: ``closure_margin``
    (t* of Definition 1, fraction of the total normal force; None without a solve),
    ``barrier_quality`` (1/V(y*), (35)-(42); None where undefined, e.g. f_max = inf), ``f2_opt`` (optimal
    ``||f||_2`` in N of (34); None without an optimum); ``L`` (m), ``m``.
    """

    syngrasp: SynGraspIndices
    epsilon_l1: Epsilon
    epsilon_linf: Epsilon
    epsilon_exact: Epsilon
    epsilon_exact_linf: Epsilon
    kinematic: Manipulability
    force: Manipulability
    closure_margin: float | None
    barrier_quality: float | None
    f2_opt: float | None
    L: float
    m: int

    def to_dict(self) -> dict:
        """The JSON object of ``analyze --metrics --json`` (its ``metrics`` key)."""
        sg = self.syngrasp
        return {
            "sigma_min_G": sg.sigma_min_G,
            "isotropy_G": sg.isotropy_G,
            "ellipsoid_volume": sg.ellipsoid_volume,
            "dist_singular": sg.dist_singular,
            "unif_transf": sg.unif_transf,
            "epsilon_l1": self.epsilon_l1.value,
            "epsilon_linf": self.epsilon_linf.value,
            "epsilon_exact": self.epsilon_exact.value,
            "epsilon_exact_linf": self.epsilon_exact_linf.value,
            "closure_margin": self.closure_margin,
            "barrier_quality": self.barrier_quality,
            "f2_opt": self.f2_opt,
            "kin_manipulability_axes": self.kinematic.semi_axes,
            "force_manipulability_axes": self.force.semi_axes,
            "L": self.L,
            "m": self.m,
            "sv_G_scaled": sg.sv_G,
            "sv_H_scaled": sg.sv_H,
        }


def grasp_metrics(
    grasp,
    first: int | None = None,
    subset: Sequence[int] | None = None,
    L: float | None = None,
    m: int = M_DEFAULT,
    tol=None,
) -> GraspMetrics:
    """Every index of :class:`GraspMetrics` for ``grasp`` with synergies ``first``/``subset``.

    ``L`` (m): the torque scale; default :func:`~synergrasp.metrics.indices.characteristic_length`
    of the resolved contacts about the object centre. ``m``: edges per linearised cone.
    """
    contacts = grasp.resolved_contacts
    if L is None:
        L = characteristic_length(np.array([c.p_PC for c in contacts]), grasp.p_PE)
    G, J = grasp.G, grasp.J
    S = grasp.synergy_matrix(first, subset)
    types, mu, mu_t = grasp.contact_types, grasp.mu, grasp.mu_t
    fc = force_closure(grasp, first=first, subset=subset)
    # V (35) needs a finite f_max (38): without one the barrier index is undefined (None)
    bq = barrier_quality(grasp, first=first, subset=subset) if np.isfinite(grasp.f_max) else None
    opt = optimize_forces(grasp, "f2", first=first, subset=subset)
    quality = getattr(bq, "quality", None)
    return GraspMetrics(
        syngrasp=syngrasp_indices(G, J, L, tol=tol),
        epsilon_l1=ferrari_canny_linearised(G, types, mu, mu_t, L, m, "l1"),
        epsilon_linf=ferrari_canny_linearised(G, types, mu, mu_t, L, m, "linf"),
        epsilon_exact=ferrari_canny_exact(G, types, mu, mu_t, L, "l1"),
        epsilon_exact_linf=ferrari_canny_exact(G, types, mu, mu_t, L, "linf"),
        kinematic=kinematic_manipulability(G, J, L, S, tol),
        force=force_manipulability(G, J, L, S, tol),
        closure_margin=fc.margin,
        barrier_quality=None if quality is None or not np.isfinite(quality) else float(quality),
        f2_opt=float(cast(float, opt.value)) if opt.status.has_solution else None,
        L=float(L),
        m=int(m),
    )
