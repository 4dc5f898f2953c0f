"""The fast path's closure test: a not-force-closure grasp decided by one margin program.

With ``f0 = 0`` (no external wrench, no preload) and ``f_min > 0`` the force optimisation (34)
is feasible only if the grasp is force-closure: a feasible force ``f = E_s y`` has every
``f_n >= f_min > 0`` and lies in every cone, so ``f / sum f_n`` is feasible for the margin
program (:mod:`synergrasp.forces.closure`) with margin ``>= 0``. A certified upper bound
``t_up < 0`` of the margin therefore proves the GFO infeasible, and the grasp not
force-closure (``t* <= t_up < MARGIN_TOL``): the status the Clarabel path gives such a problem
(its GFO is infeasible, its closure NOT_FORCE_CLOSURE; :mod:`synergrasp.forces.optimize`). It is
the rule the batched path uses to skip those instances (:func:`.solve.solve_gfo_batch`), with
the same certificates (:func:`.solve.solve_closure_batch`): the dual iterate in the dual cone,
``t_up - t_lo <= BRACKET_TOL`` (``t_lo`` the margin of the returned force itself) and
``||sum_i E_s[normal_i]|| > 1e-6``; the bound it needs is stricter than the batch's
``-DECISION_BAND``: ``t_up < -INACCURATE_BAND`` (:data:`INFEASIBLE_BELOW`), so that Clarabel's
own margin, even where it stops at AlmostSolved, is outside the band in which the Clarabel
path calls the closure INACCURATE (and the GFO INFEASIBLE).

Why it exists: the interior-point method cannot detect infeasibility, so such a GFO runs to its
iteration limit (or a zero pivot) and then goes to Clarabel, which solves the GFO and the
closure: on the random grasps of ``benchmarks/bench_solve_growth.py`` with 20 and more contacts
most grasps are not force-closure, and that was most of the fast path's cost. The margin
program is smaller than the GFO (``c`` rows, ``e_s`` variables; about 45% of the GFO's
interior-point time there).

Most grasps of that benchmark that are not force-closure at c >= 20 have a margin of 0 (to
1e-11): no margin certificate proves their GFO infeasible, only Clarabel's infeasibility
detection does. Their Clarabel fallback also solves its own margin program, although the
certificate here often decides the closure (NOT_FORCE_CLOSURE by the batch's rule): on some of
them (4 of the 16 grasps with 25 and 30 contacts of that benchmark) Clarabel's margin stops at
AlmostSolved within ``INACCURATE_BAND`` of ``MARGIN_TOL``, its closure is INACCURATE and the
Clarabel path's status INFEASIBLE, which the fast path must keep (statuses identical).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..closure import INACCURATE_BAND, MARGIN_TOL
from ..cones import ContactCones
from ..problem import ForceProblem
from ..status import Status
from .certificates import A_NORM_MIN, BRACKET_TOL, DECISION_BAND, in_cone
from .ipm import STATUS_NAMES, _ipm, solve_cone_batch
from .programs import _friction_rows

try:
    from . import _certify  # built by setup.py; typed by _certify.pyi
except ImportError:  # an install without a C compiler: numpy
    _certify = None

#: Certified margin bound below which a GFO with ``f0 = 0``, ``f_min > 0`` is decided
#: infeasible (not force-closure) **(choice)**: ``-INACCURATE_BAND``, beyond the band of
#: :mod:`synergrasp.forces.closure` in which an AlmostSolved Clarabel margin makes the closure
#: INACCURATE (the strictly negative margins of the random grasps of ``bench_solve_growth.py``
#: are all below -4e-4, so none is lost to it).
INFEASIBLE_BELOW = -INACCURATE_BAND


@dataclass(frozen=True, eq=False)
class MarginCertificate:
    """The certified margin of a grasp: ``margin`` the margin ``t_lo`` of the returned force
    (a lower bound on ``t*``), ``upper`` the certified upper bound ``t_up``, ``iterations`` of
    the margin program, ``status`` its interior-point status (text)."""

    margin: float
    upper: float
    iterations: int
    status: str

    @property
    def infeasible_gfo(self) -> bool:
        """``t_up < INFEASIBLE_BELOW``: with ``f0 = 0``, ``f_min > 0`` the GFO is infeasible and
        the Clarabel path's status NOT_FORCE_CLOSURE."""
        return self.upper < INFEASIBLE_BELOW

    @property
    def closure(self) -> Status | None:
        """FORCE_CLOSURE / NOT_FORCE_CLOSURE when the bracket is clear of ``MARGIN_TOL`` by
        ``DECISION_BAND`` (the batch's rule), else None."""
        if self.margin > MARGIN_TOL + DECISION_BAND:
            return Status.FORCE_CLOSURE
        if self.upper < MARGIN_TOL - DECISION_BAND:
            return Status.NOT_FORCE_CLOSURE
        return None

    @property
    def reason(self) -> str:
        if self.closure is Status.FORCE_CLOSURE:
            return (
                f"an internal force lies inside every cone with margin {self.margin:.3g} of "
                "sum f_n (certified)"
            )
        return (
            f"margin {self.margin:.3g} <= {MARGIN_TOL:g} (certified at most {self.upper:.3g}): "
            "no controllable internal force lies strictly inside every friction cone"
        )


