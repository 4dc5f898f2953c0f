"""The compiled closing (objects/_closing.c, objects/closing_compiled.py) against the numpy
lockstep it replaces on LinkField's fast path and the stepping both reproduce."""

from __future__ import annotations

import signal
import warnings

import numpy as np
import pytest

pytest.importorskip("coal")

from synergrasp import paradigmatic_hand
from synergrasp.errors import InputError, SynergraspWarning
from synergrasp.forces.batch import ipm
from synergrasp.model.hand import Hand
from synergrasp.model.kinematics import DHConvention, Finger, forward_kinematics
from synergrasp.model.random import random_hand
from synergrasp.model.synergies import santello_synergies
from synergrasp.objects import (
    CapsuleLinks,
    close_hand,
    close_many,
    closing_batched,
    sphere,
)
from synergrasp.objects import closing_compiled as cc

from .test_closing_batched import CENTRE, OBJECTS, _candidates  # primitives near the palm

compiled = pytest.mark.skipif(cc._closing is None, reason="the compiled closing is not built")


def test_built_beside_ipm():
    """Wherever the compiled interior-point method is built, the compiled closing is too (both
    optional extensions of the same setup.py: a C error in _closing.c would otherwise only
    skip these tests)."""
    assert ipm._ipm is None or cc._closing is not None


def _both(monkeypatch, hand, shapes, objs, X0, d, **kw):
    """close_many compiled, then with the module switch off (the numpy lockstep)."""
    a = close_many(hand, shapes, objs, X0, d, 5e-4, **kw)
    with monkeypatch.context() as m:
        m.setattr(cc, "ENABLED", False)
        m.setattr(closing_batched, "CompiledRun", None)  # the lockstep path must not reach it
        b = close_many(hand, shapes, objs, X0, d, 5e-4, **kw)
    return a, b


def _identical(a, b) -> bool:
    """The same decisions and postures bit for bit (and so the same contacts), or the same
    error; True if both closed."""
    if isinstance(a, InputError) or isinstance(b, InputError):
        assert isinstance(a, InputError) and isinstance(b, InputError) and str(a) == str(b)
        return False
    assert (a.touched, a.stopped_by, a.sign) == (b.touched, b.stopped_by, b.sign)
    assert np.array_equal(a.posture, b.posture) and np.array_equal(a.opened, b.opened)
    assert np.array_equal(a.travel, b.travel)
    ca, cb = a.contacts.contacts, b.contacts.contacts
    assert [(c.finger, c.link, c.p_PC.tolist()) for c in ca] == [
        (c.finger, c.link, c.p_PC.tolist()) for c in cb
    ]
    return True


@compiled
@pytest.mark.parametrize("kind", list(OBJECTS))
def test_compiled_makes_the_locksteps_decisions_on_hundreds_of_candidates(kind, monkeypatch):
    """300 seeded candidates per primitive (pre-shapes over the first two synergies, the
    object moved by up to 2 cm): every status, touched link, stop, sign and contact the
    lockstep's, the postures equal bit for bit; most close, some are opened first, some fail
    to open (the same error), some stop at a limit."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(["sphere", "box", "cylinder", "capsule"].index(kind) + 100)
    objs, X0 = _candidates(kind, 300, rng, 0.02)
    a, b = _both(monkeypatch, hand, shapes, objs, X0, syn.S[:, 0])
    closed = sum(_identical(x, y) for x, y in zip(a, b, strict=True))
    assert closed >= 200
    ok = [x for x in a if not isinstance(x, InputError)]
    opened = [
        np.any(x.opened != x0) for x, x0 in zip(a, X0, strict=True) if not isinstance(x, InputError)
    ]
    assert sum(opened) >= 10  # pre-shapes that penetrated, opened first
    assert sum(len(x.touched) for x in ok) >= 2 * len(ok)
    assert any("limit" in x.stopped_by for x in ok)
    # the motion bound skips steps: fewer postures evaluated than the lockstep computes
    assert np.mean([x.evaluations for x in ok]) < 0.8 * np.mean(
        [y.evaluations for y in b if not isinstance(y, InputError)]
    )


@compiled
@pytest.mark.parametrize("kind", list(OBJECTS))
def test_compiled_makes_the_steppings_decisions(kind):
    """Against the stepping (close_hand, method="steps"), candidate by candidate, with a
    larger step: the same decisions, postures to rounding (the stepping's link poses are the
    same DH product, its distances the numpy closed forms)."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    objs, X0 = _candidates(kind, 10, np.random.default_rng(7), 0.015)
    step = np.deg2rad(2.0)
    res = close_many(hand, shapes, objs, X0, syn.S[:, 0], 5e-4, step=step)
    closed = 0
    for obj, x0, b in zip(objs, X0, res, strict=True):
        try:
            a = close_hand(hand, shapes, obj, x0, syn.S[:, 0], 5e-4, step=step, method="steps")
        except InputError as exc:
            assert isinstance(b, InputError) and str(b) == str(exc)
            continue
        assert (a.touched, a.stopped_by, a.sign) == (b.touched, b.stopped_by, b.sign)
        np.testing.assert_allclose(b.posture, a.posture, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.opened, a.opened, rtol=0, atol=1e-12)
        closed += 1
    assert closed >= 5


