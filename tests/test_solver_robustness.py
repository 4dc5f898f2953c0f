"""The Clarabel path on instances that used to fail or flip, the retry policy and INACCURATE.

The instances are synergy subsets of the six-contact power grasp (a reconstruction), with the
bases of :func:`synergrasp.forces.batch.bases.subset_bases` (0-based synergy indices), on which the
margin program with its normalisation kept as an equality row stopped with NumericalError,
InsufficientProgress or AlmostSolved (fresh solver or reused), and on which a reused solver's
answer depended on what it had solved before.
"""

import functools

import numpy as np
import pytest

from synergrasp.forces.batch.bases import shared_model, subset_bases
from synergrasp.forces.closure import (
    INACCURATE_BAND,
    MARGIN_TOL,
    ClosureStatus,
    force_closure_arrays,
    margin_program,
)
from synergrasp.forces.cones import contact_cones
from synergrasp.forces.conic import ConicPattern, ReusableSolver, SolverCache
from synergrasp.forces.optimize import GFOStatus, optimize_forces_arrays
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

from ._cvx_reference import cvx_gfo, cvx_margin

#: Subsets whose margin program failed before the normalisation row was eliminated: Clarabel
#: status then (fresh solver unless said), t* from ECOS in the comment.
FAILED_MARGIN = [
    (0, 1, 2, 3, 4, 5, 6, 7, 9, 12, 14),  # NumericalError at iteration 1; t* = 0.0640
    (0, 2, 5, 6, 7, 9, 10, 12, 13),  # AlmostSolved; t* = -0.0108 (not force-closure)
    (0, 1, 2, 3, 4, 6, 7, 10, 11, 13),  # AlmostSolved; t* = 0.00316
    (0, 1, 2, 3, 5, 8, 9, 11, 12, 14),  # AlmostSolved; t* = 0.0221
    (0, 1, 4, 5, 6, 7, 8, 9, 11, 12, 13),  # NumericalError, reused solver
    (0, 2, 3, 4, 6, 7, 8, 9, 10, 12, 13, 14),  # NumericalError, reused solver
]
#: A GFO (f2) the reused solver left at AlmostSolved.
ALMOST_GFO = (1, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14)


@functools.cache
def _power():
    g = load_grasp(builtin_grasp_path("power_six_contacts"))
    return g, shared_model(g.G, g.J, g.K)


def _bases(subsets):
    """The bases the instances were found with: the left singular vectors of ``F S_sub`` (what
    ``subset_bases`` returned before its Gram-Schmidt path; a Clarabel iterate, and so whether a
    reused solver stops at AlmostSolved, depends on the basis, not only on its range), checked
    against ``subset_bases``' range and rank."""
    g, model = _power()
    E_gs, e_s = subset_bases(model, g.S_full, list(subsets))
    out = []
    for sub, Eb, e in zip(subsets, E_gs, e_s, strict=True):
        U = np.linalg.svd(model.F @ g.S_full[:, list(sub)], full_matrices=False)[0][:, :e]
        np.testing.assert_allclose(U @ U.T, Eb @ Eb.T, atol=1e-9)
        out.append(U)
    return out


def _closure(E, cache):
    g, model = _power()
    return force_closure_arrays(E, g.contact_types, g.mu, g.mu_t, model.rank_G, cache)


@pytest.mark.parametrize("subset", FAILED_MARGIN)
def test_margin_of_formerly_failing_instances_matches_ecos(subset):
    g, _ = _power()
    (E,) = _bases([subset])
    res = _closure(E, SolverCache())
    assert res.solver_status == "Solved" and res.solver_attempt == 1
    status, t_ref = cvx_margin(E, g.contact_types, g.mu, g.mu_t)
    assert status in ("optimal", "optimal_inaccurate")
    assert res.margin == pytest.approx(t_ref, rel=1e-6, abs=1e-9)
    want = ClosureStatus.FORCE_CLOSURE if t_ref > MARGIN_TOL else ClosureStatus.NOT_FORCE_CLOSURE
    assert res.status is want
    # the witness meets the normalisation and is as far inside every cone as the margin says
    assert res.f[contact_cones(g.contact_types, g.mu, g.mu_t).normal].sum() == pytest.approx(1.0)
    assert np.max(res.cone_residuals) <= -res.margin + 1e-8
    assert res.dual_normalisation == pytest.approx(res.margin, abs=1e-8)


