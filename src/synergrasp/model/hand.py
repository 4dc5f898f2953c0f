"""A hand: fingers, joint names and a linear coupling from independent coordinates to joints.

The hand's *coordinates* ``x`` (n,) are what synergies, joint stiffness and the paper's
Jacobian J refer to; its *joints* ``q`` (n_joints,) are what the DH chains turn. They are related
by a constant coupling ``q = C x`` (n_joints, n). With ``C = I`` every joint is independent; the
paradigmatic hand uses ``C`` to tie each DIP joint at 2/3 of its PIP joint, lock the middle
abduction and measure little-finger abduction relative to the ring finger, so that it has the 15
coordinates of Santello's data. The Jacobian in coordinates is ``J_x = J_q C``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np

from ..checks import check_array, check_vector
from ..errors import InputError
from .kinematics import Finger, forward_kinematics


@dataclass(frozen=True, eq=False)
class Hand:
    """Fingers and a coupling ``q = C x`` from n coordinates to the fingers' joints.

    Attributes
    ----------
    fingers : tuple of Finger
        The serial chains; their joints, in this order, make up ``q``.
    coupling : ndarray, shape (n_joints, n)
        ``C`` (rad/rad). Identity if not given.
    coordinate_names : tuple of str, length n
        Names of the coordinates ``x``; the joint names if no coupling is given.
    name : str
        A label for reports.
    """

    fingers: tuple[Finger, ...]
    coupling: np.ndarray | None = None
    coordinate_names: tuple[str, ...] = ()
    name: str = "hand"
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)  # set in __post_init__

    def __post_init__(self):
        fingers = tuple(self.fingers)
        if not fingers:
            raise InputError("hand fingers: expected at least one finger, got none")
        for f in fingers:
            if not isinstance(f, Finger):
                raise InputError(f"hand fingers: expected Finger objects, got {type(f).__name__}")
        names = [f.name for f in fingers]
        if len(set(names)) != len(names):
            raise InputError(f"hand fingers: expected unique finger names, got {names}")
        joints = [j for f in fingers for j in f.joint_names]
        if len(set(joints)) != len(joints):
            raise InputError(f"hand joint names: expected unique names, got {joints}")
        object.__setattr__(self, "fingers", fingers)
        nq = len(joints)
        if self.coupling is None:
            C = np.eye(nq)
            coord = tuple(self.coordinate_names) or tuple(joints)
        else:
            C = check_array(self.coupling, "hand coupling", (nq, None))
            coord = tuple(self.coordinate_names) or tuple(f"x{i + 1}" for i in range(C.shape[1]))
        if len(coord) != C.shape[1]:
            raise InputError(
                f"hand coordinate_names: expected {C.shape[1]} names (columns of the coupling), "
                f"got {len(coord)}"
            )
        if len(set(coord)) != len(coord):
            raise InputError(f"hand coordinate_names: expected unique names, got {list(coord)}")
        object.__setattr__(self, "coupling", C)
        object.__setattr__(self, "coordinate_names", coord)
        offsets = np.cumsum([0] + [f.n_joints for f in fingers])
        object.__setattr__(self, "_offsets", offsets)

    @property
    def n(self) -> int:
        """Number of independent coordinates (the paper's n)."""
        return cast(np.ndarray, self.coupling).shape[1]  # an array after __post_init__

    @property
    def n_joints(self) -> int:
        """Number of joints of all fingers."""
        return cast(np.ndarray, self.coupling).shape[0]  # an array after __post_init__

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j for f in self.fingers for j in f.joint_names)

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fingers)

    def finger_index(self, name: str) -> int:
        """Position of finger ``name``; an :class:`InputError` lists the names that exist."""
        for i, f in enumerate(self.fingers):
            if f.name == name:
                return i
        raise InputError(
            f"finger: expected one of {', '.join(map(repr, self.finger_names))}, got {name!r}"
        )

    def finger(self, name: str) -> Finger:
        return self.fingers[self.finger_index(name)]

    def joint_slice(self, name: str) -> slice:
        """Slice of ``q`` holding finger ``name``'s joints."""
        i = self.finger_index(name)
        return slice(int(self._offsets[i]), int(self._offsets[i + 1]))

    def check_coordinates(self, x, name: str = "posture") -> np.ndarray:
        """Return ``x`` (n,) after checking its shape and finiteness."""
        return check_vector(x, name, self.n)

    def joint_angles(self, x) -> np.ndarray:
        """Joint angles ``q = C x`` (n_joints,) in rad for coordinates ``x`` (n,) in rad."""
        return self.coupling @ self.check_coordinates(x)

    def finger_frames(self, x) -> dict[str, np.ndarray]:
        """Every finger's link frames ``T_P`` (m + 1, 4, 4) in P (m) at coordinates ``x``."""
        q = self.joint_angles(x)
        return {f.name: forward_kinematics(f, q[self.joint_slice(f.name)]) for f in self.fingers}
