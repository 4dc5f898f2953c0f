"""The batched closing (objects/closing_batched.py) against the stepping it reproduces."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("coal")

from synergrasp import paradigmatic_hand
from synergrasp.errors import InputError
from synergrasp.model.synergies import santello_synergies
from synergrasp.objects import CapsuleLinks, box, capsule, close_hand, cylinder, sphere

CENTRE = [-0.01, 0.075, -0.06]
ACROSS = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # axis along P's x
OBJECTS = {
    "sphere": sphere(0.035, CENTRE),
    "box": box([0.04, 0.05, 0.06], CENTRE),
    "cylinder": cylinder(0.02, 0.1, CENTRE, ACROSS),
    "capsule": capsule(0.018, 0.06, CENTRE, ACROSS),
}


def _same(a, b):
    """The same decisions: postures to round-off (the batched link poses may be another
    product of the same transforms), touched links, stops, sign and contacts."""
    np.testing.assert_allclose(b.posture, a.posture, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.opened, a.opened, rtol=0, atol=1e-12)
    assert (b.touched, b.stopped_by, b.sign) == (a.touched, a.stopped_by, a.sign)
    ca, cb = a.contacts.contacts, b.contacts.contacts
    assert [(c.finger, c.link) for c in ca] == [(c.finger, c.link) for c in cb]
    for u, w in zip(ca, cb, strict=True):
        np.testing.assert_allclose(w.p_PC, u.p_PC, rtol=0, atol=1e-9)
        np.testing.assert_allclose(w.normal, u.normal, rtol=0, atol=1e-9)
    for u, w in zip(a.contacts.links, b.contacts.links, strict=True):
        assert u.name == w.name and w.distance == pytest.approx(u.distance, abs=1e-12)


@pytest.mark.parametrize("kind", list(OBJECTS))
def test_batched_closing_makes_the_steppings_decisions(kind):
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(["sphere", "box", "cylinder", "capsule"].index(kind))
    n = 2 if kind == "cylinder" else 4
    touched = 0
    for _ in range(n):
        x0 = syn.q_mean + syn.S[:, :2] @ rng.uniform(-1, 1, 2)
        obj = OBJECTS[kind]
        X = obj.X_PO.copy()
        X[:3, 3] += rng.uniform(-0.02, 0.02, 3)
        obj = replace(obj, geom=replace(obj.geom, X_FG=X))
        args = (hand, shapes, obj, x0, syn.S[:, 0])
        try:
            a = close_hand(*args, step=np.deg2rad(2.0), method="steps")
        except InputError as exc:
            with pytest.raises(InputError, match="penetrates the object"):
                close_hand(*args, step=np.deg2rad(2.0))
            assert "penetrates" in str(exc)
            continue
        b = close_hand(*args, step=np.deg2rad(2.0))
        _same(a, b)
        touched += len(a.touched)
    assert touched >= 3


def test_batched_closing_opens_a_penetrating_pre_shape_and_stops_at_limits():
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    big = sphere(0.045, CENTRE)  # does not fit in the mean posture: opened first
    a = close_hand(hand, shapes, big, syn.q_mean, syn.S[:, 0], method="steps")
    b = close_hand(hand, shapes, big, syn.q_mean, syn.S[:, 0])
    assert np.max(np.abs(a.opened - syn.q_mean)) > 0.05
    _same(a, b)
    far = sphere(0.02, [0.0, 0.3, -0.3])
    a = close_hand(hand, shapes, far, syn.q_mean, syn.S[:, 0], max_travel=0.3, method="steps")
    b = close_hand(hand, shapes, far, syn.q_mean, syn.S[:, 0], max_travel=0.3)
    assert set(b.stopped_by) <= {"limit", ""} and "limit" in b.stopped_by
    _same(a, b)
    with pytest.raises(InputError, match="closing method: expected 'batched' or 'steps'"):
        close_hand(hand, shapes, far, syn.q_mean, syn.S[:, 0], method="bisect")


def test_a_population_closes_as_each_candidate_does_alone():
    """close_many (a generation side by side, the object at a pose per candidate) against the
    stepping one candidate at a time (a candidate that cannot be opened would get its error)."""

    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(5)
    objs, X0 = _candidates("box", 6, rng, 0.02)
    assert _population_as_stepping(hand, shapes, objs, X0, syn.S[:, 0]) >= 3


def _candidates(kind, n, rng, spread):
    """``n`` seeded candidates: the object ``kind`` moved by up to ``spread`` (m) per axis and
    pre-shapes on the first two synergies."""
    syn = santello_synergies()
    objs, X0 = [], []
    for _ in range(n):
        X = OBJECTS[kind].X_PO.copy()
        X[:3, 3] += rng.uniform(-spread, spread, 3)
        objs.append(replace(OBJECTS[kind], geom=replace(OBJECTS[kind].geom, X_FG=X)))
        X0.append(syn.q_mean + syn.S[:, :2] @ rng.uniform(-1, 1, 2))
    return objs, X0


def _population_as_stepping(hand, shapes, objs, X0, d, sign=None) -> int:
    """close_many of the candidates against the stepping of each (a candidate that cannot be
    opened gets the stepping's error); the number closed."""
    from synergrasp.objects.closing_batched import close_many

    step = np.deg2rad(2.0)
    res = close_many(hand, shapes, objs, np.array(X0), d, 5e-4, step=step, sign=sign)
    for obj, x0, b in zip(objs, X0, res, strict=True):
        try:
            a = close_hand(hand, shapes, obj, x0, d, step=step, sign=sign, method="steps")
        except InputError as exc:
            assert isinstance(b, InputError) and str(b) == str(exc)
            continue
        _same(a, b)
    return sum(not isinstance(b, InputError) for b in res)


def test_batched_capsules_and_the_bound_on_their_motion():
    """CapsuleLinks.segments equals the capsules of CapsuleLinks(x) posture by posture, and
    no end point of a capsule moves farther than LinkField.motion's bound between postures."""
    from synergrasp.objects.field import LinkField

    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(6)
    X = syn.q_mean + rng.normal(0.0, 0.5, (20, hand.n))
    A, B = shapes.segments(X)
    for x, a, b in zip(X, A, B, strict=True):
        caps = shapes(x)
        assert [c.name for c in caps] == [n for n, _, _ in shapes.labels()]
        for c, p, q in zip(caps, a, b, strict=True):
            half = c.geom.X_FG[:3, 2] * c.geom.size[1]
            np.testing.assert_allclose(p, c.geom.X_FG[:3, 3] - half, atol=1e-15)
            np.testing.assert_allclose(q, c.geom.X_FG[:3, 3] + half, atol=1e-15)
    field = LinkField(hand, shapes, [OBJECTS["sphere"]], X[0], 5e-4)
    bound = field.motion(X[0], X[1:])  # (19, S)
    moved = np.maximum(np.linalg.norm(A[1:] - A[0], axis=-1), np.linalg.norm(B[1:] - B[0], axis=-1))
    assert np.all(moved <= bound) and np.median(moved / bound) > 0.05  # valid, not vacuous


def test_object_poses_per_capsule_give_the_single_pose_answers():
    from synergrasp.objects.distance import segment_distances

    rng = np.random.default_rng(7)
    A = rng.uniform(-0.06, 0.06, (5, 4, 3))
    B = A + rng.normal(size=(5, 4, 3)) * 0.02
    for obj in OBJECTS.values():
        poses = []
        for _ in range(5):
            X = obj.X_PO.copy()
            X[:3, 3] += rng.uniform(-0.02, 0.02, 3)
            poses.append(X)
        res = segment_distances(A, B, 0.009, obj.geom, X_PO=np.array(poses)[:, None])
        for k, X in enumerate(poses):
            one = segment_distances(A[k], B[k], 0.009, replace(obj.geom, X_FG=X))
            np.testing.assert_allclose(res.d[k], one.d, rtol=0, atol=1e-15)
            np.testing.assert_allclose(res.p_obj[k], one.p_obj, rtol=0, atol=1e-15)


def test_the_closings_gaps_are_the_distances_bit_for_bit():
    """segment_gaps (the closing's distances without witnesses) gives segment_distances(...).d
    exactly, for every closed-form object, with one pose per capsule and a cutoff, on capsules
    inside, touching and outside the object."""
    from synergrasp.objects.distance import segment_distances, segment_gaps

    rng = np.random.default_rng(8)
    for obj in OBJECTS.values():
        c = obj.X_PO[:3, 3]
        A = c + rng.uniform(-0.07, 0.07, (40, 6, 3))
        B = A + rng.normal(size=(40, 6, 3)) * 0.02
        X = np.array([obj.X_PO] * 40)
        X[:, :3, 3] += rng.uniform(-0.01, 0.01, (40, 3))
        for cut in (None, 5e-4):
            d = segment_distances(A, B, 0.009, obj.geom, cutoff=cut, X_PO=X[:, None]).d
            gaps = segment_gaps(A, B, 0.009, obj.geom, cutoff=cut, X_PO=X[:, None])
            assert np.array_equal(gaps, d)
            assert (d < 0).any() and (d > 0.01).any()  # inside and outside both met


def test_population_input_errors():
    from synergrasp.objects.closing_batched import close_many

    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes, obj = CapsuleLinks(hand), OBJECTS["sphere"]
    with pytest.raises(InputError, match=r"pre-shape: expected shape \(15\), got \(14,\)"):
        close_hand(hand, shapes, obj, syn.q_mean[:14], syn.S[:, 0])
    with pytest.raises(InputError, match="objects: expected one per pre-shape"):
        close_many(hand, shapes, [obj], np.tile(syn.q_mean, (2, 1)), syn.S[:, 0], 5e-4)
    res = close_many(hand, shapes, [obj, obj], np.tile(syn.q_mean, (2, 1)), np.zeros(15), 5e-4)
    assert all(
        isinstance(r, InputError) and "closing direction: expected a nonzero" in str(r) for r in res
    )


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_a_large_population_closes_as_the_stepping(kind):
    """close_many of 20 candidates (more than lockstep.FEW bisecting at once: the shallower
    tree; fewer steps ahead per scanning candidate) against the stepping of each."""

    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(21)
    objs, X0 = _candidates(kind, 20, rng, 0.015)
    assert _population_as_stepping(hand, shapes, objs, X0, syn.S[:, 0]) >= 10


@pytest.mark.parametrize("sign", [1, -1])
def test_a_population_with_a_forced_sign_closes_as_the_stepping(sign):
    hand, syn = paradigmatic_hand(), santello_synergies()
    rng = np.random.default_rng(31)
    objs, X0 = _candidates("sphere", 4, rng, 0.01)
    assert _population_as_stepping(hand, CapsuleLinks(hand), objs, X0, syn.S[:, 0], sign) >= 1


def test_a_shadow_generation_closes_as_the_stepping():
    """The planner's Shadow template (model-file links: meshes and coal, no motion bound): a
    generation's closings side by side against the stepping of each candidate."""
    pytest.importorskip("mujoco")
    pytest.importorskip("cma")
    from pathlib import Path

    from synergrasp.plan.evaluate import close_generation
    from synergrasp.plan.planner import make_problem

    template = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_shadow.toml"
    try:
        problem = make_problem(template, "cylinder:r=0.02,l=0.08,axis=1x0x0,mass=0.1", 4, "f2")[0]
    except Exception as exc:  # the wheel with the model file is not installed
        if "gymnasium" in str(exc):
            pytest.skip(str(exc))
        raise
    U = np.random.default_rng(41).uniform(-1, 1, (3, problem.space.dim))
    objs, res = close_generation(problem, U)
    hand, d = problem.template.hand, problem.closing_direction()
    closed = 0
    for u, obj, b in zip(U, objs, res, strict=True):
        dec = problem.space.decode(u)
        args = (hand, problem.shapes, obj, problem.pre_shape(dec.sigma), d, problem.tolerance)
        try:
            a = close_hand(*args, problem.contact_type, step=problem.step, method="steps")
        except InputError as exc:
            assert isinstance(b, InputError) and str(b) == str(exc)
            continue
        _same(a, b)
        closed += 1
    assert closed >= 1


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_the_reach_bounds_each_capsule_by_its_own_rows(convention):
    """CapsuleLinks.reach: along straight paths of small steps (as the closing takes them), no
    end point of a capsule moves farther than sum_j |dq_j| R[s, j], for both DH conventions and
    coupled hands; the bound counts only the rows up to the capsule's end frame, so a
    proximal limb's bound is below the whole finger's length (the previous rule), and it is
    nearly attained (a straight finger turned about its first joint)."""
    from synergrasp.model.kinematics import DHConvention
    from synergrasp.model.random import random_hand

    conv = DHConvention.STANDARD if convention == "standard" else DHConvention.MODIFIED
    rng = np.random.default_rng(11)
    for coupled in (False, True):
        hand = random_hand(rng, n_fingers=3, coupled=coupled, convention=conv)
        shapes = CapsuleLinks(hand)
        R = shapes.reach()
        ratios = []
        for _ in range(20):
            x = rng.uniform(-1.0, 1.0, hand.n)
            v = rng.normal(size=hand.n) * 0.02
            X = x + np.arange(1, 6)[:, None] * v  # (5, n) a path of small steps
            A, B = shapes.segments(np.vstack([x, X]))
            dq = np.abs((X - x) @ hand.coupling.T)  # (5, n_joints)
            bound = dq @ R.T  # (5, S)
            moved = np.maximum(
                np.linalg.norm(A[1:] - A[0], axis=-1), np.linalg.norm(B[1:] - B[0], axis=-1)
            )
            assert np.all(moved <= bound * (1 + 1e-9) + 1e-15)
            ratios.append(np.max(moved / np.maximum(bound, 1e-300)))
        assert max(ratios) > 0.3  # not vacuous
        for k, (_, finger, link) in enumerate(shapes.labels()):
            f = hand.finger(finger)
            whole = np.hypot(f.dh[:, 1], f.dh[:, 3]).sum() + np.linalg.norm(f.tip)
            s = hand.joint_slice(finger).start
            assert R[k, s] <= whole + 1e-15
            assert not R[k, s + link :].any()  # joints after the limb do not move it


def test_a_contact_band_in_mm_warns_and_a_negative_one_is_refused():
    """``tolerance`` is a band in m: 0.5 (meant as 0.5 mm) warns how to fix it, on the single
    and the batched closing; a band <= 0 is an InputError (one per candidate when batched)."""
    from synergrasp.errors import UnitsWarning
    from synergrasp.objects.closing_batched import close_many

    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes, obj = CapsuleLinks(hand), OBJECTS["sphere"]
    fix = r"tolerance: a contact band of 0\.5 m is wider than 0\.01 m: it looks like mm; give "
    fix += r"metres \(divide by 1000: 0\.0005 m\)"
    # (with a 0.5 m band every link touches at once, and the closing cannot open: the error
    # the user then meets comes after the warning that says why)
    with pytest.warns(UnitsWarning, match=fix), pytest.raises(InputError, match="penetrates"):
        close_hand(hand, shapes, obj, syn.q_mean, syn.S[:, 0], tolerance=0.5)
    X0 = np.tile(syn.q_mean, (2, 1))
    with pytest.warns(UnitsWarning, match=fix):
        close_many(hand, shapes, [obj, obj], X0, syn.S[:, 0], 0.5)
    with pytest.raises(InputError, match=r"^tolerance: expected a number > 0, got -0\.001$"):
        close_hand(hand, shapes, obj, syn.q_mean, syn.S[:, 0], tolerance=-1e-3)
    res = close_many(hand, shapes, [obj, obj], X0, syn.S[:, 0], 0.0)
    assert all(str(r) == "tolerance: expected a number > 0, got 0.0" for r in res), res
