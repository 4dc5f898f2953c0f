"""Shared fixtures: seeded random grasps of every contact type, and the example grasps."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from synergrasp.model.random import random_grasp, random_hand

ROOT = Path(__file__).resolve().parents[1]

# Test helpers (``_scenes``, ``_cvx_reference``, ``browser``) are imported as top-level modules;
# with ``tests/__init__.py`` pytest puts the repository root, not ``tests/``, on sys.path.
if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))
EXAMPLES = ROOT / "examples" / "grasps"

#: Contact-type mixes exercised by the invariant tests.
TYPE_MIXES = [
    ("hard_finger",) * 3,
    ("soft_finger",) * 3,
    ("frictionless",) * 7,
    ("hard_finger", "soft_finger", "frictionless", "hard_finger"),
    ("hard_finger",) * 6,
]


def make_random_grasps(seed: int = 0, per_mix: int = 3, coupled: bool = False):
    rng = np.random.default_rng(seed)
    out = []
    for types in TYPE_MIXES:
        for _ in range(per_mix):
            hand = random_hand(rng, n_fingers=min(len(types), 4), joints=(2, 4), coupled=coupled)
            out.append(random_grasp(rng, hand=hand, n_contacts=len(types), types=types))
    return out


@pytest.fixture(scope="session")
def random_grasps():
    return make_random_grasps(0) + make_random_grasps(1, per_mix=1, coupled=True)


@pytest.fixture(scope="session")
def precision_grasp():
    from synergrasp.io.grasp_file import load_grasp

    return load_grasp(EXAMPLES / "precision_sphere.toml")
