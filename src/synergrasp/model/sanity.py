"""Sanity checks: valid input that is probably a mistake (wrong unit, implausible value).

A value typed in the wrong unit passes every shape and sign check and gives a wrong number
(an object centre typed in mm moves the object metres away; the margin comes out -7929). These
checks run once, where a :class:`~synergrasp.model.grasp.Grasp` is constructed (and hence where a
grasp or sweep file is built), and warn with a :class:`~synergrasp.errors.SynergraspWarning`
subclass; where the result would be meaningless they raise instead.

===========================================  =========================  ========================
check                                        threshold                  outcome
===========================================  =========================  ========================
object centre / contact point from palm O_P  ``> PALM_REACH`` = 0.5 m   UnitsWarning (mm?)
a posture coordinate                         ``|x_i| > 2 pi``           UnitsWarning (degrees?)
a joint of a model-file hand                 outside its limits         PlausibilityWarning
``k_stru`` (or ``1 / diag C_s``)             outside ``K_STRU_RANGE``   UnitsWarning (N/mm?)
``k_ss`` (or ``1 / diag C_q``)               outside ``K_SS_RANGE``     UnitsWarning (N·mm/rad?)
``mu``                                       ``> MU_MAX`` = 5           PlausibilityWarning
a finite torque limit ``tau_max``            ``> TAU_MAX_PLAUSIBLE``    UnitsWarning (N·mm?)
an object's largest extent (objects layer)   ``> OBJECT_SIZE_MAX``      UnitsWarning (mm?)
explicit contact point from its limb         ``> CONTACT_LINK_TOL``     ModelError
explicit contact normal n vs centre E        ``n · (p_PE - p_PC) < 0``  ContactGeometryWarning
===========================================  =========================  ========================

For a DH finger the limb is the segment of :func:`~synergrasp.model.kinematics.limb_segment`
(the bone axis), so the tolerance is a finger's radius with room to spare. Contacts placed by
the nearest-point rule lie on the limb with the normal towards the centre by construction, so
only explicit contacts are checked.
"""

from __future__ import annotations

import math
import sys
import warnings

import numpy as np

from ..errors import ContactGeometryWarning, ModelError, PlausibilityWarning, UnitsWarning
from .contacts import Contact, nearest_point_on_segment
from .geometry import GeomKind

#: Farthest plausible distance (m) of the object centre or a contact point from the palm origin.
PALM_REACH = 0.5
#: Largest plausible magnitude of a posture coordinate (rad).
ANGLE_LIMIT = 2.0 * math.pi
#: Plausible contact stiffness (N/m): from a soft pad (10 N/m) to a steel fingertip (1e7 N/m);
#: the paper's 1 N/mm is 1000 N/m, so k_stru = 1 is N/mm typed as N/m.
K_STRU_RANGE = (10.0, 1.0e7)
#: Plausible joint stiffness (N·m/rad) of a finger joint; the paper's 100 N·mm/rad is 0.1 N·m/rad,
#: so k_ss = 100 is N·mm/rad typed as N·m/rad.
K_SS_RANGE = (1.0e-4, 50.0)
#: Largest plausible friction coefficient (rubber on rubber is about 1-2).
MU_MAX = 5.0
#: Largest plausible torque limit (N·m) of a hand coordinate (finger joints: about 0.1-10 N·m).
TAU_MAX_PLAUSIBLE = 100.0
#: Largest plausible size (m) of a grasped object (its largest extent).
OBJECT_SIZE_MAX = 0.5
#: Largest distance (m) of an explicit contact point from its limb's segment.
CONTACT_LINK_TOL = 0.025
#: Widest plausible contact band of a closing (m): 1 cm (the default is 0.5 mm).
CONTACT_BAND_MAX = 0.01


def _internal(frame) -> bool:
    module = str(frame.f_globals.get("__name__", ""))
    return (
        module.startswith("synergrasp.")
        or module == "dataclasses"
        or frame.f_code.co_filename == "<string>"  # a dataclass's generated __init__
    )


