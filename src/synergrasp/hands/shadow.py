"""Santello's human-hand synergies on the Shadow Dexterous Hand, by a joint-correspondence table.

The Shadow hand (its MJCF in the ``gymnasium-robotics`` wheel, loaded by
:func:`synergrasp.hands.model_file.load_hand`) has 18 coordinates and no synergy data of its
own. Its joints have human counterparts: each finger an abduction (``J3``), a knuckle flexion
(``J2``) and a middle flexion (``J1``, the distal ``J0`` coupled to it by the model's tendon, as
the human DIP follows the PIP), the little finger a metacarpal cupping joint (``LFJ4``), the
thumb a base rotation (``THJ4``), a base abduction (``THJ3``), a hub abduction (``THJ2``), a
proximal flexion (``THJ1``) and a distal flexion (``THJ0``). So each Shadow coordinate copies a
sum of Santello's 15 measured coordinates (:data:`~synergrasp.model.synergies.SANTELLO_COORDINATES`,
the paper's order) with gains +-1, the joint-correspondence mapping of
:func:`synergrasp.model.synergy_mapping.joint_correspondence_mapping` written as a matrix
``M`` (18, 15)::

    S_M = M S_h,      q_mean = clip(M q_mean,h, limits)                      (18, 15), (18,)

``S_h`` (15, 15) and ``q_mean,h`` (15,) rad are Santello's orthonormal synergies and mean
posture (:func:`~synergrasp.model.synergies.santello_synergies`). The synergies used are
``S = Q`` of the QR factorisation ``S_M = Q R`` (diag R > 0): ``Q`` is orthonormal (the paper's
convention) and spans, for every k, the same space as the first k mapped synergies
(Gram-Schmidt in order), so the first k synergies move the hand through the same postures as
Santello's first k mapped by the table. ``q_mean`` is clipped into the Shadow joint limits (the
human thumb's mean abduction, 1.76 rad, is beyond ``THJ3``'s 1.222 rad).

The table (:data:`SANTELLO_TABLE`) and its signs:

- fingers: ``FFJ3 = IA``, ``FFJ2 = IM``, ``FFJ1 = IP``; ``MFJ2 = MM``, ``MFJ1 = MP``; ``RFJ3 =
  RA``, ``RFJ2 = RM``, ``RFJ1 = RP``; ``LFJ3 = RA + LA`` (Santello measured the little finger's
  abduction relative to the ring finger's; the Shadow's ``LFJ3`` is absolute), ``LFJ2 = LM``,
  ``LFJ1 = LP``. Every gain is +1: in the open (flat) hands each pair moves its fingertip the
  same way in the hands' common anatomical frame (towards the thumb side, out of the palm face,
  along the fingers), a fingertip-velocity cosine of +1 (tested).
- ``MFJ3 = 0``: Santello's middle-finger abduction is the reference of the others (its row is
  0); ``LFJ4 = 0`` and ``THJ2 = 0``: no measured counterpart (palm arch, thumb hub).
- thumb: ``THJ4 = -TR`` (rotation), ``THJ3 = TA`` (abduction), ``THJ1 = -TM`` (proximal
  flexion), ``THJ0 = -TI`` (distal flexion). The two thumbs' kinematics differ (the Shadow's
  base rotation axis runs along the palm, the human CMC's does not), so a velocity cosine is no
  reliable guide here; the signs are fixed by the joint limits where those are one-sided (the
  human mean ``TA`` = +1.76 rad lies in ``THJ3``'s [0, 1.222]; the Shadow's distal flexion is
  negative, ``THJ0`` in [-1.571, 0], the human ``TI`` positive), and for ``THJ4`` and ``THJ1``
  (symmetric limits) by which of the four sign choices puts the Shadow's thumb tip at the
  mapped mean posture nearest the human mean's, both in the anatomical frame and scaled by each
  hand's length (its middle fingertip's distance from the palm origin, open): ``-TR, -TM``
  puts it in front of the palm, opposing the fingers, as the human's (0.27 of the hand's length
  away, against 0.37 to 0.51 for the other choices).

Limits: a joint-correspondence table is exact only where the kinematics match (the fingers);
for the thumb it is an approximation. Santello's synergies are PCA directions of human grasps;
on this hand they are postural coordinates with a human meaning, not a measured fit to it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.synergies import SANTELLO_COORDINATES, SynergyBasis, santello_synergies

#: Shadow coordinate (MJCF joint name without the ``robot0:`` prefix) -> ((human, gain), ...).
SANTELLO_TABLE: dict[str, tuple[tuple[str, float], ...]] = {
    "FFJ3": (("IA", 1.0),),
    "FFJ2": (("IM", 1.0),),
    "FFJ1": (("IP", 1.0),),
    "MFJ3": (),
    "MFJ2": (("MM", 1.0),),
    "MFJ1": (("MP", 1.0),),
    "RFJ3": (("RA", 1.0),),
    "RFJ2": (("RM", 1.0),),
    "RFJ1": (("RP", 1.0),),
    "LFJ4": (),
    "LFJ3": (("RA", 1.0), ("LA", 1.0)),
    "LFJ2": (("LM", 1.0),),
    "LFJ1": (("LP", 1.0),),
    "THJ4": (("TR", -1.0),),
    "THJ3": (("TA", 1.0),),
    "THJ2": (),
    "THJ1": (("TM", -1.0),),
    "THJ0": (("TI", -1.0),),
}


def _short(name: str) -> str:
    return name.rsplit(":", 1)[-1]


def santello_table_matrix(coordinate_names) -> np.ndarray:
    """``M`` (n, 15): the table's gains, rows the Shadow ``coordinate_names`` (with or without
    the ``robot0:`` prefix), columns Santello's coordinates; an error if a name is missing."""
    short = [_short(str(n)) for n in coordinate_names]
    if sorted(short) != sorted(SANTELLO_TABLE):
        raise InputError(
            f"Shadow hand coordinates: expected {', '.join(SANTELLO_TABLE)}, got "
            f"{', '.join(short)}; load the Shadow MJCF with root = 'robot0:palm'"
        )
    M = np.zeros((len(short), len(SANTELLO_COORDINATES)))
    for j, name in enumerate(short):
        for human, gain in SANTELLO_TABLE[name]:
            M[j, SANTELLO_COORDINATES.index(human)] = gain
    return M


