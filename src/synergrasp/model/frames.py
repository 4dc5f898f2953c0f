"""Palm-frame components (SynGrasp's convention) of the contact-frame quantities.

synergrasp keeps each contact's force components in its own contact frame C_i (``t1, t2, n``;
see :mod:`.contacts`). SynGrasp writes them in the palm (world) frame. The change of components
is the block-diagonal orthogonal matrix ``T`` (c, c)::

    f_P = T f,   T = blockdiag(T_i),   T_i = R_PC (hard finger),
    blockdiag(R_PC, 1) (soft finger: m_n stays the moment about n), 1 (frictionless: f_n)

so that ``G_P = G T^T`` (for a hard finger ``[I_3 ; [p_PC - p_PE]x]``, SynGrasp's
``SGgraspMatrix``), ``J_P = T J`` (contact-point velocities in P, SynGrasp's ``SGjacobianMatrix``),
``K_P = T K T^T`` and ``E_P = T E`` for any basis of contact forces. ``T`` is orthogonal, so ranks,
singular values, costs and force norms are the same in both.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .contacts import Contact, ContactType, contact_offsets


def palm_transform(contacts: Sequence[Contact]) -> np.ndarray:
    """``T`` (c, c): contact-frame components to palm-frame components (module doc)."""
    off = contact_offsets(contacts)
    T = np.eye(int(off[-1]))
    for i, ct in enumerate(contacts):
        if ct.type is not ContactType.FRICTIONLESS:
            o = off[i]
            T[o : o + 3, o : o + 3] = ct.R_PC
    return T


def palm_components(contacts: Sequence[Contact], G=None, J=None, K=None, **bases) -> dict:
    """``{"G": G T^T, "J": T J, "K": T K T^T, name: T B ...}`` for the arrays given (None
    skipped); ``bases`` are (c, m) contact-force bases or forces (c,) such as ``E_s``, ``f``."""
    T = palm_transform(contacts)
    out = {}
    if G is not None:
        out["G"] = np.asarray(G) @ T.T
    if J is not None:
        out["J"] = T @ np.asarray(J)
    if K is not None:
        out["K"] = T @ np.asarray(K) @ T.T
    for name, B in bases.items():
        if B is not None:
            out[name] = T @ np.asarray(B)
    return out
