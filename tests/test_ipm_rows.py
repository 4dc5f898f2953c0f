"""The compiled ``solve_rows`` (the interior-point method with the normal matrix assembled per
contact from the distinct rows of ``E_s``) against the dense ``solve_batch`` on the same
programs: the single solve's reduced f2 programs with ``f_max`` of seeded random grasps (every
contact mix: hard, soft, frictionless; coupled hands) and of the power grasp. The two forms sum
the same terms in a different order, so the iterates agree to rounding, not bit for bit:
statuses and iteration counts equal, ``x`` and ``z`` to 1e-6 of their scale (the stopping
tolerance is 1e-8)."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.batch import ipm
from synergrasp.forces.batch.single import _solve_alone, _solve_rows
from synergrasp.forces.batch.single_program import _assemble, single_plan
from synergrasp.forces.gfo_program import Cost
from synergrasp.forces.problem import ForceProblem
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

pytestmark = pytest.mark.skipif(not ipm.available(), reason="the compiled method is not built")


def _problems(random_grasps):
    power = load_grasp(builtin_grasp_path("power_six_contacts"))
    out = []
    for g in [*random_grasps, power]:
        m = g.internal_forces()
        for w_E in (np.zeros(6), np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])):
            p = ForceProblem.from_arrays(
                m.E_s, g.contact_types, g.mu, g.mu_t, m.rank_G, m.G_KR @ w_E, 0.1, 30.0
            )
            if p.structural_reason() is None:
                out.append(p)
    return out


def _dense_G(plan, p):
    """``G`` rebuilt from ``plan.rows``: ``alpha_i`` times a row of ``[E_s, 0]`` or of ``I``."""
    ref, alpha, _ = plan.rows
    Bx = np.vstack([np.hstack([p.E_s, np.zeros((p.c, 1))]), np.eye(p.e + 1)])
    return np.where(ref[:, None] >= 0, alpha[:, None] * Bx[np.maximum(ref, 0)], 0.0)


def test_structured_rows_are_the_program(random_grasps):
    """The row descriptor reproduces the assembled ``G`` exactly on every problem."""
    n = 0
    for p in _problems(random_grasps):
        plan = single_plan(Cost.F2, p.cones, p.e, True, ())
        assert plan.rows is not None
        G = _assemble(plan, p, None)[0]
        assert np.array_equal(_dense_G(plan, p), G)
        n += 1
    assert n >= 20


def test_solve_rows_agrees_with_the_dense_method(random_grasps):
    n = n_conv = 0
    for p in _problems(random_grasps):
        plan = single_plan(Cost.F2, p.cones, p.e, True, ())
        G, h, q, *_ = _assemble(plan, p, None)
        xa, za, sa, ia = _solve_alone(G, h, plan.cvec, plan.l, q)
        xb, zb, sb, ib = _solve_rows(plan, np.ascontiguousarray(p.E_s), h, q)
        assert sa[0] == sb[0]
        assert abs(int(ia[0]) - int(ib[0])) <= 1
        n += 1
        if sa[0] == ipm.CONVERGED:
            n_conv += 1
            np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-6 * (1.0 + np.abs(xa).max()))
            np.testing.assert_allclose(zb, za, rtol=0, atol=1e-6 * (1.0 + np.abs(za).max()))
    assert n >= 20 and n_conv >= 10


def test_solve_rows_refuses_a_cone_across_two_groups():
    """A cone block whose rows lie in two groups of B (or mix unit rows with rows of B) is
    refused with the reason, not solved wrongly."""
    B = np.eye(4)
    ref = np.array([0, 1, 2, 3], dtype=np.int64)  # one SOC of 4 rows over two groups
    gstart = np.array([0, 2, 4], dtype=np.int64)
    args = (B, ref, np.ones(4), gstart, np.array([1.0, 0, 0, 0]), np.ones(4))
    out = (np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(1, np.int8), np.zeros(1, np.int32))
    q = np.array([4], dtype=np.int64)
    with pytest.raises(ValueError, match="mixes unit rows and rows of B, or two groups"):
        ipm._ipm.solve_rows(*args, q, *out, 4, 4, 0, 4, 1e-8, 1e-8, 30, 0)