def decides(problem: ForceProblem) -> bool:
    """Whether the closure can decide the GFO of ``problem``: ``f0 = 0`` and ``f_min > 0``."""
    return problem.f_min > 0.0 and not problem.f0.any()


@functools.lru_cache(maxsize=512)
def _layout(cones: ContactCones):
    """``(rows, first, l, q, spec)`` of the margin program of ``cones`` (cached): the rows of
    ``u = T f`` in program order (frictionless orthant rows, then the SOC blocks), where ``t``
    comes off (each block's first row), the orthant size, the SOC sizes (int64) and the
    compiled certificates' row spec (only ``l``: no row group of the GFO's)."""
    lin, soc, q = _friction_rows(cones)
    rows = np.concatenate([lin, soc]).astype(int)
    first = np.zeros(cones.c)
    first[cones.offsets[:-1]] = 1.0
    spec = np.array([lin.size, 0, 0, 0, 0, 0, 0, 0, 0, 0], dtype=np.int64)
    return rows, first[rows], int(lin.size), np.array(q, dtype=np.int64), spec


def not_closure(problem: ForceProblem) -> MarginCertificate | None:
    """The certificate of ``problem``'s margin when it proves the GFO infeasible and the grasp
    not force-closure (``t_up < INFEASIBLE_BELOW``; see the module doc), else None."""
    cert = margin_certificate(problem)
    return cert if cert is not None and cert.infeasible_gfo else None


def margin_certificate(problem: ForceProblem) -> MarginCertificate | None:
    """The certified margin of ``problem`` (None when its certificates fail).

    The program is :func:`.programs.margin_stack`'s for one instance (:func:`margin_program`),
    solved with the batch's settings, and certified as :func:`.solve.solve_closure_batch`
    certifies it (:func:`verdict`)."""
    prog = margin_program(problem)
    if prog is None:
        return None
    G, h, cvec, l, q = prog[:5]
    return verdict(problem, prog, *solve_one(G, h, cvec, l, q, BATCH_TOL, BATCH_MAX_ITER, 1))


def margin_program(problem: ForceProblem):
    """``(G (c, e), h (c,), cvec (e,), l, q, EN (c, e - 1), f0 (c,))`` of the margin program of
    ``problem``: ``y = y_p + N w``, ``x = (w, t)``, minimise ``-t``, rows ``T E y - t`` (on each
    block's first entry) in the cones; the force of an iterate is ``f0 + EN w`` (``f0 = E y_p``,
    ``EN = E N``). None when ``||sum_i E_s[normal_i]|| <= A_NORM_MIN`` (left to Clarabel)."""
    cones, E = problem.cones, problem.E_s
    c, e = E.shape
    rows, first, l, q, _ = _layout(cones)
    # eliminate sum f_n = 1 (closure.eliminate_normalisation for one basis, in fewer calls):
    # y = a / ||a||² + N w, N the Householder complement of a (linalg.complement_bases)
    a = E[cones.normal].sum(axis=0)
    a_norm = math.sqrt(float(a @ a))
    if not a_norm > A_NORM_MIN:
        return None
    y_p = a / (a_norm * a_norm)
    v = a / a_norm
    v[0] += 1.0 if v[0] >= 0.0 else -1.0
    N = (_eye(e) - np.multiply.outer(v * (2.0 / float(v @ v)), v))[:, 1:]
    TE = cones.scale[rows, None] * E[cones.perm[rows]]
    G = np.empty((c, e))
    np.matmul(TE, N, out=G[:, : e - 1])
    np.negative(G[:, : e - 1], out=G[:, : e - 1])
    G[:, e - 1] = first
    return G, TE @ y_p, _cvec(e), l, q, np.ascontiguousarray(E @ N), E @ y_p