def test_gfo_the_reused_solver_left_almost_solved_matches_ecos():
    g, model = _power()
    (E,) = _bases([ALMOST_GFO])
    res = optimize_forces_arrays(
        E,
        g.contact_types,
        g.mu,
        g.mu_t,
        model.rank_G,
        "f2",
        None,
        g.f_min,
        g.f_max,
        cache=SolverCache(),
    )
    assert res.status is GFOStatus.OPTIMAL
    status, value, _ = cvx_gfo(
        E, np.zeros(E.shape[0]), g.contact_types, g.mu, g.mu_t, g.f_min, g.f_max, "f2"
    )
    assert status in ("optimal", "optimal_inaccurate")
    assert res.value == pytest.approx(value, rel=1e-6)


def test_reused_and_fresh_solvers_agree_on_a_sequence_that_used_to_flip():
    # the reused solver was built on the first 11- and 12-synergy subsets, whose
    # equilibration it then applied to the instances that failed (see FAILED_MARGIN); the
    # margin program now runs without equilibration: bit for bit the fresh solver's answer
    seq = [
        tuple(range(11)),
        tuple(range(12)),
        *FAILED_MARGIN,
        (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12),
        *reversed(FAILED_MARGIN),
    ]
    cache = SolverCache()
    for E in _bases(seq):
        reused, fresh = _closure(E, cache), _closure(E, SolverCache())
        assert reused.status is fresh.status and reused.solver_status == fresh.solver_status
        assert reused.margin == fresh.margin
        np.testing.assert_array_equal(reused.y, fresh.y)
    g, model = _power()
    cache = SolverCache()
    for E in _bases([tuple(range(11)), ALMOST_GFO, *FAILED_MARGIN]):
        a, b = (
            optimize_forces_arrays(
                E,
                g.contact_types,
                g.mu,
                g.mu_t,
                model.rank_G,
                "f2",
                None,
                g.f_min,
                g.f_max,
                cache=c,
            )
            for c in (cache, SolverCache())
        )
        # the GFO keeps equilibration: equal to the solver tolerance; a reused solver's
        # non-final status (here AlmostSolved on ALMOST_GFO) is retried by a fresh one
        assert a.status is b.status and a.solver_status == b.solver_status
        assert (a.value is None) == (b.value is None)
        if b.value is not None:
            assert a.value == pytest.approx(b.value, rel=1e-9)
    assert sum(s.retries for s in cache._solvers.values()) >= 1


def _margin_solver(E):
    g, _ = _power()
    cones = contact_cones(g.contact_types, g.mu, g.mu_t)
    q, A, b, *_ = margin_program(cones, E)
    pattern = ConicPattern(np.ones(A.shape, dtype=bool), cones.cone_blocks(), equilibrate=False)
    return q, A, b, pattern


def test_a_non_final_status_is_retried_once_by_a_fresh_solver():
    (E,) = _bases([FAILED_MARGIN[0]])
    q, A, b, pattern = _margin_solver(E)
    ref = ReusableSolver(pattern).solve(q, A, b)
    assert ref.status == "Solved" and ref.attempt == 1 and ref.attempt_statuses == ("Solved",)
    # a first attempt capped at 3 iterations cannot finish; the retry (default budget) does
    capped = dict(max_iter=3)
    sol = ReusableSolver(pattern, capped).solve(q, A, b)
    assert sol.attempt_statuses == ("MaxIterations", "Solved")
    assert sol.status == "Solved" and sol.attempt == 2
    assert sol.x[-1] == pytest.approx(ref.x[-1], rel=1e-7)
    no_retry = ReusableSolver(pattern, capped, retry=False).solve(q, A, b)
    assert no_retry.status == "MaxIterations" and no_retry.attempt_statuses == ("MaxIterations",)
    # the result records the attempt
    res = _closure(E, SolverCache(overrides=capped))
    assert res.solver_attempt == 2 and res.solver_status == "Solved"
    assert res.margin == pytest.approx(ref.x[-1], rel=1e-7)