def _caller_level() -> int:
    """``stacklevel`` of the first frame outside synergrasp (and dataclass machinery)."""
    frame, level = sys._getframe(2), 2
    while frame is not None and _internal(frame):
        frame, level = frame.f_back, level + 1
    return level


def _warn(category, message: str) -> None:
    silence = f"warnings.simplefilter('ignore', synergrasp.{category.__name__})"
    warnings.warn(
        f"{message} (to silence: {silence} or synergrasp --ignore-warning {category.__name__})",
        category,
        stacklevel=_caller_level(),
    )


def _fmt(v) -> str:
    return str(np.round(np.asarray(v, dtype=float), 6).tolist())


def check_reach(p, name: str) -> None:
    """Warn (UnitsWarning) if the point ``p`` (3,) (m, in P) is farther than 0.5 m from O_P.

    ``p`` may also be a stack of points (N, 3), e.g. a sweep's grid of object centres: then one
    warning counts the points beyond reach and names the farthest, instead of one per point.
    """
    P = np.asarray(p, dtype=float).reshape(-1, 3)
    d = np.linalg.norm(P, axis=1)
    far = np.nonzero(d > PALM_REACH)[0]
    if not far.size:
        return
    i = int(far[np.argmax(d[far])])
    if P.shape[0] == 1:
        what = f"{name}: {_fmt(P[0])} is {d[0]:.4g} m from the palm origin, farther than "
        what += f"{PALM_REACH} m"
    else:
        what = (
            f"{name}: {far.size} of {P.shape[0]} points are farther than {PALM_REACH} m from "
            f"the palm origin (the farthest, number {i}, {_fmt(P[i])}, is {d[i]:.4g} m)"
        )
    _warn(
        UnitsWarning, f"{what}: it looks like mm; give metres (divide by 1000), in the palm frame"
    )


def check_posture(hand, x) -> None:
    """Warn (UnitsWarning) for coordinates ``x`` (n,) beyond 2 pi rad (degrees typed as rad),
    and (PlausibilityWarning) for joints outside the hand's joint limits."""
    big = np.nonzero(np.abs(x) > ANGLE_LIMIT)[0]
    if big.size:
        shown = ", ".join(f"{hand.coordinate_names[i]} = {x[i]:.4g}" for i in big[:4])
        more = f" and {big.size - 4} more" if big.size > 4 else ""
        _warn(
            UnitsWarning,
            f"posture: {shown}{more} rad is beyond 2 pi: it looks like degrees; give radians "
            "(multiply by pi/180)",
        )
    outside = hand.limit_violations(x)  # the model file's joint limits (none for DH hands)
    if outside:
        more = f" and {len(outside) - 3} more" if len(outside) > 3 else ""
        _warn(
            PlausibilityWarning,
            f"posture: {'; '.join(outside[:3])}{more}; give a posture within the model file's "
            "joint limits (synergrasp hand FILE lists them)",
        )


def _check_range(value: float, name: str, unit: str, bounds, hint: str) -> None:
    lo, hi = bounds
    if not lo <= value <= hi:
        _warn(
            UnitsWarning,
            f"{name}: {value:.4g} {unit} is outside the plausible range {lo:g}..{hi:g} {unit}: "
            f"{hint}",
        )