@compiled
@pytest.mark.parametrize("sign", [None, 1, -1])
@pytest.mark.parametrize("convention", [DHConvention.STANDARD, DHConvention.MODIFIED])
def test_other_dh_hands_close_as_the_lockstep(convention, sign, monkeypatch):
    """Random coupled hands of both DH conventions (MODIFIED with a tip offset on the last
    limb: the capsule ends the compiled plan reads), forced signs: the lockstep's decisions."""
    rng = np.random.default_rng(3)
    hand = random_hand(rng, n_fingers=3, coupled=True, convention=convention)
    shapes = CapsuleLinks(hand, 0.004)
    closed = 0
    for _ in range(4):
        x0 = rng.uniform(-0.5, 0.5, (40, hand.n))
        A, B = shapes.segments(x0[:1])
        mid = ((A + B) / 2)[0].mean(0)
        objs = [sphere(0.02, mid + rng.uniform(-0.02, 0.02, 3)) for _ in range(40)]
        a, b = _both(monkeypatch, hand, shapes, objs, x0, rng.normal(size=hand.n), sign=sign)
        closed += sum(_identical(x, y) for x, y in zip(a, b, strict=True))
    assert closed >= 40


@pytest.mark.parametrize("convention", [DHConvention.STANDARD, DHConvention.MODIFIED])
def test_the_compiled_plans_capsules_are_the_segments(convention):
    """The plan's capsule frames (numbered finger by finger) and tips, placed by each
    finger's forward kinematics, give CapsuleLinks.segments' end points (the plan is read
    from the same segment plan): an independent product of the same transforms."""
    rng = np.random.default_rng(5)
    hand = random_hand(rng, n_fingers=3, coupled=True, convention=convention)
    shapes = CapsuleLinks(hand, 0.004)
    plan = cc.hand_plan(shapes)
    x = rng.uniform(-1, 1, hand.n)
    q = hand.coupling @ x + hand.offset
    frames = []
    for f in hand.fingers:
        frames.extend(forward_kinematics(f, q[hand.joint_slice(f.name)]))  # T_P0 .. T_Pm
    A, B = shapes.segments(x[None])
    for s, (i, e) in enumerate(plan["caps"]):
        np.testing.assert_allclose(frames[i][:3, 3], A[0, s], rtol=0, atol=1e-12)
        end = frames[e][:3, :3] @ plan["tip"][s] + frames[e][:3, 3]
        np.testing.assert_allclose(end, B[0, s], rtol=0, atol=1e-12)
    assert len(plan["caps"]) == len(shapes.labels()) >= 6


def _handed(monkeypatch) -> list[int]:
    """The number of pre-shapes each hand-over to the lockstep takes (filled as it happens)."""
    seen = []
    real = cc.Lockstep

    class Spy(real):
        def __init__(self, *args):
            seen.append(len(args[2]))  # the pre-shapes handed over
            super().__init__(*args)

    monkeypatch.setattr(cc, "Lockstep", Spy)
    return seen


