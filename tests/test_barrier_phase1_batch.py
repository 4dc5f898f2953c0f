"""The phase-1 programs of many barrier functions built at once (forces.barrier_phase1.
phase1_programs) are each function's own program (phase1_program) bit for bit, for hard,
soft and frictionless contacts."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.barrier_function import barrier_function
from synergrasp.forces.barrier_phase1 import phase1_program, phase1_programs
from synergrasp.model.contacts import ContactType

H, S, F = ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS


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
        q1, A1, b1, blocks1 = phase1_program(B)
        assert blocks == blocks1
        np.testing.assert_array_equal(q, q1)
        np.testing.assert_array_equal(A[i], A1)
        np.testing.assert_array_equal(b[i], b1)
        assert np.any(A1[:, :e] != 0)  # the data entered, not only the constant columns
