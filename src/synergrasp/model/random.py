"""Seeded random hands and grasps, for tests, benchmarks and exploring the model.

Every function takes a :class:`numpy.random.Generator`, so a seed reproduces the sample.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .contacts import ContactType
from .grasp import ContactSpec, Grasp
from .hand import Hand
from .kinematics import DHConvention, Finger, limb_segment


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly distributed rotation matrix (3, 3)."""
    Q, R = np.linalg.qr(rng.standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_transform(rng: np.random.Generator, scale: float = 0.05) -> np.ndarray:
    """A random rigid transform (4, 4) with translation of size ~``scale`` (m)."""
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.normal(scale=scale, size=3)
    return T


def random_orthonormal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random orthogonal matrix (n, n), e.g. a full synergy matrix."""
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    return Q * np.sign(np.diag(R))


def random_finger(
    rng: np.random.Generator,
    name: str,
    n_joints: int,
    convention: DHConvention = DHConvention.STANDARD,
) -> Finger:
    """A finger with random DH rows: links of 15-50 mm, random twists and offsets."""
    dh = np.column_stack(
        [
            rng.uniform(-np.pi, np.pi, n_joints),
            rng.uniform(0.015, 0.05, n_joints),
            rng.uniform(-np.pi, np.pi, n_joints),
            rng.uniform(-0.01, 0.01, n_joints),
        ]
    )
    tip = rng.uniform(0.0, 0.02, 3) if convention is DHConvention.MODIFIED else np.zeros(3)
    names = tuple(f"{name}_{i + 1}" for i in range(n_joints))
    return Finger(name, dh, random_transform(rng), names, convention, tip)


def random_hand(
    rng: np.random.Generator,
    n_fingers: int = 3,
    joints: tuple[int, int] = (2, 4),
    coupled: bool = False,
    convention: DHConvention = DHConvention.STANDARD,
) -> Hand:
    """A hand of ``n_fingers`` random fingers with ``joints[0]..joints[1]`` joints each.

    With ``coupled=True`` a random full-column-rank coupling maps fewer coordinates (about 3/4
    of the joints) to the joints.
    """
    fingers = tuple(
        random_finger(rng, f"f{i + 1}", int(rng.integers(joints[0], joints[1] + 1)), convention)
        for i in range(n_fingers)
    )
    if not coupled:
        return Hand(fingers, name="random")
    nq = sum(f.n_joints for f in fingers)
    n = max(1, (3 * nq) // 4)
    C = rng.normal(size=(nq, n))
    return Hand(fingers, C, tuple(f"x{i + 1}" for i in range(n)), name="random-coupled")


def random_grasp(
    rng: np.random.Generator,
    hand: Hand | None = None,
    n_contacts: int = 3,
    types: Sequence[ContactType | str] | None = None,
    n_synergies: int | None = None,
) -> Grasp:
    """A random grasp: random posture, contacts at random points of random limbs.

    Each contact has a random normal (pointing roughly towards the object centre, placed at the
    mean of the contact points plus noise) and a random tangent orientation. ``types`` gives one
    contact type per contact (hard fingers by default). The full synergy matrix is a random
    orthogonal matrix with ``n_synergies`` columns (n if omitted).
    """
    hand = hand or random_hand(rng, n_fingers=max(2, min(n_contacts, 4)))
    x = rng.uniform(-1.0, 1.0, hand.n)
    frames = hand.finger_frames(x)
    types = list(types) if types is not None else [ContactType.HARD_FINGER] * n_contacts
    picks = []
    for i in range(n_contacts):
        f = hand.fingers[i % len(hand.fingers)]
        link = int(rng.integers(1, f.n_joints + 1))
        a, b = limb_segment(f, frames[f.name], link)
        picks.append((f.name, link, a + rng.uniform(0.2, 1.0) * (b - a)))
    centre = np.mean([p for _, _, p in picks], axis=0) + rng.normal(scale=0.005, size=3)
    specs = []
    for (fname, link, p), t in zip(picks, types, strict=True):
        t = ContactType.parse(t)
        n = centre - p
        n = n / np.linalg.norm(n) + rng.normal(scale=0.3, size=3)
        n /= np.linalg.norm(n)
        R = random_rotation(rng)
        # rotate R so that its third column is n (random tangents about n)
        t1 = R[:, 0] - (R[:, 0] @ n) * n
        t1 /= np.linalg.norm(t1)
        specs.append(ContactSpec(fname, link, t, p, np.column_stack([t1, np.cross(n, t1), n])))
    S = random_orthonormal(rng, hand.n)[:, : (n_synergies or hand.n)]
    return Grasp(
        hand=hand,
        posture=x,
        p_PE=centre,
        contacts=tuple(specs),
        synergies=S,
        k_stru=float(rng.uniform(200, 5000)),
        k_ss=float(rng.uniform(0.02, 1.0)),
        name="random",
    )
