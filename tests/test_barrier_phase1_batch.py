"""The phase-1 programs of many barrier functions built at once (forces.barrier_phase1.
phase1_programs) and of one (phase1_program) are each function's program built row by row
bit for bit, for hard, soft and frictionless contacts."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.barrier_function import barrier_function
from synergrasp.forces.barrier_phase1 import phase1_program, phase1_programs
from synergrasp.model.contacts import ContactType

H, S, F = ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS


def _one_at_a_time(B):
    """The phase-1 program of one function, row by row (the former phase1_program; an
    independent builder of the same rows: per friction contact the SOC ((f_n - s)/alpha,
    scale f_i), f_n - f_min - s >= 0, per contact the SOC (f_max - s, f_i))."""
    from synergrasp.forces.barrier_phase1 import _phase1_blocks

    E, f0, e = B.E_s, B.f0, B.e
    blocks = _phase1_blocks(B)
    m = sum(size for _, size in blocks)
    A = np.zeros((m, e + 1))
    b = np.zeros(m)
    r = 0
    T = B._fric
    for j, al in enumerate(T.alpha):
        rows = T.rows[T.owner == j]
        scale = T.scale[T.owner == j]
        n = T.lin[j]
        A[r, :e] = -E[n] / al
        A[r, e] = 1.0 / al
        b[r] = f0[n] / al
        A[r + 1 : r + 1 + rows.size, :e] = -(scale[:, None] * E[rows])
        b[r + 1 : r + 1 + rows.size] = scale * f0[rows]
        r += 1 + rows.size
    nrm = B.cones.normal
    A[r : r + nrm.size, :e] = -E[nrm]
    A[r : r + nrm.size, e] = 1.0
    b[r : r + nrm.size] = f0[nrm] - B.f_min
    r += nrm.size
    T = B._max
    for j in range(B.cones.k):
        rows = T.rows[T.owner == j]
        A[r, e] = 1.0
        b[r] = B.f_max
        A[r + 1 : r + 1 + rows.size, :e] = -E[rows]
        b[r + 1 : r + 1 + rows.size] = f0[rows]
        r += 1 + rows.size
    q = np.zeros(e + 1)
    q[e] = -1.0
    return q, A, b, blocks


@pytest.mark.parametrize("types", [(H, H, H, H), (S, H, S), (H, F, S, F), (F, F, F, F, F, F, F)])
def test_programs_built_together_are_each_ones_own(types):
    rng = np.random.default_rng(len(types))
    c = sum(t.size for t in types)
    e = c - 3
    Bs = [
        barrier_function(
            rng.normal(size=(c, e)), types, 0.6, 0.05, 0.5, 25.0, f0=rng.normal(size=c) * 3
        )
        for _ in range(6)
    ]
    q, A, b, blocks = phase1_programs(Bs)
    assert A.shape == (6, sum(size for _, size in blocks), e + 1) and b.shape == A.shape[:2]
    for i, B in enumerate(Bs):
        q1, A1, b1, blocks1 = _one_at_a_time(B)
        assert blocks == blocks1
        np.testing.assert_array_equal(q, q1)
        np.testing.assert_array_equal(A[i], A1)
        np.testing.assert_array_equal(b[i], b1)
        assert np.any(A1[:, :e] != 0)  # the data entered, not only the constant columns
        _, A2, b2, _ = phase1_program(B)  # the one-function entry point: the same program
        np.testing.assert_array_equal(A2, A1)
        np.testing.assert_array_equal(b2, b1)