def verdict(problem: ForceProblem, prog, x, z, st, it) -> MarginCertificate | None:
    """The certificate of the iterate ``(x, z)`` (status ``st`` (1,), ``it`` (1,) iterations)
    of the margin program ``prog`` (:func:`margin_program`) when the dual iterate lies in the
    dual cone and the bracket ``[t_lo, t_up]`` is within ``BRACKET_TOL``; ``t_lo`` is the margin
    of the iterate's force itself, ``t_up`` the dual objective plus the dual residual times a
    bound on ``||x||`` (:func:`.certificates.dual_bound`). None otherwise."""
    cones = problem.cones
    G, h, cvec, l, q, EN, f0 = prog
    c, e = G.shape
    if _certify is not None:
        s, f, out = np.empty(c), np.empty(c), np.empty(11)
        spec = _layout(cones)[4]
        _certify.gfo_certificates(G, h, cvec, x, z, EN, f0, q, spec, s, f, out, c, e, c, e - 1)
        hz, rnorm, z_in, f_norm = float(out[4]), float(out[5]), out[7] == 1.0, float(out[9])
    else:
        f = f0 + EN @ x[: e - 1]
        r = G.T @ z + cvec
        hz, rnorm, f_norm = float(h @ z), math.sqrt(float(r @ r)), math.sqrt(float(f @ f))
        z_in = bool(in_cone(z[None], l, q)[0])
    lo = float(np.min(-cones.cone_residuals(f)) / f[cones.normal].sum())
    up = hz + rnorm * 2.0 * (1.0 + f_norm + abs(float(x[-1])))
    if not (z_in and up - lo <= BRACKET_TOL):
        return None
    name = STATUS_NAMES.get(int(st[0]), f"status {int(st[0])}")
    return MarginCertificate(lo, up, int(it[0]), f"ipm {name}, margin certified")


@functools.lru_cache(maxsize=64)
def _eye(e: int) -> np.ndarray:
    return np.eye(e)


@functools.lru_cache(maxsize=64)
def _cvec(e: int) -> np.ndarray:
    """The margin program's cost ``-t`` (e,)."""
    cvec = np.zeros(e)
    cvec[e - 1] = -1.0
    return cvec


#: The batch's settings (:func:`.ipm.solve_cone_batch`'s defaults: one refinement step), for
#: the margin program.
BATCH_TOL, BATCH_MAX_ITER = 1e-9, 60


def solve_one(G, h, cvec, l, q, tol, max_iter, refine):
    """``(x, z, status (1,), iterations (1,))`` of one program ``G`` (m, nx), ``h`` (m,)
    (C-contiguous float64): the compiled routine called directly on the calling thread (it
    checks every buffer's size itself), without the batch wrapper's copies and checks; the
    wrapper when the compiled method is missing (its warning and status)."""
    if _ipm is None:
        x, _, z, st, it = solve_cone_batch(G[None], h[None], cvec, l, q, tol, tol, max_iter)
        return x[0], z[0], st, it
    m, nx = G.shape
    x, s, z = np.zeros(nx), np.zeros(m), np.zeros(m)
    st, it = np.zeros(1, dtype=np.int8), np.zeros(1, dtype=np.int32)
    _ipm.solve_batch(G, h, cvec, q, x, s, z, st, it, 1, m, nx, l, tol, tol, max_iter, refine, 1)
    return x, z, st, it
