"""The unchecked contacts of a closing (objects/search.py closed_contacts) against the checked
construction (geometry_contacts: Contact.from_normal), field for field."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("coal")

from synergrasp import paradigmatic_hand
from synergrasp.model.contacts import Contact, ContactType
from synergrasp.model.synergies import santello_synergies
from synergrasp.objects import CapsuleLinks, box, cylinder, sphere
from synergrasp.objects.search import (
    LinkDistance,
    closed_contacts,
    closed_contacts_many,
    geometry_contacts,
    link_distances,
)

CENTRE = [-0.01, 0.075, -0.06]


def _assert_same(a, b):
    assert len(a.contacts) == len(b.contacts) and a.links is b.links
    assert a.tolerance == b.tolerance
    for u, w in zip(a.contacts, b.contacts, strict=True):
        assert isinstance(w, Contact)
        assert (w.finger, w.link, w.type) == (u.finger, u.link, u.type)
        np.testing.assert_array_equal(w.p_PC, u.p_PC)
        np.testing.assert_allclose(w.R_PC, u.R_PC, rtol=0, atol=1e-15)
        np.testing.assert_allclose(w.R_PC.T @ w.R_PC, np.eye(3), rtol=0, atol=1e-14)
        assert np.linalg.det(w.R_PC) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("t", list(ContactType))
def test_closed_contacts_equal_the_checked_construction(t):
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes = CapsuleLinks(hand)
    rng = np.random.default_rng(11)
    found = 0
    for obj in (
        sphere(0.035, CENTRE),
        box([0.04, 0.05, 0.06], CENTRE),
        cylinder(0.02, 0.1, CENTRE),
    ):
        for _ in range(6):
            x = syn.q_mean + syn.S[:, :3] @ rng.uniform(-2, 2, 3)
            links = link_distances(shapes(x), obj)
            tol = float(np.sort([ld.distance for ld in links])[4])  # five links or so touch
            a, b = geometry_contacts(links, tol, t), closed_contacts(links, tol, t)
            _assert_same(a, b)
            found += len(a.contacts)
    assert found >= 50


def test_closed_contacts_of_random_normals_and_none():
    """Normals along every axis and its ties (the argmin's first index), and no link touching."""
    rng = np.random.default_rng(12)
    normals = [np.eye(3)[i] * s for i in range(3) for s in (1, -1)]
    normals += [np.array([1.0, 1.0, 0.0]) / np.sqrt(2), np.ones(3) / np.sqrt(3)]
    normals += list(rng.normal(size=(30, 3)))
    links = tuple(
        LinkDistance(
            f"l{i}",
            "index",
            1 + i % 3,
            -1e-4,
            rng.normal(size=3),
            rng.normal(size=3),
            n / np.linalg.norm(n),
        )
        for i, n in enumerate(normals)
    )
    t = ContactType.SOFT_FINGER
    _assert_same(geometry_contacts(links, 0.0, t), closed_contacts(links, 0.0, t))
    none = closed_contacts(links, -1.0, t)
    assert none.contacts == () and none.links is links


def test_many_closings_contacts_equal_each_closings_alone():
    """closed_contacts_many (a population's frames at once) gives each closing's
    closed_contacts bit for bit, closings without a contact included."""
    hand, syn = paradigmatic_hand(), santello_synergies()
    shapes, obj, t = CapsuleLinks(hand), sphere(0.035, CENTRE), ContactType.HARD_FINGER
    rng = np.random.default_rng(13)
    many = [
        link_distances(shapes(syn.q_mean + syn.S[:, :3] @ rng.uniform(-2, 2, 3)), obj)
        for _ in range(12)
    ]
    tol = float(np.median([ld.distance for links in many for ld in links]))
    together = closed_contacts_many(many, tol, t)
    sizes = []
    for links, b in zip(many, together, strict=True):
        a = closed_contacts(links, tol, t)
        assert len(a.contacts) == len(b.contacts) and b.links is links
        sizes.append(len(a.contacts))
        for u, w in zip(a.contacts, b.contacts, strict=True):
            assert (w.finger, w.link, w.type) == (u.finger, u.link, u.type)
            assert w.p_PC.tobytes() == u.p_PC.tobytes() and w.R_PC.tobytes() == u.R_PC.tobytes()
    assert sum(sizes) >= 20
    none, some = closed_contacts_many([many[0], many[1]], -1.0, t)  # no link within -1 m
    assert none.contacts == () == some.contacts and none.links is many[0]
    assert closed_contacts_many([], tol, t) == []
