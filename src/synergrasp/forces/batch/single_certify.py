"""The certificates of one fast-path solution (:mod:`.single`), compiled or in numpy.

:func:`certificates` computes every quantity the acceptance test (:func:`accept`) needs from
the iterate ``(x, z)`` of the program ``(G, h)`` that :func:`.single._assemble` builds: one call
of the compiled ``_certify.gfo_certificates`` (``_certify.c`` documents its outputs), or
:func:`_certify_numpy`, the same in numpy, which is its reference in the tests and its fallback
without a C compiler.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..gfo_program import Cost
from .certificates import FEAS_TOL, GAP_TOL
from .single_closure import _certify  # None without a C compiler: the numpy certificates

if TYPE_CHECKING:
    from .single_program import SinglePlan

#: Largest ``|E_s^T E_s - I|`` for which the reduced f2 program is the GFO (its optimum within
#: about this much, relative, of the GFO's: far below ``GAP_TOL``).
ORTHONORMAL_TOL = 1e-12


def _certify_numpy(plan: SinglePlan, G, h, x, z, E, f0, q, heads, tails, owner):
    """``(f (c,), out (10,))`` as the compiled ``gfo_certificates`` computes them (``_certify.c``
    documents ``out``), in numpy: the reference the tests hold the compiled one to, and what
    runs when it is not built."""
    e = E.shape[1]
    f = f0 + E @ x[:e]
    # the rows of s = h - G x are the cone vectors u = T f, f_n - f_min, the torque slacks and
    # the f_max SOCs (f_max, f_i), so one product and one per-cone norm give every residual
    s = h - G @ x
    st_ = s[tails]
    soc_res = np.sqrt(np.bincount(owner, st_ * st_, minlength=q.size)) - s[heads]
    n_csoc = plan.n_contact_soc
    n_free = int(plan.fmin_rows[0])  # the frictionless cone rows come first, then f_n - f_min
    k = plan.fmin_rows.size
    cone_violation = max(
        float(soc_res[:n_csoc].max()) if n_csoc else -math.inf,
        -float(s[:n_free].min()) if n_free else -math.inf,
    )
    normal_margin = float(s[n_free : n_free + k].min())
    fmax = soc_res[plan.fmax_socs]
    force_excess = float(fmax.max()) if fmax.size else -math.inf
    tau_viol = -float(s[plan.l - 2 * plan.n_tau : plan.l].min()) if plan.n_tau else -math.inf
    r = G.T @ z + plan.cvec
    zt = z[tails]
    in_cone = bool((z[: plan.l] >= 0.0).all()) and bool(
        (np.sqrt(np.bincount(owner, zt * zt, minlength=q.size)) <= z[heads]).all()
    )
    out = np.array(
        [
            cone_violation,
            normal_margin,
            force_excess,
            tau_viol,
            float(h @ z),
            math.sqrt(float(r @ r)),
            math.sqrt(float(x @ x)),
            float(in_cone),
            float(np.abs(f).max()),
            math.sqrt(float(f @ f)),
            float(np.abs(E.T @ E - np.eye(e)).max()) if plan.spec[9] and e else 0.0,
        ]
    )
    return f, out


def certificates(plan: SinglePlan, G, h, x, z, E, f0, q, heads, tails, owner):
    """``(f (c,), out (11,))``: the force ``f0 + E y`` and the certificate quantities of the
    iterate ``(x, z)`` of the program ``(G, h)`` (:func:`_assemble`), from the compiled
    ``_certify.gfo_certificates`` (one call) or, when it is not built, :func:`_certify_numpy`.
    ``out``: cone violation, normal margin, force excess, torque violation, ``h^T z``,
    ``||G^T z + c||``, ``||x||``, z in the dual cone (1.0 / 0.0), ``max|f|``, ``||f||`` and,
    for the reduced f2 program (:data:`REDUCED_F2`), ``max|E^T E - I|`` (else 0)."""
    if _certify is None:
        return _certify_numpy(plan, G, h, x, z, E, f0, q, heads, tails, owner)
    m, nx = G.shape
    c, e = E.shape
    if not E.flags.c_contiguous:
        E = np.ascontiguousarray(E)
    s, f, out = np.empty(m), np.empty(c), np.empty(11)
    _certify.gfo_certificates(G, h, plan.cvec, x, z, E, f0, q, plan.spec, s, f, out, m, nx, c, e)
    return f, out


def accept(plan: SinglePlan, cost: Cost, out: np.ndarray, upper: float) -> bool:
    """Whether the certificate quantities ``out`` (:func:`certificates`) prove the iterate
    optimal: every cone, ``f_min``, ``f_max`` and torque limit met to ``FEAS_TOL`` relative to
    ``max(1, max|f|)``, the dual iterate in the dual cone, and the cost ``upper`` within
    ``GAP_TOL * max(1, upper)`` of the dual bound ``-h^T z - ||G^T z + c|| * 2 (1 + ||x||)``;
    for the reduced f2 program the bound is the GFO's only when ``E_s`` has orthonormal columns,
    to :data:`ORTHONORMAL_TOL`."""
    viol, margin, excess, tau_viol, hz, rnorm, xnorm, in_cone, f_abs, _, orth = out.tolist()
    # max(viol, -margin, excess, tau_viol) and max(1.0, .) written out (the builtin's calls
    # cost more than the comparisons; the same values, NaN included: a later argument replaces
    # the running maximum only where it compares greater)
    if -margin > viol:
        viol = -margin
    if excess > viol:
        viol = excess
    if tau_viol > viol:
        viol = tau_viol
    lower = -hz - rnorm * 2.0 * (1.0 + xnorm)
    return (
        orth <= ORTHONORMAL_TOL
        and viol <= FEAS_TOL * (f_abs if f_abs > 1.0 else 1.0)
        and in_cone == 1.0
        and upper - lower <= GAP_TOL * (upper if upper > 1.0 else 1.0)
    )