def check_stiffness(k_stru=None, k_ss=None, C_q=None, where: str = "") -> None:
    """Warn (UnitsWarning) for contact stiffness ``k_stru`` (N/m), joint stiffness ``k_ss``
    (N·m/rad) or joint compliance ``C_q`` (n, n) (rad/(N·m)) outside the plausible SI ranges;
    ``None`` skips a check, ``where`` prefixes the names (e.g. ``"axes."``)."""
    if k_stru is not None:
        _check_range(
            k_stru,
            f"{where}k_stru",
            "N/m",
            K_STRU_RANGE,
            "is it N/mm? give N/m (1 N/mm = 1000 N/m)",
        )
    if k_ss is not None:
        _check_range(
            k_ss,
            f"{where}k_ss",
            "N·m/rad",
            K_SS_RANGE,
            "is it N·mm/rad? give N·m/rad (100 N·mm/rad = 0.1 N·m/rad)",
        )
    if C_q is not None:
        k = 1.0 / np.diag(C_q)
        for v in sorted({float(k.min()), float(k.max())}):
            _check_range(
                v,
                f"{where}1 / diag(C_q)",
                "N·m/rad",
                K_SS_RANGE,
                "is C_q in rad/(N·mm)? give rad/(N·m)",
            )


def check_mu(mu: float, name: str = "mu") -> None:
    """Warn (PlausibilityWarning) for a friction coefficient above 5."""
    if mu > MU_MAX:
        _warn(
            PlausibilityWarning,
            f"{name}: {mu:.4g} is above {MU_MAX:g}, far beyond any real pair of materials "
            "(rubber on rubber is about 1-2); give the friction coefficient, not a percentage "
            "or an angle",
        )


def _link_box(geoms) -> tuple[np.ndarray, np.ndarray]:
    """Corners ``lo``, ``hi`` (3,), (3,) of the box in the link frame L (m) around a link's
    collision shapes (a capsule's or cylinder's axis ends and a sphere's centre padded by the
    radius, a box's corners, a mesh's vertices)."""
    pts = []
    for g in geoms:
        c, R = g.X_FG[:3, 3], g.X_FG[:3, :3]
        if g.kind is GeomKind.MESH:
            pts.append(g.vertices @ R.T + c)
            continue
        if g.kind is GeomKind.BOX:
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            pts.append((signs * g.size) @ R.T + c)
            continue
        r = g.size[0]
        ends = (
            [c] if g.kind is GeomKind.SPHERE else [c + R[:, 2] * g.size[1], c - R[:, 2] * g.size[1]]
        )
        pts += [e + r * s for e in ends for s in np.vstack([np.eye(3), -np.eye(3)])]
    P = np.vstack(pts)
    return P.min(axis=0), P.max(axis=0)


def _distance_from_link(hand, x, contact: Contact) -> tuple[float, str]:
    """Distance (m) of an explicit contact point from its link, and what it was measured to.

    A DH limb (and a tree link without collision shapes): the limb segment
    (:meth:`~synergrasp.model.hand.Hand.limb_segment`). A tree link with collision shapes: the
    box around them in the link frame (:func:`_link_box`), a bound that never exceeds the
    distance to the shapes themselves, so the check can only err towards accepting a point.
    """
    name = hand.resolve_link(contact.finger, contact.link)
    geoms = hand.link_geoms.get(name, ())
    if geoms and name not in getattr(hand, "_dh_of", {}):
        X_PL = hand.link_poses(x)[name]
        p_L = X_PL[:3, :3].T @ (contact.p_PC - X_PL[:3, 3])
        lo, hi = _link_box(geoms)
        d = float(np.linalg.norm(np.maximum(lo - p_L, 0.0) + np.maximum(p_L - hi, 0.0)))
        return d, f"collision shapes of link {name!r} (their bounding box in the link frame)"
    a, b = hand.limb_segment(x, contact.finger, contact.link)
    q, _ = nearest_point_on_segment(a, b, contact.p_PC)
    d = float(np.linalg.norm(contact.p_PC - q))
    return d, f"limb (segment {_fmt(a)} to {_fmt(b)} m; nearest limb point {_fmt(q)} m)"


