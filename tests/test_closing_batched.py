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
