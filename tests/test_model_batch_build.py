"""The stacked model builders (synergrasp.model.batch) against the per-grasp reference path.

Two algorithms agreeing: the reference is ``Grasp.G`` / ``Grasp.J`` / ``Grasp.K`` (per-contact
loops, DH products) and ``internal_forces(...).E_s`` (full SVDs of ``F S``, ``F = (I - G_K^R G)
K J``); the stacked code uses the tree walk per depth level, ``K J S - G_K^R (G K J S)`` and thin
SVDs. Tolerances: G, J to 1e-13 absolute (m, entries <= ~1), K to 1e-12 relative to max|K|, the
same e_s and E_s's projector to 1e-9 (an orthonormal basis of a well separated subspace: the
smallest kept singular value is >= 1e-6 relative on these grasps); contact points to 1e-14 m.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest

from synergrasp.errors import InputError, ModelError
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model import ContactSpec, Grasp
from synergrasp.model.batch import (
    LinkContacts,
    build_contact_sets,
    build_grasps,
    build_offsets,
    build_postures,
    grasp_model,
)
from synergrasp.model.contacts import Contact
from synergrasp.model.grasp_matrix import grasp_matrix
from synergrasp.model.hand_jacobian import hand_jacobian
from synergrasp.model.kinematics import DHConvention
from synergrasp.model.random import random_grasp, random_hand
from synergrasp.model.stiffness import contact_stiffness
from synergrasp.model.subspaces import internal_forces

TYPES = ("hard_finger", "soft_finger", "frictionless")


def _assert_model(G, J, K, E_s, ref_G, ref_J, ref_K, ref_E):
    np.testing.assert_allclose(G, ref_G, rtol=0, atol=1e-13)
    np.testing.assert_allclose(J, ref_J, rtol=0, atol=1e-13)
    np.testing.assert_allclose(K, ref_K, rtol=0, atol=1e-12 * np.abs(ref_K).max())
    assert E_s.shape == ref_E.shape
    np.testing.assert_allclose(E_s.T @ E_s, np.eye(E_s.shape[1]), atol=1e-12)
    np.testing.assert_allclose(E_s @ E_s.T, ref_E @ ref_E.T, rtol=0, atol=1e-9)


def _assert_grasp(m, g: Grasp, S=None):
    ref = g.internal_forces(S=S) if S is not None else g.internal_forces()
    _assert_model(m.G, m.J, m.K, m.E_s, g.G, g.J, g.K_with(ref.S), ref.E_s)


@pytest.mark.parametrize("name", ["cherry", "ashtray", "power_six_contacts", "precision_sphere"])
def test_single_build_equals_the_grasp_path_on_the_shipped_grasps(name):
    g = load_grasp(builtin_grasp_path(name))
    m = grasp_model(g)
    _assert_grasp(m, g)
    np.testing.assert_allclose(m.p_PC, [c.p_PC for c in g.resolved_contacts], rtol=0, atol=1e-14)
    S3 = g.synergy_matrix(first=3)
    _assert_grasp(grasp_model(g, S=S3), g, S=S3)


@pytest.mark.parametrize("seed", range(12))
def test_single_build_equals_the_grasp_path_on_random_grasps(seed):
    """Mixed contact types, coupled hands, both DH conventions, fewer synergies."""
    rng = np.random.default_rng(seed)
    conv = DHConvention.MODIFIED if seed % 3 == 2 else DHConvention.STANDARD
    hand = random_hand(
        rng, n_fingers=int(rng.integers(2, 5)), coupled=seed % 2 == 1, convention=conv
    )
    k = int(rng.integers(2, 9))
    types = [TYPES[int(i)] for i in rng.integers(0, 3, k)]
    g = random_grasp(rng, hand, k, types=types, n_synergies=int(rng.integers(1, hand.n + 1)))
    if seed % 4 == 3:
        g = dataclasses.replace(g, k_z=float(rng.uniform(0.05, 2.0)))  # compliant synergies
    _assert_grasp(grasp_model(g), g)


def test_single_build_of_a_model_file_hand():
    pytest.importorskip("mujoco")
    g = load_grasp("examples/grasps/allegro_power.toml")
    _assert_grasp(grasp_model(g), g)


def _fraction_grasp() -> Grasp:
    g = load_grasp(builtin_grasp_path("cherry"))
    a, b = g.hand.limb_segment(g.posture, "ring", 4)
    specs = (
        ContactSpec("thumb", 4, fraction=0.7),
        ContactSpec("index", 4, fraction=0.9, normal=[0.2, -1.0, 0.1]),
        ContactSpec("middle", 3),
        ContactSpec("ring", 4, "soft_finger", p_PC=0.5 * (a + b), normal=[0, -1.0, 0]),
    )
    return dataclasses.replace(g, contacts=specs)


@pytest.mark.parametrize("name", ["cherry", "fraction"])
def test_offsets_batch_equals_replacing_the_centre(name):
    g = _fraction_grasp() if name == "fraction" else load_grasp(builtin_grasp_path(name))
    rng = np.random.default_rng(3)
    P = g.p_PE + rng.uniform(-0.01, 0.01, (15, 3))
    m = build_offsets(g, P)
    assert len(m) == 15 and m.G.shape == (15, 6, g.c) and m.J.shape == (15, g.c, g.n)
    for b, p in enumerate(P):
        gb = dataclasses.replace(g, p_PE=p)
        ref = gb.internal_forces()
        _assert_model(m.G[b], m.J[b], m.K[b], m.basis(b), gb.G, gb.J, gb.K, ref.E_s)
        assert int(m.e_s[b]) == ref.e_s
        np.testing.assert_array_equal(m.E_s[b, :, m.e_s[b] :], 0.0)
        np.testing.assert_allclose(
            m.p_PC[b], [c.p_PC for c in gb.resolved_contacts], rtol=0, atol=1e-14
        )
        np.testing.assert_allclose(
            m.R_PC[b], [c.R_PC for c in gb.resolved_contacts], rtol=0, atol=1e-12
        )


def test_postures_batch_equals_the_reference_functions_per_posture():
    """Contacts fixed to links (the planner's input) at 12 postures, shared and per-posture
    centres; each instance against grasp_matrix / hand_jacobian / contact_stiffness /
    internal_forces on the contacts placed in P."""
    g = load_grasp(builtin_grasp_path("cherry"))
    lc = LinkContacts.from_grasp(g)
    rng = np.random.default_rng(8)
    X = g.posture + rng.uniform(-0.3, 0.3, (12, g.n))
    P = g.p_PE + rng.uniform(-0.01, 0.01, (12, 3))
    S = g.synergy_matrix(first=4)
    m = build_postures(g.hand, X, lc, P, S=S, k_stru=g.k_stru, k_ss=g.k_ss)
    m1 = build_postures(g.hand, X, lc, g.p_PE, S=S, k_stru=g.k_stru, k_ss=g.k_ss)
    for b, x in enumerate(X):
        poses = g.hand.link_poses(x)
        contacts = [
            Contact("", nm, poses[nm][:3, :3] @ p + poses[nm][:3, 3], poses[nm][:3, :3] @ R, t)
            for nm, p, R, t in zip(lc.links, lc.p_LC, lc.R_LC, lc.types, strict=True)
        ]
        J = hand_jacobian(g.hand, x, contacts)
        K = contact_stiffness(J, np.eye(g.c) / g.k_stru, np.eye(g.n) / g.k_ss)
        for mm, p in ((m, P[b]), (m1, g.p_PE)):
            G = grasp_matrix(contacts, p)
            ref = internal_forces(G, J, K, S)
            _assert_model(mm.G[b], mm.J[b], mm.K[b], mm.basis(b), G, J, K, ref.E_s)
    # at the grasp's own posture the link contacts are the grasp's contacts
    m0 = build_postures(g.hand, g.posture[None], lc, g.p_PE, S=g.S_full)
    _assert_grasp(dataclasses.replace(grasp_model(g), E_s=m0.basis(0)), g)


def test_contact_sets_batch_equals_per_instance_grasps():
    g = load_grasp(builtin_grasp_path("cherry"))
    rng = np.random.default_rng(4)
    base = grasp_model(g)
    p = base.p_PC + rng.uniform(-0.003, 0.003, (9, 3, 3))
    R = np.array([[c.R_PC for c in g.resolved_contacts]] * 9)
    m = build_contact_sets(g, p, R)
    for b in range(9):
        specs = tuple(
            ContactSpec(c.finger, c.link, c.type, p[b, i], R[b, i])
            for i, c in enumerate(g.resolved_contacts)
        )
        gb = dataclasses.replace(g, contacts=specs)
        _assert_model(
            m.G[b], m.J[b], m.K[b], m.basis(b), gb.G, gb.J, gb.K, gb.internal_forces().E_s
        )


def test_batched_builders_reject_bad_input_and_undefined_normals():
    g = load_grasp(builtin_grasp_path("cherry"))
    with pytest.raises(InputError, match=r"object centres p_PE: expected shape \(any, 3\)"):
        build_offsets(g, np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"postures: expected shape \(any, 15\), got \(2, 3\)"):
        build_postures(g.hand, np.zeros((2, 3)), LinkContacts.from_grasp(g), g.p_PE)
    with pytest.raises(InputError, match=r"object centre p_PE: expected shape \(3,\) or \(2, 3\)"):
        build_postures(g.hand, np.zeros((2, 15)), LinkContacts.from_grasp(g), np.zeros((3, 3)))
    with pytest.raises(InputError, match="R_LC: expected rotation matrices"):
        LinkContacts(("index/4",), [[0, 0, 0]], [2 * np.eye(3)], ("hard_finger",))
    R = np.array([[c.R_PC for c in g.resolved_contacts]])
    R[0, 1, :, 0] *= -1.0  # a reflection, not a rotation
    with pytest.raises(InputError, match=r"contact frames R_PC: expected rotation matrices .*det"):
        build_contact_sets(g, np.zeros((1, 3, 3)), R)
    # an empty batch is an empty model, not an error
    empty = build_offsets(g, np.zeros((0, 3)))
    assert empty.G.shape == (0, 6, 9) and empty.K.shape == (0, 9, 9) and empty.e_s.shape == (0,)
    # a centre on the thumb's distal limb: the nearest-point normal is undefined
    a, b = g.hand.limb_segment(g.posture, "thumb", 4)
    P = np.array([g.p_PE, 0.5 * (a + b)])
    with pytest.raises(ModelError, match=r"contact on 'thumb' link 4 \(instance 1\)"):
        build_offsets(g, P)


def test_the_build_without_threadpoolctl_gives_the_same_model(monkeypatch):
    """The one-thread BLAS limit (model/_threads.py) changes no result: with the limit off (as
    without the ``fast`` extra) the cherry's offsets batch equals the one built with it."""
    from synergrasp.model import _threads

    g = load_grasp(builtin_grasp_path("cherry"))
    P = g.p_PE + np.random.default_rng(2).uniform(-0.01, 0.01, (6, 3))
    with_limit = build_offsets(g, P)
    monkeypatch.setitem(_threads._state, "controller", None)
    assert isinstance(_threads.blas_single_thread(), type(contextlib.nullcontext()))
    without = build_offsets(g, P)
    for name in ("G", "J", "K"):
        np.testing.assert_allclose(getattr(without, name), getattr(with_limit, name), atol=1e-12)
    np.testing.assert_array_equal(without.e_s, with_limit.e_s)


def test_concurrent_builds_restore_the_blas_threads():
    """Builds in 8 threads at once give the serial result, and afterwards BLAS has the thread
    count it had before (the last build out restores it; inside a build it is 1)."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from concurrent.futures import ThreadPoolExecutor

    from synergrasp.model import _threads

    g = load_grasp(builtin_grasp_path("cherry"))
    build_offsets(g, g.p_PE[None])  # the first build finds the BLAS libraries loaded by then
    libs = _threads._state["controller"].select(user_api="blas").lib_controllers
    held = {lib.filepath for lib in libs}
    assert held  # numpy's BLAS, which the kernels use, among them

    def blas_threads():
        info = threadpoolctl.threadpool_info()
        return [i["num_threads"] for i in info if i["filepath"] in held]

    P = g.p_PE + np.random.default_rng(0).uniform(-0.01, 0.01, (50, 3))
    before = blas_threads()
    serial = build_offsets(g, P)
    with ThreadPoolExecutor(8) as ex:
        outs = list(ex.map(lambda _: build_offsets(g, P), range(48)))
    assert blas_threads() == before and _threads._state["depth"] == 0
    for m in outs:
        np.testing.assert_array_equal(m.G, serial.G)
        np.testing.assert_array_equal(m.e_s, serial.e_s)
    with _threads.blas_single_thread():
        assert set(blas_threads()) == {1}


def test_grasps_batch_equals_each_grasp_model():
    """B grasps of one hand, own postures, contacts (nearest rule and given) and centres."""
    rng = np.random.default_rng(31)
    hand = random_hand(rng, n_fingers=3, coupled=True)
    types = ["hard_finger", "soft_finger", "hard_finger", "frictionless"]
    grasps = [random_grasp(rng, hand, 4, types=types) for _ in range(6)]
    g0 = grasps[0]
    grasps = [
        dataclasses.replace(g, k_stru=g0.k_stru, k_ss=g0.k_ss, synergies=g0.S_full) for g in grasps
    ]
    S = g0.synergy_matrix(first=3)
    m = build_grasps(grasps, S)
    assert len({tuple(np.round(g.posture, 6)) for g in grasps}) == len(grasps)  # not one grasp
    for b, g in enumerate(grasps):
        ref = grasp_model(g, S)
        _assert_model(m.G[b], m.J[b], m.K[b], m.basis(b), ref.G, ref.J, ref.K, ref.E_s)
        np.testing.assert_allclose(
            m.W[b] @ m.W[b].T, m.K[b], rtol=0, atol=1e-10 * np.abs(ref.K).max()
        )
    nearest = load_grasp(builtin_grasp_path("precision_sphere"))  # contacts by the nearest rule
    moved = dataclasses.replace(nearest, p_PE=nearest.p_PE + [0.002, 0.0, -0.001])
    two = build_grasps([nearest, moved])
    for b, g in enumerate((nearest, moved)):
        _assert_grasp(grasp_model(g), g)
        ref = grasp_model(g)
        _assert_model(two.G[b], two.J[b], two.K[b], two.basis(b), ref.G, ref.J, ref.K, ref.E_s)


def test_grasps_batch_rejects_mixed_templates():
    rng = np.random.default_rng(32)
    hand = random_hand(rng, n_fingers=2)
    a = random_grasp(rng, hand, 3)
    b = dataclasses.replace(random_grasp(rng, hand, 3), k_stru=a.k_stru, k_ss=a.k_ss)
    with pytest.raises(InputError, match=r"^grasps: expected a non-empty sequence of Grasp$"):
        build_grasps([])
    other_types = random_grasp(rng, hand, 3, types=["soft_finger"] * 3)
    with pytest.raises(
        InputError,
        match=r"^grasps\[1\]: expected the hand and contact types of grasps\[0\] \(hard_finger, "
        r"hard_finger, hard_finger\), got soft_finger, soft_finger, soft_finger$",
    ):
        build_grasps([a, other_types])
    with pytest.raises(InputError, match=r"^grasps\[1\]: expected the stiffness of grasps\[0\]"):
        build_grasps([a, dataclasses.replace(b, k_stru=2 * a.k_stru)])
    assert len(build_grasps([a, b])) == 2