def check_explicit_contact(hand, x, p_PE, contact: Contact) -> None:
    """Check an explicitly placed contact against its limb and the object centre.

    Raises :class:`~synergrasp.errors.ModelError` if ``contact.p_PC`` is farther than
    :data:`CONTACT_LINK_TOL` from the segment of its limb at posture ``x`` (n,) (rad); warns if
    the point is far from the palm or the normal points away from the centre ``p_PE`` (3,).
    """
    label = f"contact on {contact.finger!r} link {contact.link}"
    check_reach(contact.p_PC, f"{label} point")
    d, where = _distance_from_link(hand, x, contact)
    if d > CONTACT_LINK_TOL:
        raise ModelError(
            f"{label}: the point {_fmt(contact.p_PC)} m is {d:.4g} m from the {where}, farther "
            f"than {CONTACT_LINK_TOL} m; give a point on that link (m, palm frame), another link, "
            "or drop 'point' to place the contact by the nearest-point rule"
        )
    to_centre = p_PE - contact.p_PC
    if float(contact.normal @ to_centre) < 0.0:
        cos = float(contact.normal @ to_centre) / max(float(np.linalg.norm(to_centre)), 1e-300)
        _warn(
            ContactGeometryWarning,
            f"{label}: the normal {_fmt(contact.normal)} points away from the object centre "
            f"({math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.0f} deg from the direction to "
            "it); give the normal into the object (flip its sign, or the frame's third column)",
        )


def check_tau_max(tau_max) -> None:
    """Warn (UnitsWarning) for finite torque limits (n,) above :data:`TAU_MAX_PLAUSIBLE` N·m."""
    if tau_max is None:
        return
    big = np.nonzero(np.isfinite(tau_max) & (tau_max > TAU_MAX_PLAUSIBLE))[0]
    if big.size:
        _warn(
            UnitsWarning,
            f"tau_max: {float(tau_max[big[0]]):.4g} N·m at coordinate {int(big[0])} is above "
            f"{TAU_MAX_PLAUSIBLE:g} N·m, far beyond a finger joint: it looks like N·mm; give "
            "N·m (divide by 1000)",
        )


def check_size(extent: float, name: str) -> None:
    """Warn (UnitsWarning) for an object whose largest extent (m) is above
    :data:`OBJECT_SIZE_MAX` (a mesh file in mm read as m, a radius typed in mm)."""
    if extent > OBJECT_SIZE_MAX:
        _warn(
            UnitsWarning,
            f"{name}: its largest extent is {extent:.4g} m, more than {OBJECT_SIZE_MAX} m: it "
            "looks like mm; give metres (for a mesh file in mm set mesh_scale = 0.001)",
        )


def check_contact_band(tolerance: float, name: str = "tolerance") -> None:
    """Warn (UnitsWarning) for a closing's contact band (m) wider than
    :data:`CONTACT_BAND_MAX` (a band typed in mm: 0.5 for 0.5 mm)."""
    if tolerance > CONTACT_BAND_MAX:
        _warn(
            UnitsWarning,
            f"{name}: a contact band of {tolerance:.4g} m is wider than {CONTACT_BAND_MAX} m: it "
            f"looks like mm; give metres (divide by 1000: {tolerance / 1000:.4g} m)",
        )


def check_grasp(grasp) -> None:
    """Every check above on a :class:`~synergrasp.model.grasp.Grasp` (called at construction)."""
    check_reach(grasp.p_PE, "object centre")
    check_posture(grasp.hand, grasp.posture)
    check_stiffness(
        grasp.k_stru if grasp.C_s is None else None,
        grasp.k_ss if grasp.C_q is None else None,
        grasp.C_q,
    )
    check_mu(grasp.mu)
    check_tau_max(grasp.tau_max)
    for c in grasp.contacts:
        if isinstance(c, Contact):
            check_explicit_contact(grasp.hand, grasp.posture, grasp.p_PE, c)
        elif not c.nearest:
            check_explicit_contact(
                grasp.hand,
                grasp.posture,
                grasp.p_PE,
                c.resolve(grasp.hand, grasp.posture, grasp.p_PE),
            )
