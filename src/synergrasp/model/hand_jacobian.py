"""The hand Jacobian J (paper (4), (48)-(52))."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from .contacts import Contact, ContactType, check_contacts, contact_offsets
from .hand import Hand
from .kinematics import forward_kinematics, joint_axes, point_jacobian_from_axes


def hand_jacobian(hand: Hand, x, contacts: Sequence[Contact]) -> np.ndarray:
    """Hand Jacobian ``J`` (c, n) in the hand's coordinates: ``xi_f = J xdot`` (4).

    Parameters
    ----------
    hand : Hand
    x : array_like, shape (n,)
        Posture in the hand's coordinates (rad).
    contacts : sequence of Contact
        Contact points ``p_PC`` are taken as fixed to their links at posture ``x``.

    Returns
    -------
    J : ndarray, shape (c, n)
        Rows: each contact's components in its frame C_i (m/rad for translations, rad/rad for the
        soft-finger spin); ``J_i = R_PC^T Jv_i C`` (hard finger), plus ``n^T Jw_i C`` (soft
        finger), or only ``n^T Jv_i C`` (frictionless), where ``Jv_i``, ``Jw_i`` are the
        point's linear and angular velocity Jacobians in P over the hand's joints and ``C`` the
        hand's coupling.
    """
    contacts = check_contacts(hand, contacts)
    q = hand.joint_angles(x)
    frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    off = contact_offsets(contacts)
    Jq = np.zeros((off[-1], hand.n_joints))
    for i, c in enumerate(contacts):
        f = hand.finger(c.finger)
        sl = hand.joint_slice(c.finger)
        if c.finger not in frames:
            frames[c.finger] = joint_axes(f, forward_kinematics(f, q[sl]))
        Jv, Jw = point_jacobian_from_axes(*frames[c.finger], c.link, c.p_PC)
        R = c.R_PC
        if c.type is ContactType.FRICTIONLESS:
            rows = R[:, 2:3].T @ Jv
        elif c.type is ContactType.SOFT_FINGER:
            rows = np.vstack([R.T @ Jv, R[:, 2] @ Jw])
        else:
            rows = R.T @ Jv
        Jq[off[i] : off[i + 1], sl] = rows
    return Jq @ cast(np.ndarray, hand.coupling)  # an array after Hand.__post_init__
