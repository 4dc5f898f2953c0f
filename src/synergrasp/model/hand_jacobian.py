"""The hand Jacobian J (paper (4), (48)-(52))."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from .contacts import Contact, ContactType, check_contacts, contact_offsets
from .hand import Hand
from .kinematics import point_jacobian_from_axes
from .tree import KinematicTree


def joint_jacobian(hand: Hand, x, contacts: Sequence[Contact]) -> np.ndarray:
    """Hand Jacobian ``J_q`` (c, n_joints) over the hand's joints ``q`` (see :func:`hand_jacobian`)."""
    contacts = check_contacts(hand, contacts)
    kin = hand.kinematics(x)
    off = contact_offsets(contacts)
    Jq = np.zeros((off[-1], hand.n_joints))
    for i, c in enumerate(contacts):
        if isinstance(c.link, str):
            cols = slice(None)
            tree = cast(KinematicTree, hand.tree)  # set by Hand.__post_init__
            Jv, Jw = tree.point_jacobian(kin, c.link, c.p_PC)
        else:  # link l of a DH finger: its joints 1..l, the DH formula's columns
            cols = hand.joint_slice(c.finger)
            Jv, Jw = point_jacobian_from_axes(kin.z[cols], kin.o[cols], c.link, c.p_PC)
        R = c.R_PC
        if c.type is ContactType.FRICTIONLESS:
            rows = R[:, 2:3].T @ Jv
        elif c.type is ContactType.SOFT_FINGER:
            rows = np.vstack([R.T @ Jv, R[:, 2] @ Jw])
        else:
            rows = R.T @ Jv
        Jq[off[i] : off[i + 1], cols] = rows
    return Jq


def hand_jacobian(hand: Hand, x, contacts: Sequence[Contact]) -> np.ndarray:
    """Hand Jacobian ``J`` (c, n) in the hand's coordinates: ``xi_f = J xdot`` (4).

    Parameters
    ----------
    hand : Hand
    x : array_like, shape (n,)
        Posture in the hand's coordinates (rad; m for prismatic joints).
    contacts : sequence of Contact
        Contact points ``p_PC`` are taken as fixed to their links at posture ``x``.

    Returns
    -------
    J : ndarray, shape (c, n)
        Rows: each contact's components in its frame C_i (m/rad for translations, rad/rad for the
        soft-finger spin); ``J_i = R_PC^T Jv_i C`` (hard finger), plus ``n^T Jw_i C`` (soft
        finger), or only ``n^T Jv_i C`` (frictionless), where ``Jv_i``, ``Jw_i`` are the
        point's linear and angular velocity Jacobians in P over the hand's joints (the joints
        between the root and the contact's link; none for a palm contact) and ``C`` the hand's
        coupling (``dq = C dx``, the offset ``q_0`` drops out).
    """
    return joint_jacobian(hand, x, contacts) @ hand.coupling
