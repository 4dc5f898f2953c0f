"""The SynGrasp equivalents of docs/coming-from-syngrasp.md not exercised elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from synergrasp.checks import check_array
from synergrasp.errors import InputError
from synergrasp.io.grasp_file import load_grasp
from synergrasp.model.grasp_matrix import contact_wrench_basis, grasp_matrix
from synergrasp.model.stiffness import contact_stiffness, joint_compliance, structural_compliance
from synergrasp.model.subspaces import weighted_pseudoinverse
from synergrasp.model.synergies import SynergyBasis, santello_synergies

from .conftest import EXAMPLES


def test_stiffness_equivalents_build_the_grasps_K():
    g = load_grasp(EXAMPLES / "precision_sphere.toml")
    C_s, C_q = structural_compliance(g.c, g.k_stru), joint_compliance(g.n, g.k_ss)
    np.testing.assert_array_equal(C_s, np.eye(g.c) / g.k_stru)
    np.testing.assert_array_equal(C_q, np.eye(g.n) / g.k_ss)
    np.testing.assert_allclose(contact_stiffness(g.J, C_s, C_q), g.K, rtol=1e-13)


def test_weighted_pseudoinverse_and_wrench_basis():
    g = load_grasp(EXAMPLES / "power_six_contacts.toml")
    G_KR = weighted_pseudoinverse(g.G, g.K)
    np.testing.assert_allclose(g.G @ G_KR, np.eye(6), atol=1e-10)
    np.testing.assert_allclose(G_KR, g.internal_forces().G_KR, atol=1e-12)
    blocks = [contact_wrench_basis(c, g.p_PE) for c in g.resolved_contacts]
    np.testing.assert_array_equal(np.hstack(blocks), grasp_matrix(g.resolved_contacts, g.p_PE))


def test_synergy_basis_and_checks():
    syn = santello_synergies()
    b = SynergyBasis(syn.S, syn.q_mean, syn.coordinate_names)
    sigma = np.array([0.3, -0.1])
    np.testing.assert_allclose(b.posture(sigma), syn.q_mean + syn.S[:, :2] @ sigma, atol=1e-15)
    with pytest.raises(InputError) as exc:
        check_array([[1.0, 2.0]], "S", (2, 2))
    assert str(exc.value) == "S: expected shape (2, 2), got (1, 2); pass an array of that shape"
