"""ContactCones' residuals and force norms against the formulas of MODEL.md (32)-(33), for one
force and for a stack of forces (the batch path uses the stacked form)."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.forces.cones import contact_cones

TYPES = ["hard_finger", "soft_finger", "frictionless", "hard_finger", "soft_finger"]


def _by_formula(types, mu, mu_t, f):
    """Per contact (residual, force norm) written out from the cone definitions."""
    res, nrm, o = [], [], 0
    for t in types:
        if t == "frictionless":
            (fn,) = f[o : o + 1]
            res.append(-fn)
            nrm.append(abs(fn))
            o += 1
            continue
        t1, t2, fn = f[o : o + 3]
        if t == "hard_finger":
            res.append(np.hypot(t1, t2) / mu - fn)
            o += 3
        else:
            m_n = f[o + 3]
            res.append(np.sqrt((t1**2 + t2**2) / mu**2 + m_n**2 / mu_t**2) - fn)
            o += 4
        nrm.append(np.sqrt(t1**2 + t2**2 + fn**2))
    return np.array(res), np.array(nrm)


@pytest.mark.parametrize("seed", range(5))
def test_residuals_and_force_norms_one_force_and_a_stack(seed):
    rng = np.random.default_rng(seed)
    types = list(rng.choice(TYPES, size=int(rng.integers(1, 6))))
    mu, mu_t = float(rng.uniform(0.2, 1.5)), float(rng.uniform(0.002, 0.05))
    cones = contact_cones(types, mu, mu_t)
    F = rng.normal(size=(7, cones.c))
    for f in F:
        res, nrm = _by_formula(types, mu, mu_t, f)
        np.testing.assert_allclose(cones.cone_residuals(f), res, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(cones.force_norms(f), nrm, rtol=1e-13, atol=0)
    one_r = np.array([cones.cone_residuals(f) for f in F])
    one_n = np.array([cones.force_norms(f) for f in F])
    # the stacked forms are the one-force forms row by row, bit for bit
    assert cones.cone_residuals(F).shape == cones.force_norms(F).shape == (7, cones.k)
    assert np.array_equal(cones.cone_residuals(F), one_r)
    assert np.array_equal(cones.force_norms(F), one_n)
    assert np.array_equal(cones.force_norms(F.reshape(7, 1, cones.c))[:, 0], one_n)
