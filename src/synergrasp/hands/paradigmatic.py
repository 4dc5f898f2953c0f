"""The paradigmatic hand of the paper (Section 5.1, Table 3), with SynGrasp's numeric geometry.

The paper gives its 15-joint hand as symbolic DH tables only; the only public numeric link
lengths are SynGrasp's 20-joint ``SGparadigmatic`` hand. Two variants are built from them:

- ``"syngrasp20"`` (default): SynGrasp's 20 joints (a DIP joint on every finger, a middle
  abduction joint) driven through the exact 20 x 15 coupling shipped with the data, so the hand
  has the paper's 15 coordinates. DIP = 2/3 PIP, middle abduction locked at 0, little abduction
  absolute = ring abduction + LA (relative).
- ``"table3"``: the strict Table 3 structure: 15 joints, no DIP joint (the PIP and DIP links of
  each finger are merged into one straight limb of their summed length), no middle abduction
  (its constant ``Rot_x(-pi/2)`` folded into the middle finger's base), the thumb's alphas
  ``(-pi/2, 0, 0, 0)`` as Table 3a prints them; little abduction absolute = RA + LA.

The thumb is uncertain: SynGrasp's thumb has alphas ``(-pi/2, 0, +pi/2, 0)``, Table 3a
``(-pi/2, 0, 0, 0)``. ``thumb=`` chooses either in either variant.
"""

from __future__ import annotations

import numpy as np

from .._data import load_json
from ..checks import check_choice
from ..model.hand import Hand
from ..model.kinematics import DHConvention, Finger
from ..model.synergies import SANTELLO_COORDINATES

MM = 1e-3

_JOINTS20 = {
    "thumb": ("TR", "TA", "TM", "TI"),
    "index": ("IA", "IM", "IP", "ID"),
    "middle": ("MA", "MM", "MP", "MD"),
    "ring": ("RA", "RM", "RP", "RD"),
    "little": ("LA_abs", "LM", "LP", "LD"),
}


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _finger_rows_si(f: dict) -> tuple[np.ndarray, np.ndarray]:
    dh = np.array(f["DH_alpha_a_theta_d"], dtype=float)
    dh[:, [1, 3]] *= MM
    base = np.array(f["base"], dtype=float)
    base[:3, 3] *= MM
    return dh, base


def _thumb_dh(dh: np.ndarray, thumb: str) -> np.ndarray:
    dh = dh.copy()
    if thumb == "table3":
        dh[:, 0] = [-np.pi / 2, 0.0, 0.0, 0.0]
    return dh


def paradigmatic_hand(variant: str = "syngrasp20", thumb: str | None = None) -> Hand:
    """The paper's paradigmatic hand with 15 coordinates in the paper's order (SI units).

    Parameters
    ----------
    variant : {"syngrasp20", "table3"}
        See the module docstring.
    thumb : {"syngrasp", "table3"}, optional
        The thumb's DH alphas; default ``"syngrasp"`` for ``"syngrasp20"`` and ``"table3"`` for
        ``"table3"``.

    Returns
    -------
    Hand
        Coordinates :data:`~synergrasp.model.synergies.SANTELLO_COORDINATES` (rad), lengths in m.
    """
    check_choice(variant, "variant", ("syngrasp20", "table3"))
    thumb = thumb or ("syngrasp" if variant == "syngrasp20" else "table3")
    check_choice(thumb, "thumb", ("syngrasp", "table3"))
    d = load_json("paradigmatic_hand_syngrasp20.json")
    rows = {f["name"]: _finger_rows_si(f) for f in d["fingers"]}
    fingers = []
    if variant == "syngrasp20":
        for name, (dh, base) in rows.items():
            if name == "thumb":
                dh = _thumb_dh(dh, thumb)
            fingers.append(Finger(name, dh, base, _JOINTS20[name], DHConvention.STANDARD))
        C = np.array(d["coupling_C_20x15"]["data"], dtype=float)
        return Hand(tuple(fingers), C, SANTELLO_COORDINATES, name=f"paradigmatic-{variant}")
    for name, (dh, base) in rows.items():
        if name == "thumb":
            fingers.append(Finger(name, _thumb_dh(dh, thumb), base, _JOINTS20[name][:4]))
            continue
        merged = np.array([0.0, dh[2, 1] + dh[3, 1], 0.0, 0.0])
        if name == "middle":
            fingers.append(
                Finger(name, np.vstack([dh[1], merged]), base @ _rot_x(dh[0, 0]), ("MM", "MP"))
            )
        else:
            fingers.append(
                Finger(name, np.vstack([dh[0], dh[1], merged]), base, _JOINTS20[name][:3])
            )
    joints = [j for f in fingers for j in f.joint_names]
    C = np.zeros((len(joints), len(SANTELLO_COORDINATES)))
    for i, j in enumerate(joints):
        C[i, SANTELLO_COORDINATES.index("LA" if j == "LA_abs" else j)] = 1.0
    C[joints.index("LA_abs"), SANTELLO_COORDINATES.index("RA")] = 1.0
    return Hand(tuple(fingers), C, SANTELLO_COORDINATES, name=f"paradigmatic-{variant}")