def shadow_santello_synergies(hand) -> SynergyBasis:
    """Santello's synergies on the Shadow ``hand`` (module docstring): ``S`` (18, 15)
    orthonormal, rad per unit activation; ``q_mean`` (18,) rad inside the joint limits."""
    names = tuple(hand.coordinate_names)
    M = santello_table_matrix(names)
    human = santello_synergies()
    rows = np.any(M != 0.0, axis=1)  # MFJ3, LFJ4, THJ2: no counterpart, rows exactly 0
    Q = np.zeros((len(names), M.shape[1]))
    Q_r, R = np.linalg.qr(M[rows] @ human.S)
    Q[rows] = Q_r * np.sign(np.diag(R))  # diag R > 0: column i along the mapped S_i's new part
    L = np.asarray(hand.coordinate_limits, float)
    q_mean = np.clip(M @ human.q_mean, L[:, 0], L[:, 1])
    return SynergyBasis(S=Q, q_mean=q_mean, coordinate_names=names, name="santello-shadow")


def synergy_csv(basis: SynergyBasis, header: str = "") -> str:
    """``basis`` as a labelled synergy CSV (:mod:`synergrasp.io.synergy_file`): a header row,
    one row ``S1, ...`` per synergy, a ``mean`` row; ``header`` lines become ``#`` comments."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines.append(",".join(["synergy", *basis.coordinate_names]))
    for i in range(basis.S.shape[1]):
        lines.append(",".join([f"S{i + 1}", *(repr(float(v)) for v in basis.S[:, i])]))
    lines.append(",".join(["mean", *(repr(float(v)) for v in basis.q_mean)]))
    return "\n".join(lines) + "\n"
