"""Synergies for another hand: the object-based mapping and a joint-correspondence table.

**Object-based mapping** (Gioioso, Salvietti, Malvezzi, Prattichizzo, "Mapping synergies from
human to robotic hands with dissimilar kinematics: an approach in the object domain", IEEE
T-RO 29(4), 2013). Reference points ``p_i`` (here: the fingertips of paired fingers) of each
hand define a virtual sphere, centre ``o`` = their mean and radius ``r`` = their mean distance
to it. A motion of the reference points is read as a motion of the virtual object: a
translation ``o_dot``, a rotation ``omega`` and a change of radius ``r_dot``::

    p_i_dot = o_dot + omega x (p_i - o) + r_dot (p_i - o) / r,    i.e.  p_dot = A nu,
    A (3k, 7) = rows [I_3, -[p_i - o]x, (p_i - o) / r],   nu = (o_dot, omega, r_dot)

The human (source) hand's synergy ``S_h`` moves the virtual object by ``nu_h = A_h^+ J_h S_h``;
the robot reproduces it scaled by ``k = r_r / r_h`` (translations and radius change scaled,
rotation kept): ``nu_r = diag(k I_3, I_3, k) nu_h``, with the least-norm joint motion::

    S_r = J_r^+ A_r diag(k I_3, I_3, k) A_h^+ J_h S_h                         (n_r, s)

``J_h`` (3k, n_h), ``J_r`` (3k, n_r): the reference points' palm-frame velocity Jacobians in
each hand's coordinates. Limits: the map is linear, valid at the two postures given (recompute
it as the hands move); it reproduces only what the sphere sees (7 numbers per synergy: motions
of the reference points outside range(A) are dropped, and the robot's joint motions in
null(J_r) are set to zero); fingers are paired by the caller; where ``J_r`` lacks rank the
virtual-object motion is reproduced only in the least-squares sense (``residual`` says how
well).

**Joint-correspondence table**: each robot coordinate copies a human coordinate times a gain,
``S_r[j] = g_j S_h[i(j)]`` (unlisted robot coordinates: 0). Simple and exact where the
kinematics match; meaningless where they do not.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import check_array
from ..errors import InputError
from ..linalg import pinv, skew
from .contacts import Contact
from .hand import Hand
from .hand_jacobian import hand_jacobian
from .kinematics import limb_segment


def fingertips(hand: Hand, x, fingers: Sequence[str]) -> np.ndarray:
    """Fingertip points (k, 3) in P (m): the end of each finger's last limb at posture ``x``."""
    frames = hand.finger_frames(x)
    out = []
    for name in fingers:
        f = hand.finger(name)
        out.append(limb_segment(f, frames[name], f.n_joints)[1])
    return np.array(out)


def fingertip_jacobian(hand: Hand, x, fingers: Sequence[str]) -> np.ndarray:
    """``J`` (3k, n) m/rad: the fingertips' palm-frame velocities per hand coordinate."""
    tips = fingertips(hand, x, fingers)
    contacts = [
        Contact(name, hand.finger(name).n_joints, p, np.eye(3))
        for name, p in zip(fingers, tips, strict=True)
    ]
    return hand_jacobian(hand, x, contacts)


def virtual_sphere(points) -> tuple[np.ndarray, float]:
    """Centre (3,) m (mean of ``points`` (k, 3)) and radius (mean distance to it, m)."""
    P = check_array(points, "reference points", (None, 3))
    o = P.mean(axis=0)
    r = float(np.mean(np.linalg.norm(P - o, axis=1)))
    if not r > 0:
        raise InputError("reference points: expected at least two distinct points, got one")
    return o, r


def virtual_object_matrix(points) -> np.ndarray:
    """``A`` (3k, 7): reference-point velocities per virtual-object motion (o_dot, omega, r_dot)."""
    P = check_array(points, "reference points", (None, 3))
    o, r = virtual_sphere(P)
    return np.vstack([np.hstack([np.eye(3), -skew(p - o), ((p - o) / r)[:, None]]) for p in P])


@dataclass(frozen=True, eq=False)
class SynergyMapping:
    """Result of :func:`object_based_mapping`.

    ``S_r`` (n_r, s) robot synergies (rad per unit activation); ``nu_h`` (7, s) the human
    synergies' virtual-object motions (m, rad, m per unit activation); ``scale`` ``k = r_r /
    r_h``; ``radius_h``, ``radius_r`` (m); ``residual``: ``max |A_r^+ J_r S_r - K nu_h|``
    relative to ``max |K nu_h|`` (0 when the robot reproduces the motion exactly).
    """

    S_r: np.ndarray
    nu_h: np.ndarray
    scale: float
    radius_h: float
    radius_r: float
    residual: float


def object_based_mapping(
    human: Hand, x_h, S_h, robot: Hand, x_r, fingers_h: Sequence[str], fingers_r: Sequence[str]
) -> SynergyMapping:
    """The object-based mapping (module doc) of ``S_h`` (n_h, s) at posture ``x_h`` of the
    ``human`` hand onto the ``robot`` hand at ``x_r``; ``fingers_h[i]`` pairs with
    ``fingers_r[i]`` (at least two pairs)."""
    if len(fingers_h) != len(fingers_r) or len(fingers_h) < 2:
        raise InputError(
            f"fingers: expected the same number (>= 2) of paired fingers on both hands, got "
            f"{len(fingers_h)} and {len(fingers_r)}"
        )
    S_h = check_array(S_h, "S_h", (human.n, None))
    P_h, P_r = fingertips(human, x_h, fingers_h), fingertips(robot, x_r, fingers_r)
    _, r_h = virtual_sphere(P_h)
    _, r_r = virtual_sphere(P_r)
    k = r_r / r_h
    A_h, A_r = virtual_object_matrix(P_h), virtual_object_matrix(P_r)
    J_h, J_r = fingertip_jacobian(human, x_h, fingers_h), fingertip_jacobian(robot, x_r, fingers_r)
    nu_h = pinv(A_h) @ J_h @ S_h
    K = np.diag([k, k, k, 1.0, 1.0, 1.0, k])
    target = K @ nu_h
    S_r = pinv(J_r) @ A_r @ target
    got = pinv(A_r) @ J_r @ S_r
    scale = float(np.max(np.abs(target))) if target.size else 0.0
    residual = float(np.max(np.abs(got - target))) / scale if scale > 0 else 0.0
    return SynergyMapping(
        S_r=S_r, nu_h=nu_h, scale=k, radius_h=r_h, radius_r=r_r, residual=residual
    )


def joint_correspondence_mapping(
    S_h, table: Mapping[str, tuple[str, float] | str], human_names, robot_names
) -> np.ndarray:
    """``S_r`` (n_r, s) from a table ``robot coordinate -> (human coordinate, gain)`` (or just
    the human coordinate, gain 1); robot coordinates not in the table get 0."""
    human_names, robot_names = tuple(human_names), tuple(robot_names)
    S_h = check_array(S_h, "S_h", (len(human_names), None))
    S_r = np.zeros((len(robot_names), S_h.shape[1]))
    for rname, entry in table.items():
        hname, gain = (entry, 1.0) if isinstance(entry, str) else entry
        if rname not in robot_names:
            raise InputError(
                f"joint table: unknown robot coordinate {rname!r}; expected one of "
                f"{', '.join(robot_names)}"
            )
        if hname not in human_names:
            raise InputError(
                f"joint table: unknown human coordinate {hname!r} (for {rname!r}); expected one "
                f"of {', '.join(human_names)}"
            )
        S_r[robot_names.index(rname)] = float(gain) * S_h[human_names.index(hname)]
    return S_r