@compiled
@pytest.mark.parametrize("sign", [None, 1, -1])
def test_a_long_closing_is_handed_to_the_lockstep(sign, monkeypatch):
    """MAX_STEPS: a candidate whose segments take more steps is closed by the lockstep, each
    measured against its own object (the same result as the lockstep's for every candidate):
    a short candidate first (on a far sphere, from a pre-shape at the limits it closes
    towards: no step), so the handed-over candidates' indices are not their places in the
    hand-over (with a forced sign they were measured against the wrong objects)."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    d = syn.S[:, 0]
    objs, X0 = _candidates("sphere", 12, np.random.default_rng(9), 0.02)
    X0 = np.asarray(X0)
    far = sphere(0.035, [1.0, 1.0, 1.0])
    for sg in (1, -1) if sign is None else (sign,):  # unforced: the one picked there
        x_lim = np.where(sg * d > 0, X0.max(0) + 2, np.where(sg * d < 0, X0.min(0) - 2, X0[0]))
        limits = np.stack([np.where(sg * d < 0, x_lim, -50), np.where(sg * d > 0, x_lim, 50)], 1)
        if close_many(hand, shapes, [far], x_lim[None], d, 5e-4, sign=sign)[0].sign == sg:
            break
    objs = [far, *objs]  # the limits 2 rad from the others: beyond max_travel
    X0 = np.vstack([x_lim, X0])
    monkeypatch.setattr(cc, "MAX_STEPS", 5)
    seen = _handed(monkeypatch)
    a, b = _both(monkeypatch, hand, shapes, objs, X0, d, sign=sign, limits=limits)
    assert seen and 0 < seen[0] < len(X0)  # some, not all, take more than 5 steps
    assert sum(_identical(x, y) for x, y in zip(a, b, strict=True)) >= 2  # each compared


def test_a_hand_without_capsules_is_closed_by_the_lockstep(monkeypatch):
    """A DH hand whose limbs all have zero length has no capsule: nothing for the C code
    (which takes at least one), so applies() declines and the lockstep closes it as the
    stepping does (no touch, every coordinate at its bound); close_batch raised before."""
    hand = Hand(fingers=(Finger("a", np.zeros((2, 4))),))
    shapes = CapsuleLinks(hand)
    assert shapes.labels() == ()
    obj, x0, d = sphere(0.02, [0.0, 0.0, 0.1]), np.zeros(2), np.array([1.0, 0.5])
    a, b = _both(monkeypatch, hand, shapes, [obj], x0[None], d)
    assert _identical(a[0], b[0])
    c = close_hand(hand, shapes, obj, x0, d, 5e-4, method="steps")
    assert (a[0].touched, a[0].stopped_by, a[0].sign) == ((), ("limit", "limit"), c.sign)
    np.testing.assert_allclose(a[0].posture, c.posture, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a[0].posture, [np.pi / 2, np.pi / 2], rtol=0, atol=1e-12)


def test_without_the_extension_the_lockstep_closes_and_warns_once(monkeypatch):
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    objs, X0 = _candidates("box", 4, np.random.default_rng(4), 0.02)
    monkeypatch.setattr(cc, "_closing", None)
    monkeypatch.setattr(cc, "_warned", False)
    with pytest.warns(SynergraspWarning, match=r"the compiled closing .* is not built"):
        a = close_many(hand, shapes, objs, X0, syn.S[:, 0], 5e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second warning
        b = close_many(hand, shapes, objs, X0, syn.S[:, 0], 5e-4)
    monkeypatch.setattr(cc, "ENABLED", False)
    c = close_many(hand, shapes, objs, X0, syn.S[:, 0], 5e-4)
    assert sum(_identical(x, y) for x, y in zip(a, c, strict=True)) >= 2
    assert sum(_identical(x, y) for x, y in zip(b, c, strict=True)) >= 2


@compiled
def test_bad_input_gives_the_same_errors():
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    big = sphere(0.06, CENTRE)  # swallows the hand: opening by 0.2 rad does not free it
    res = close_many(hand, shapes, [big], syn.q_mean[None], syn.S[:, 0], 5e-4, max_travel=0.2)
    msg = (
        "closing: the pre-shape penetrates the object and opening by 0.2 rad does not free it; "
        "move the object away from the hand"
    )
    assert isinstance(res[0], InputError) and str(res[0]) == msg
    with pytest.raises(InputError, match="^" + msg.replace(".", r"\.") + "$"):
        close_hand(hand, shapes, big, syn.q_mean, syn.S[:, 0], max_travel=0.2, method="steps")
    with pytest.raises(
        InputError, match=r"^pre-shapes: expected shape \(any, 15\), got \(1, 14\); pass an array"
    ):
        close_many(hand, shapes, [big], syn.q_mean[None, :14], syn.S[:, 0], 5e-4)


def _readonly(a):
    a = a.copy()
    a.flags.writeable = False
    return a


def _arguments(monkeypatch, kind="box", B=2, seed=2):
    """The arguments of one compiled call (B seeded candidates, a box's two by default)."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    objs, X0 = _candidates(kind, B, np.random.default_rng(seed), 0.02)
    seen = {}
    real = cc._closing

    class Spy:
        @staticmethod
        def close_batch(*args):
            seen["args"] = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
            return real.close_batch(*args)  # pyright: ignore[reportOptionalMemberAccess]

    monkeypatch.setattr(cc, "_closing", Spy)
    close_many(hand, CapsuleLinks(hand), objs, X0, syn.S[:, 0], 5e-4)
    return real, seen["args"]


@compiled
def test_the_binding_checks_every_shape_and_index(monkeypatch):
    """Every buffer's size and type, every size, and the finger and capsule indices the C
    code follows are checked before use: a ValueError, nothing read out of bounds."""
    real, args = _arguments(monkeypatch)
    real.close_batch(*args)  # the captured call itself runs

    def fails(i, value, match):
        bad = list(args)
        bad[i] = value
        with pytest.raises(ValueError, match=match):
            real.close_batch(*bad)

    fails(0, args[0][:-1], "dh expected 80 items")
    fails(13, args[13].astype(np.float32), "X0 expected")
    fails(17, np.empty_like(args[17])[:, ::2], "contiguous")
    fails(19, args[19].astype(np.int32), "stopped expected")
    fails(7, args[7].astype(float), "drv expected")
    fingers = args[1].copy()
    fingers[2, 0] = 18  # joints 18..21 of 20
    fails(1, fingers, "finger 2: joints 18")
    fingers = args[1].copy()
    fingers[0, 2] = 2
    fails(1, fingers, "convention 2 out of range")
    fingers = args[1].copy()
    fingers[0, 1] = np.iinfo(np.int64).max  # no sum of joints taken past a failed check
    fails(1, fingers, f"^close_batch: finger 0: joints 0..\\+{fingers[0, 1]} or convention 0 ")
    caps = args[5].copy()
    caps[3, 1] = 25
    fails(5, caps, "capsule 3: frames .* not of one finger")
    caps[3, 1] = -1
    fails(5, caps, "capsule 3")
    caps = args[5].copy()
    caps[0, 0] = 5  # a frame of the next finger (the thumb's first limb has no capsule)
    fails(5, caps, "capsule 0: frames 5, 2 not of one finger")
    caps = args[5].copy()
    caps[1, 1] = caps[1, 0] + 9  # a in finger 0's frames, e in the next finger's
    fails(5, caps, f"^close_batch: capsule 1: frames {caps[1, 0]}, {caps[1, 1]} not of one finger$")
    fingers = args[1].copy()
    fingers[4, 0], fingers[4, 1] = 15, 5  # each in range, 21 joints together
    fails(1, fingers, "^close_batch: the fingers have more than J joints$")
    ranges = {24: "[0, 16777216]", 25: "[1, 4096]", 26: "[1, 4096]", 28: "[1, 4096]"}
    ranges |= {27: "[1, 20]", 29: "[0, 3]", 33: "[-1, 1]", 34: "[0, 1]"}
    ranges |= {35: f"[1, {np.iinfo(np.int64).max}]"}
    names = dict(
        zip(
            range(24, 36), "B n J F S kind radius tol step sign skip max_steps".split(), strict=True
        )
    )
    for i, v in ((24, -1), (25, 0), (26, 4097), (27, 21), (28, 0), (29, 5), (33, 2), (34, 2)):
        fails(i, v, rf"^close_batch: {names[i]} expected an int in \{ranges[i]}, got {v}$")
    fails(35, 0, rf"^close_batch: max_steps expected an int in \{ranges[35]}, got 0$")
    for i, v in ((30, 0.0), (31, float("nan")), (32, -1e-3), (32, 0), (31, float("inf"))):
        fails(i, v, rf"^close_batch: {names[i]} expected a finite number > 0, got {v}$")
    fails(
        17, _readonly(args[17]), "^close_batch: x expected a writable buffer, got a read-only one$"
    )
    for i, v in ((25, 15.0), (34, "1"), (24, None)):
        bad = list(args)
        bad[i] = v
        msg = f"^close_batch: {names[i]} expected an int, got {type(v).__name__}$"
        with pytest.raises(TypeError, match=msg):
            real.close_batch(*bad)
    bad = list(args)
    bad[31] = "5e-4"
    with pytest.raises(TypeError, match=r"^close_batch: tol expected a float, got str$"):
        real.close_batch(*bad)
    with pytest.raises(TypeError, match="expected 36 arguments"):
        real.close_batch(*args[:-1])
    with pytest.raises(ValueError, match="poses expected 48 items"):
        bad = list(args)
        bad[24] = 3  # B larger than the buffers
        real.close_batch(*bad)


@compiled
def test_outputs_aliasing_the_index_inputs_change_no_read(monkeypatch):
    """One int64 buffer of 15 items as both ``fingers`` (5, 3) and the output ``counts``
    (B = 15): the C code reads the fingers and capsule frames from copies checked once, so
    the evaluation counts written over them move no read (every result the non-aliased
    call's; before, the overwritten joint ranges read past the frames' buffer)."""
    real, args = _arguments(monkeypatch, "sphere", 15, 9)
    assert args[24] == 15 and args[1].shape == (5, 3)
    ref = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    real.close_batch(*ref)  # pyright: ignore[reportOptionalMemberAccess]
    alias = args[1].reshape(15).copy()
    bad = list(args)
    bad[1], bad[22] = alias.reshape(5, 3), alias
    real.close_batch(*bad)  # pyright: ignore[reportOptionalMemberAccess]
    for i in (17, 18, 19, 20, 21, 22, 23):
        assert np.array_equal(bad[i], ref[i]), i
    assert not np.array_equal(alias, args[1].reshape(15))  # the counts were written over


@compiled
@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="no interval timer")
def test_a_long_batch_stops_at_a_signal(monkeypatch):
    """A signal handler's exception (Ctrl-C's KeyboardInterrupt) ends a long call between
    candidates: the call raises it and the last candidates are never closed (their status
    still the value put there before; without the check every candidate was closed first)."""
    real, args = _arguments(monkeypatch)
    B = 20_000  # tens of microseconds each: far longer than the timer
    big = list(args)
    for i in (11, 12, 13, 15, 16, 17, 18, 19, 20, 21, 22, 23):  # the per-candidate arrays
        big[i] = np.ascontiguousarray(np.resize(args[i], (B, *args[i].shape[1:])))
    big[23][:] = -7
    big[24] = B

    class Interrupted(Exception):
        pass

    def handler(signum, frame):
        raise Interrupted

    old = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.02)
        with pytest.raises(Interrupted):
            real.close_batch(*big)  # pyright: ignore[reportOptionalMemberAccess]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert big[23][-1] == -7 and np.all(np.isin(big[23][:32], (0, 1, 2)))


