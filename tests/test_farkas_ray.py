"""The early Farkas ray test of the single solve (``_farkas_ray.h``, ``_ipm.farkas_ray``).

Seeded random grasps of c = 3..30 hard-finger contacts (as ``benchmarks/bench_solve_growth.py``
builds them; many are not force-closure): every ray the compiled call returns is checked
here from the program assembled in numpy, independently of the C test (in the cone, h^T z =
-1, radius -h^T z / ||G^T z|| >= 1e8 by numpy's own products); with the test on, every
program the method does not stop as infeasible is solved bit for bit as with it off (a
failed try leaves the iterate alone); the fast path's statuses are the Clarabel path's and its
optima within 1e-6.
"""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.batch import single
from synergrasp.forces.batch.certificates import in_cone
from synergrasp.forces.batch.ipm import INFEASIBLE, INFEASIBLE_RADIUS, infeasibility_radius
from synergrasp.forces.batch.single_program import _assemble, single_plan
from synergrasp.forces.conic import SolverCache
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.optimize import solve_gfo

from .test_fused_rows import _growth

pytestmark = pytest.mark.skipif(
    single._ipm is None or not hasattr(single._ipm, "farkas_ray_rounds"),
    reason="the compiled interior-point method is not built",
)

CONTACTS = (3, 6, 10, 15, 20, 25, 30)


@pytest.fixture(scope="module")
def problems():
    return _growth(CONTACTS, 4, with_model=True)


def _solve(plan, p, on: bool, dry: bool = False, rounds: int | None = None):
    ext = single._ipm
    was = ext.farkas_ray(on)  # pyright: ignore[reportOptionalMemberAccess]
    was_dry = ext.farkas_ray_dry(dry)  # pyright: ignore[reportOptionalMemberAccess]
    was_rounds = ext.farkas_ray_rounds(3)  # pyright: ignore[reportOptionalMemberAccess]
    ext.farkas_ray_rounds(was_rounds if rounds is None else rounds)  # pyright: ignore[reportOptionalMemberAccess]
    try:
        return single._solve_single(plan, p)
    finally:
        ext.farkas_ray(was)  # pyright: ignore[reportOptionalMemberAccess]
        ext.farkas_ray_dry(was_dry)  # pyright: ignore[reportOptionalMemberAccess]
        ext.farkas_ray_rounds(was_rounds)  # pyright: ignore[reportOptionalMemberAccess]


def test_every_early_ray_is_a_farkas_certificate_checked_in_numpy(problems):
    """Each program the call stops INFEASIBLE with the ray test on: the returned z, against
    the program assembled in numpy (``_assemble``), lies in the cone, has h^T z = -1 and
    proves a radius >= 1e8 by numpy's products (and by ``ipm.infeasibility_radius``; the
    figures differ where ``G^T z`` is round-off, about 1e14); it stops no later than without
    the test, which on these grasps needs 9-20 iterations (or stops at a zero pivot)."""
    early = 0
    for p in problems:
        plan = single_plan(Cost.F2, p.cones, p.e, False, ())
        _, z, _, _, st, it, _, radius = _solve(plan, p, True)
        if st[0] != INFEASIBLE:
            continue
        G, h, q, *_ = _assemble(plan, p, None)
        assert bool(in_cone(z[None], plan.l, q)[0])
        assert float(h @ z) == pytest.approx(-1.0, rel=1e-12)
        by_numpy = -float(h @ z) / float(np.linalg.norm(G.T @ z))
        assert by_numpy >= INFEASIBLE_RADIUS
        assert radius >= INFEASIBLE_RADIUS  # the C test's own figure (another sum order)
        assert float(np.linalg.norm(G.T @ z)) <= 1e-8  # G^T z = 0 to 1e-8 against h^T z = -1
        assert float(infeasibility_radius(G[None], h[None], z[None], plan.l, q)[0]) >= 1e8
        off = _solve(plan, p, False)
        assert it[0] <= off[5][0]
        early += it[0] < off[5][0]
    assert early >= 9  # all 10 it stops infeasible, 4-11 iterations earlier (zero pivots too)


def test_feasible_programs_are_solved_bit_for_bit_as_without_the_test(problems):
    """Every program not stopped INFEASIBLE: x, z, status, iterations and certificates with
    the ray test on identical to the last bit to those with it off (a failed try changes
    nothing)."""
    n = 0
    for p in problems:
        plan = single_plan(Cost.F2, p.cones, p.e, False, ())
        on, off = _solve(plan, p, True), _solve(plan, p, False)
        if on[4][0] == INFEASIBLE:
            continue
        assert (on[4], on[5]) == (off[4], off[5])
        for a, b in zip(on[:4], off[:4], strict=True):
            assert np.array_equal(a, b, equal_nan=True)
        n += 1
    assert n >= 10