def _almost(E, max_iter):
    return _closure(E, SolverCache(overrides=dict(max_iter=max_iter), retry=False))


def _witness_margin(r):
    g, _ = _power()
    normal = contact_cones(g.contact_types, g.mu, g.mu_t).normal
    return np.min(-r.cone_residuals) / r.f[normal].sum()


def test_an_almost_solved_margin_near_margin_tol_is_inaccurate_unless_the_witness_decides():
    # t* = 1.06e-6 (ECOS): within INACCURATE_BAND of MARGIN_TOL. Clarabel capped at 5 and 6
    # iterations (no retry) stops at reduced accuracy.
    g, _ = _power()
    (E,) = _bases([(0, 1, 2, 3, 4, 6, 8, 9, 12, 13)])
    _, t_ref = cvx_margin(E, g.contact_types, g.mu, g.mu_t)
    assert 0 < t_ref - MARGIN_TOL < INACCURATE_BAND
    assert _closure(E, SolverCache()).status is ClosureStatus.FORCE_CLOSURE
    r = _almost(E, 5)
    assert r.solver_status == "AlmostSolved" and abs(r.margin - MARGIN_TOL) <= INACCURATE_BAND
    assert _witness_margin(r) <= MARGIN_TOL
    assert r.status is ClosureStatus.INACCURATE and not r.is_force_closure
    assert r.reason.startswith("Clarabel reached only reduced accuracy (AlmostSolved)")
    # one more iteration: still AlmostSolved, but the witness force itself is strictly inside
    # every cone by more than MARGIN_TOL, which proves force closure
    r = _almost(E, 6)
    assert r.solver_status == "AlmostSolved" and _witness_margin(r) > MARGIN_TOL
    assert r.status is ClosureStatus.FORCE_CLOSURE
    assert r.reason.endswith("(Clarabel AlmostSolved: reduced accuracy)")


def test_an_almost_solved_margin_far_from_margin_tol_keeps_its_decision():
    g, _ = _power()
    (E,) = _bases([FAILED_MARGIN[1]])  # t* = -0.0108: clearly not force-closure
    _, t_ref = cvx_margin(E, g.contact_types, g.mu, g.mu_t)
    r = _almost(E, 5)
    assert r.solver_status == "AlmostSolved"
    assert abs(r.margin - MARGIN_TOL) > INACCURATE_BAND
    assert r.margin == pytest.approx(t_ref, abs=INACCURATE_BAND)
    assert r.status is ClosureStatus.NOT_FORCE_CLOSURE
    assert r.reason.endswith("(Clarabel AlmostSolved: reduced accuracy)")


def test_internal_forces_without_normal_components_are_not_force_closure_without_a_solve():
    g, model = _power()
    cones = contact_cones(g.contact_types, g.mu, g.mu_t)
    tangential = np.setdiff1d(np.arange(cones.c), cones.normal)[:4]
    E = np.zeros((cones.c, tangential.size))
    E[tangential, np.arange(tangential.size)] = 1.0
    res = force_closure_arrays(E, g.contact_types, g.mu, g.mu_t, model.rank_G, SolverCache())
    assert res.status is ClosureStatus.NOT_FORCE_CLOSURE
    assert res.reason == "no controllable internal force has a nonzero total normal force"
    assert res.solver_status == "not called" and res.margin is None
