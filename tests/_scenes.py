"""Small grasps whose optima are known by hand, at the array level (fully actuated: E_s spans
all internal forces)."""

from __future__ import annotations

import numpy as np

from synergrasp.linalg import null_space, numerical_rank
from synergrasp.model.contacts import Contact, ContactType
from synergrasp.model.grasp_matrix import grasp_matrix
from synergrasp.model.random import random_grasp


def ring_scene(k, types, radius=0.02, tilt=0.0):
    """k contacts evenly spaced on a circle of ``radius`` (m) around the origin in the x-y plane,
    normals towards the centre, tilted by ``tilt`` (rad) towards +z; returns
    (contacts, G, E, rank G)."""
    types = [ContactType.parse(t) for t in types]
    contacts = []
    for i, t in enumerate(types):
        a = 2 * np.pi * i / k
        p = radius * np.array([np.cos(a), np.sin(a), 0.0])
        n = np.array([-np.cos(tilt) * np.cos(a), -np.cos(tilt) * np.sin(a), np.sin(tilt)])
        contacts.append(Contact.from_normal(f"f{i}", 1, p, n, t))
    G = grasp_matrix(contacts, np.zeros(3))
    return contacts, G, null_space(G), numerical_rank(G)


def random_mixed_grasp(rng, n_synergies=(2, 10), mu=(0.3, 1.5)):
    """A seeded random grasp of 3-5 contacts of all three types, with random mu and mu_t."""
    k = int(rng.integers(3, 6))
    types = list(rng.choice(list(ContactType), size=k, p=[0.45, 0.35, 0.2]))
    g = random_grasp(rng, n_contacts=k, types=types, n_synergies=int(rng.integers(*n_synergies)))
    return g, float(rng.uniform(*mu)), float(rng.uniform(0.005, 0.05))
