"""The grasp matrix G (paper (1), (43)-(46))."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..checks import check_vector
from ..linalg import skew
from .contacts import Contact, ContactType, contact_offsets


def contact_wrench_basis(contact: Contact, p_PE) -> np.ndarray:
    """``G_i`` (6, c_i): the wrench on the object, in P about E, per unit contact component.

    For a hard finger ``G_i = [R_PC ; [p_PC - p_PE]x R_PC]`` (43); a soft finger adds the column
    ``[0 ; n]``; a frictionless contact keeps only the normal column.
    """
    R = contact.R_PC
    r = contact.p_PC - np.asarray(p_PE, dtype=float)
    full = np.vstack([R, skew(r) @ R])
    if contact.type is ContactType.FRICTIONLESS:
        return full[:, 2:3]
    if contact.type is ContactType.SOFT_FINGER:
        return np.hstack([full, np.concatenate([np.zeros(3), R[:, 2]])[:, None]])
    return full


def grasp_matrix(contacts: Sequence[Contact], p_PE) -> np.ndarray:
    """Grasp matrix ``G`` (6, c), ``w_E = G f`` (1).

    Parameters
    ----------
    contacts : sequence of Contact
    p_PE : array_like, shape (3,)
        Object centre E in the palm frame P (m).

    Returns
    -------
    G : ndarray, shape (6, c)
        Rows: force (N) then moment about E (N·m), in P; columns: the contacts' components in
        their own frames, stacked in order. ``G^T xi_E`` (2) gives each contact point's velocity
        (and, for soft fingers, spin about n) in its contact frame for an object twist
        ``xi_E = (v_E, omega)``.
    """
    p_PE = check_vector(p_PE, "object centre", 3)
    off = contact_offsets(contacts)
    G = np.zeros((6, off[-1]))
    for i, c in enumerate(contacts):
        G[:, off[i] : off[i + 1]] = contact_wrench_basis(c, p_PE)
    return G
