"""Bad input gets the documented error and a message that says what to fix."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synergrasp import (
    Contact,
    ContactType,
    Grasp,
    InputError,
    ModelError,
    contact_nearest_to_centre,
)
from synergrasp.model.contacts import contact_frame
from synergrasp.model.grasp import ContactSpec
from synergrasp.model.kinematics import limb_segment


def test_contact_frame_is_right_handed_and_deterministic():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = rng.normal(size=3)
        R = contact_frame(n)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], n / np.linalg.norm(n), atol=1e-15)
        np.testing.assert_array_equal(contact_frame(n), R)
    # t1 is the palm axis least aligned with n, projected: n = z gives t1 = x
    np.testing.assert_allclose(contact_frame([0, 0, 2.0]), np.eye(3), atol=1e-15)


@pytest.mark.parametrize(
    ("make", "exc", "message"),
    [
        (
            lambda: Contact("f", 1, [0, 0, np.nan], np.eye(3)),
            InputError,
            r"contact on 'f' link 1 point: expected finite numbers, got nan at index \(2,\)",
        ),
        (
            lambda: Contact("f", 1, [0, 0], np.eye(3)),
            InputError,
            r"contact on 'f' link 1 point: expected shape \(3\), got \(2,\)",
        ),
        (
            lambda: Contact("f", 1, [0, 0, 0], 1.01 * np.eye(3)),
            InputError,
            r"contact on 'f' link 1 frame: expected an orthonormal 3x3 rotation",
        ),
        (
            lambda: Contact("f", 1, [0, 0, 0], np.diag([1.0, 1.0, -1.0])),
            InputError,
            r"contact on 'f' link 1 frame: expected det\(R\) = \+1 \(right-handed frame\), got -1",
        ),
        (
            lambda: Contact("f", 1, [0, 0, 0], np.eye(3), "sticky"),
            InputError,
            r"contact type: expected one of 'hard_finger' \(alias 'pcwf'\)",
        ),
        (
            lambda: contact_frame([0.0, 0.0, 0.0]),
            InputError,
            r"normal: expected a non-zero 3-vector, got \[0.0, 0.0, 0.0\]",
        ),
    ],
)
def test_contact_errors(make, exc, message):
    with pytest.raises(exc, match=message):
        make()


def test_grasp_errors(precision_grasp):
    g = precision_grasp
    cases = [
        ({"mu": 0.0}, r"mu: expected a number > 0, got 0.0"),
        ({"mu": -1.0}, r"mu: expected a number > 0, got -1.0"),
        ({"mu_t": np.nan}, r"mu_t: expected finite numbers, got nan"),
        ({"k_stru": 0.0}, r"k_stru: expected a number > 0, got 0.0"),
        ({"k_ss": -0.1}, r"k_ss: expected a number > 0, got -0.1"),
        ({"f_min": -1.0}, r"f_min: expected a number >= 0, got -1.0"),
        ({"f_min": 2.0, "f_max": 1.0}, r"f_min, f_max: expected f_min <= f_max, got 2.0 > 1.0"),
        ({"posture": np.zeros(14)}, r"posture: expected shape \(15\), got \(14,\)"),
        (
            {"p_PE": [0.0, np.inf, 0.0]},
            r"object centre: expected finite numbers, got inf at index \(1,\)",
        ),
        ({"w_E": np.zeros(3)}, r"w_E: expected shape \(6\), got \(3,\)"),
        (
            {"synergies": np.eye(14)},
            r"synergies: expected a matrix with 15 rows \(one per hand coordinate",
        ),
        ({"contacts": ()}, r"contacts: expected at least one contact, got none"),
        (
            {"C_q": -np.eye(15)},
            r"C_q: expected a positive definite matrix, got smallest eigenvalue -1",
        ),
    ]
    for kwargs, message in cases:
        with pytest.raises(InputError, match=message):
            dataclasses.replace(g, **kwargs)


def test_unknown_finger_and_link(precision_grasp):
    g = precision_grasp
    bad = dataclasses.replace(g, contacts=(ContactSpec("pinky", 1), *g.contacts[1:]))
    with pytest.raises(
        InputError,
        match=r"finger: expected one of 'thumb', 'index', 'middle', 'ring', 'little', got 'pinky'",
    ):
        bad.resolved_contacts  # noqa: B018
    bad = dataclasses.replace(g, contacts=(ContactSpec("thumb", 5), *g.contacts[1:]))
    with pytest.raises(InputError, match=r"finger 'thumb' link: expected an integer 1..4, got 5"):
        bad.resolved_contacts  # noqa: B018


def test_centre_on_the_limb_is_a_model_error(precision_grasp):
    g = precision_grasp
    T = g.hand.finger_frames(g.posture)["index"]
    a, b = limb_segment(g.hand.finger("index"), T, 3)
    mid = 0.5 * (a + b)
    with pytest.raises(
        ModelError,
        match=r"contact on 'index' link 3: the object centre .* lies on the limb, so the contact normal is undefined; move the centre off the limb",
    ):
        contact_nearest_to_centre(g.hand, g.posture, "index", 3, mid)
    # just off the limb is fine, and the normal points to the centre
    off = mid + 1e-4 * np.cross(b - a, [0, 0, 1.0]) / np.linalg.norm(np.cross(b - a, [0, 0, 1.0]))
    c = contact_nearest_to_centre(g.hand, g.posture, "index", 3, off, ContactType.SOFT_FINGER)
    np.testing.assert_allclose(c.p_PC, mid, atol=1e-12)
    assert c.size == 4


def test_grasp_requires_a_hand():
    with pytest.raises(InputError, match="hand: expected a Hand, got str"):
        Grasp("paradigmatic", np.zeros(15), np.zeros(3), ())


@pytest.mark.parametrize("rtol", [-1.0, 0.0, 1.0, float("nan"), "1e-9"])
def test_rank_tolerance_out_of_range(rtol):
    from synergrasp.linalg import RankTol

    with pytest.raises(InputError) as exc:
        RankTol(rtol)
    assert str(exc.value) == (
        f"rtol: expected a relative rank tolerance 0 < rtol < 1, got {rtol!r}; the default is 1e-09"
    )


def test_cli_rank_tolerance_out_of_range(capsys):
    """A negative --rtol used to print ranks with e > h; now it is a one-line error."""
    from synergrasp.cli.app import main
    from synergrasp.io.grasp_file import builtin_grasp_path

    assert main(["analyze", str(builtin_grasp_path("precision_sphere")), "--rtol", "-1"]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert out.err == (
        "synergrasp: error: rtol: expected a relative rank tolerance 0 < rtol < 1, got -1.0; "
        "the default is 1e-09\n"
    )


def test_stiffness_not_symmetric_positive_definite():
    """K enters G_K^R through its Cholesky factor (lower triangle only) and F in full: a
    non-symmetric K used to give subspaces of neither; an indefinite one a numpy traceback."""
    from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
    from synergrasp.model.subspaces import internal_forces

    g = load_grasp(builtin_grasp_path("precision_sphere"))
    lopsided = g.K + np.triu(np.ones_like(g.K), 1)
    with pytest.raises(InputError) as exc:
        internal_forces(g.G, g.J, lopsided)
    assert str(exc.value) == "K: expected a symmetric matrix, got max|M - M^T| = 1"
    for K in (-g.K, np.zeros_like(g.K)):
        with pytest.raises(InputError) as exc:
            internal_forces(g.G, g.J, K)
        assert str(exc.value) == (
            "K: expected a positive definite contact stiffness (N/m), got a matrix that is not; "
            "build it with synergrasp.model.stiffness.contact_stiffness (6)"
        )


@pytest.mark.parametrize("rank_G", [7, -1, 6.0, 5.5, True, "6"])
def test_rank_of_G_out_of_range(rank_G):
    """rank_G = 7 used to be taken as full rank (a force-closure verdict), 5.5 truncated."""
    from synergrasp.forces.barrier import barrier_quality_arrays
    from synergrasp.forces.batch import batched_force_closure, batched_gfo
    from synergrasp.forces.closure import force_closure_arrays
    from synergrasp.forces.optimize import optimize_forces_arrays
    from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

    g = load_grasp(builtin_grasp_path("precision_sphere"))
    E, types = g.internal_forces().E_s, g.contact_types
    calls = [
        lambda: force_closure_arrays(E, types, 1.0, 0.01, rank_G),
        lambda: optimize_forces_arrays(E, types, 1.0, 0.01, rank_G),
        lambda: barrier_quality_arrays(E, types, 1.0, 0.01, rank_G, 0.1, 30.0),
        lambda: batched_force_closure([E], types, 1.0, 0.01, rank_G),
        lambda: batched_gfo([E], types, 1.0, 0.01, rank_G),
    ]
    for call in calls:
        with pytest.raises(InputError) as exc:
            call()
        assert str(exc.value) == (
            "rank_G: expected the rank of the grasp matrix, a whole number 0..6, got "
            f"{rank_G!r}; pass InternalForces.rank_G"
        )