def test_a_failed_try_changes_no_bit_of_a_solve(problems):
    """The feasible programs above make no try at all (their dual objective never grows), so
    the tries themselves are checked here: with every try made but refused
    (``_ipm.farkas_ray_dry``) each program, the infeasible ones with their 1-6 tries included,
    is solved to the last bit as with the test off; and with the tries accepted the
    infeasible ones stop earlier (so the dry run did make tries)."""
    n_inf = sooner = 0
    for p in problems:
        plan = single_plan(Cost.F2, p.cones, p.e, False, ())
        dry, off = _solve(plan, p, True, dry=True), _solve(plan, p, False)
        assert (dry[4], dry[5]) == (off[4], off[5])
        for a, b in zip(dry, off, strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
        on = _solve(plan, p, True)
        if on[4][0] == INFEASIBLE:
            n_inf += 1
            sooner += on[5][0] < off[5][0]
    assert n_inf >= 9 and sooner >= 9


def test_fast_path_statuses_and_optima_are_clarabels(problems):
    """``method="fast"`` (the ray test on) against the Clarabel path on every grasp: the same
    status, optima within 1e-6 relative."""
    cache = SolverCache()
    by_ray = 0
    for p in problems:
        fast, ref = solve_gfo(p, "f2", cache, method="fast"), solve_gfo(p, "f2", cache)
        assert fast.status is ref.status
        assert (fast.value is None) == (ref.value is None)
        if ref.value is not None:
            assert abs(fast.value - ref.value) <= 1e-6 * max(1.0, abs(ref.value))
        if "Farkas" in str(fast.solver_status):
            was = single._ipm.farkas_ray(False)  # pyright: ignore[reportOptionalMemberAccess]
            try:
                slow = solve_gfo(p, "f2", cache, method="fast")
            finally:
                single._ipm.farkas_ray(was)  # pyright: ignore[reportOptionalMemberAccess]
            assert slow.status is fast.status
            by_ray += fast.iterations < slow.iterations  # decided by the early ray itself
    # 10 of the 13 not force-closure end on a Farkas ray; 7 of them sooner than without the
    # test (the early ray's; the three at c = 30 the method's own stop, the same iterations)
    assert by_ray >= 7


def test_dropping_the_blocks_out_of_the_cone_stops_no_later_and_mostly_sooner(problems):
    """A try projects, drops the blocks its projection left outside the cone (by
    farkas_radius's own tests on the same vector) and projects again, at most
    ``farkas_ray_rounds`` times (3 by default): against one projection per try (0), every
    program ends with the same status and no later; where both stop at the same iteration the
    first projection was accepted in both, so the ray is the same to the last bit; most
    infeasible programs stop sooner (tries earlier in the same schedule succeed). Every ray is
    re-checked in numpy above."""
    sooner = 0
    ext = single._ipm
    for p in problems:
        plan = single_plan(Cost.F2, p.cones, p.e, False, ())
        ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
        many = _solve(plan, p, True)
        stats = ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
        one = _solve(plan, p, True, rounds=0)
        assert stats[7] >= stats[0]  # projections: at least one per try
        assert many[4] == one[4] or (one[4][0] != INFEASIBLE and many[4][0] == INFEASIBLE)
        assert many[5][0] <= one[5][0]
        if many[5][0] == one[5][0]:
            for a, b in zip(many[:4], one[:4], strict=True):
                assert np.array_equal(a, b, equal_nan=True)
        sooner += many[5][0] < one[5][0]
    # measured: 8 of the 10 stopped infeasible sooner, by 1-9 iterations (c = 25: 5 against
    # 14); the other two at the same iteration (c = 3, c = 20)
    assert sooner >= 7


def test_the_tries_are_counted_by_outcome_and_exactly_across_threads(problems):
    """``farkas_ray_stats``: a program stopped by the early ray counts one proved try (its
    last) and at least one projection per try, one stopped by the method's own ray or
    feasible counts no proved try; the counts of the same solves run on two threads at once
    (the call releases the GIL) are exactly twice those run one after the other."""
    from concurrent.futures import ThreadPoolExecutor

    ext = single._ipm
    plans = [(single_plan(Cost.F2, p.cones, p.e, False, ()), p) for p in problems]
    ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
    early = 0
    for plan, p in plans:
        on, off = _solve(plan, p, True), _solve(plan, p, False)
        st = ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
        # the method's own test comes before the try in an iteration: an INFEASIBLE stop is
        # the early ray's where it is sooner than without the test or the latter is not one
        by_ray = on[4][0] == INFEASIBLE and (on[5][0] < off[5][0] or off[4][0] != INFEASIBLE)
        assert st[1] == int(by_ray)
        assert st[7] >= st[0] and (st[8] > 0) == (st[7] > 0)
        early += by_ray
    assert early >= 9
    assert ext.farkas_ray_stats(False) == (0,) * 9  # pyright: ignore[reportOptionalMemberAccess]
    for plan, p in plans:
        _solve(plan, p, True)
    once = ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda it: single._solve_single(*it), plans + plans))
    twice = ext.farkas_ray_stats(True)  # pyright: ignore[reportOptionalMemberAccess]
    assert twice == tuple(2 * v for v in once) and once[0] >= 9


def test_the_switch_returns_the_previous_setting():
    ipm = single._ipm
    was = ipm.farkas_ray(False)  # pyright: ignore[reportOptionalMemberAccess]
    try:
        assert ipm.farkas_ray(True) is False  # pyright: ignore[reportOptionalMemberAccess]
        assert ipm.farkas_ray(True) is True  # pyright: ignore[reportOptionalMemberAccess]
    finally:
        ipm.farkas_ray(was)  # pyright: ignore[reportOptionalMemberAccess]
    was = ipm.farkas_ray_rounds(0)  # pyright: ignore[reportOptionalMemberAccess]
    try:
        assert ipm.farkas_ray_rounds(2) == 0  # pyright: ignore[reportOptionalMemberAccess]
        assert ipm.farkas_ray_rounds(2) == 2  # pyright: ignore[reportOptionalMemberAccess]
        with pytest.raises(ValueError, match=r"farkas_ray_rounds: expected 0 \.\. 64"):
            ipm.farkas_ray_rounds(-1)  # pyright: ignore[reportOptionalMemberAccess]
    finally:
        ipm.farkas_ray_rounds(was)  # pyright: ignore[reportOptionalMemberAccess]