@compiled
def test_a_long_opening_is_handed_to_the_lockstep(monkeypatch):
    """The opening's steps count towards MAX_STEPS too (the C loop is bounded whatever the
    bounds and the step): a pre-shape that opening does not free within them is handed over,
    and the lockstep gives the stepping's error."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    big = sphere(0.06, CENTRE)  # swallows the hand: opening by 0.2 rad does not free it
    seen = _handed(monkeypatch)
    monkeypatch.setattr(cc, "MAX_STEPS", 3)
    res = close_many(hand, shapes, [big], syn.q_mean[None], syn.S[:, 0], 5e-4, max_travel=0.2)
    assert seen == [1] and isinstance(res[0], InputError)
    assert str(res[0]).startswith("closing: the pre-shape penetrates the object and opening by")


@compiled
@pytest.mark.parametrize(
    "spec",
    ["sphere:r=0.035", "cylinder:r=0.02,l=0.10,axis=1x0x0", "box:size=0.04x0.04x0.04"],
)
def test_the_planners_random_candidates_close_as_with_the_lockstep(spec, monkeypatch):
    """The benchmark's candidates (benchmarks/bench_plan.py: the planner's template, uniform
    random search-space points, here 250 per object in batches of 64): every decision and
    posture the lockstep's."""
    pytest.importorskip("cma")
    from pathlib import Path

    from synergrasp.plan.evaluate import close_generation
    from synergrasp.plan.planner import make_problem

    template = (
        Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
    )
    problem = make_problem(template, spec, 2, "barrier")[0]
    U = np.random.default_rng(0).uniform(-1, 1, (250, problem.space.dim))
    closed = 0
    for i in range(0, len(U), 64):
        a = close_generation(problem, U[i : i + 64])[1]
        with monkeypatch.context() as m:
            m.setattr(cc, "ENABLED", False)
            b = close_generation(problem, U[i : i + 64])[1]
        closed += sum(_identical(x, y) for x, y in zip(a, b, strict=True))
    assert closed >= 150
