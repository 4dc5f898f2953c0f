"""Closing the hand on the object along a synergy (SynGrasp's SGcloseHand, GraspIt!'s autoGrasp).

From a pre-shape ``x0`` (n,) (rad) the reference posture moves along a direction ``d`` (n,) in
the hand's coordinates (a synergy column ``S[:, k]``, or any direction), ``x <- x + h d`` on the
coordinates still moving, in steps that turn no coordinate by more than ``step`` (rad). When a
link comes within ``tolerance`` of the object (bisection on the step to put it in the band
``|distance| <= tolerance``), the coordinates that move that link stop (those with a nonzero
entry of the coupling ``C`` (``q = C x + q_0``) in the rows of the joints that move the link:
a DH finger's joints 1..l for limb l, a tree link's ``hand.tree.moving_joints(link)``); the
finger's distal joints go on closing until their own links touch, as in GraspIt!'s autoGrasp. A
link that no coordinate moves (the palm) stops nothing. A coordinate also stops at its limit:
``limits`` (n, 2) (rad), by default ``hand.coordinate_limits`` (a model file's joint limits; none
for a DH hand), and in any case ``max_travel`` from the pre-shape (default pi/2: a DH hand has no
joint limits of its own, and a quarter turn of any coordinate from the pre-shape is beyond the
finger's closing range); a pre-shape outside its limits is not moved further out. The closing
ends when every coordinate that ``d`` moves has stopped.

The closing sign: ``d`` and ``-d`` are tried over a small step (``step``) and the one along which
the shapes of the links ``d`` moves (their frames' origins, a capsule's midpoint) come closer, summed, to
the object's centre is taken (``sign`` forces one). Centres rather than signed distances,
because a penetrating pre-shape's depths (EPA) are not smooth enough to give the sign.

A pre-shape that already penetrates the object (Santello's mean posture is half closed, and a
sphere of 30-40 mm does not fit between its fingertips) is first opened: all of ``d``'s
coordinates move the opening way, in the same steps, until no finger link is within the
tolerance (GraspIt!'s open-then-close); the closing starts from there. Only links that the
closing moves count (a palm inside the object is reported by the contacts, not opened).

Coupled coordinates are stopped together: with the paradigmatic hand's coupling, the little
finger's absolute abduction is ring abduction RA + LA, so the ring finger touching stops RA, and
the little finger's abduction with it.

The reference posture may be driven on past contact afterwards (the paper's preload); the grasp
built from the result is the softly underactuated model at the touching posture.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..checks import check_array, check_positive, check_vector
from ..errors import InputError
from ..model.contacts import ContactType
from ..model.hand import Hand
from ..model.sanity import check_contact_band
from ..model.tree import KinematicTree
from .field import shape_centres
from .links import LinkShape
from .search import TOLERANCE, GeometryContacts, contacts_from_geometry, link_distances
from .shapes import GraspObject

#: Largest turn (rad) of any coordinate in one step (0.5 deg).
STEP = np.deg2rad(0.5)
#: Default travel limit (rad) of each coordinate from the pre-shape.
MAX_TRAVEL = np.pi / 2
_BISECTIONS = 50


@dataclass(frozen=True)
class ClosingResult:
    """The closed hand.

    Attributes
    ----------
    posture : ndarray (n,)
        Final coordinates (rad).
    contacts : GeometryContacts
        Contacts and link distances at ``posture``.
    touched : tuple of str
        Links in the order they touched.
    stopped_by : tuple of str, length n
        Why each coordinate stopped: a link's name, ``"limit"``, or ``""`` (not moved by ``d``).
    sign : int
        The closing sign (+1 or -1) applied to ``d``.
    travel : ndarray (n,)
        ``posture - x0`` (rad).
    opened : ndarray (n,)
        The posture the closing started from (rad): ``x0``, or ``x0`` opened if it penetrated.
    evaluations : int
        Number of postures whose link distances were computed.
    """

    posture: np.ndarray
    contacts: GeometryContacts
    touched: tuple[str, ...]
    stopped_by: tuple[str, ...]
    sign: int
    travel: np.ndarray
    opened: np.ndarray
    evaluations: int

    @property
    def limited(self) -> tuple[int, ...]:
        """Indices of the coordinates that stopped at a limit, not on a contact."""
        return tuple(i for i, s in enumerate(self.stopped_by) if s == "limit")


def _drivers(hand: Hand, s: LinkShape) -> np.ndarray:
    """Boolean (n,): the coordinates that move link shape ``s`` (none for the palm)."""
    return link_drivers(hand, s.finger, s.link)


def link_drivers(hand: Hand, finger: str | None, link) -> np.ndarray:
    """Boolean (n,): the coordinates that move the link of a shape with ``finger``, ``link``."""
    if isinstance(link, str):  # a tree link, named by itself (the palm's too)
        tree = cast(KinematicTree, hand.tree)  # set by Hand.__post_init__ for every hand
        rows = cast(np.ndarray, hand.coupling)[tree.moving_joints(link)]
    elif finger is None or link is None:
        return np.zeros(hand.n, bool)
    else:
        sl = hand.joint_slice(finger)
        rows = cast(np.ndarray, hand.coupling)[sl][:link]  # an array after Hand.__post_init__
    return np.any(rows != 0.0, axis=0)


def prepare(hand: Hand, x0, direction, tolerance, limits, max_travel, step, trusted=False):
    """The checked pre-shape ``x`` (n,), the direction ``d`` scaled to ``max |d_i| = 1``, the
    tolerance, step and the bounds ``lo``, ``hi`` (n,) of each coordinate (module docstring).
    ``trusted``: ``limits`` is ``hand.coordinate_limits`` or was checked already."""
    x = hand.check_coordinates(x0, "pre-shape").copy()
    d = check_vector(direction, "closing direction", hand.n)
    if not np.any(d != 0):
        raise InputError("closing direction: expected a nonzero direction, got all zeros")
    d = d / np.max(np.abs(d))
    tol = check_band(tolerance)
    step, max_travel = check_positive(step, "step"), check_positive(max_travel, "max_travel")
    lo, hi = x - max_travel, x + max_travel
    if limits is None:
        L = hand.coordinate_limits
    else:
        L = limits if trusted else check_array(limits, "limits", (hand.n, 2))
    lo, hi = np.minimum(np.maximum(lo, L[:, 0]), x), np.maximum(np.minimum(hi, L[:, 1]), x)
    return x, d, tol, step, lo, hi


def check_band(tolerance) -> float:
    """The contact band ``tolerance`` (m) checked: positive, and a warning when it looks like mm
    (:func:`~synergrasp.model.sanity.check_contact_band`)."""
    tol = check_positive(tolerance, "tolerance")
    check_contact_band(tol)
    return tol


def sign_postures(x, d, step: float) -> np.ndarray:
    """The two postures (2, n) ``x + step d`` and ``x - step d`` the closing sign compares."""
    return np.array([x + sg * step * d for sg in (1, -1)])


def pick_sign(C, names, centre, driven) -> int:
    """The closing sign (module docstring) from the shapes' centres ``C`` (2, S, 3) at the
    :func:`sign_postures`: the sign whose driven shapes are nearer the object's centre."""
    keep = np.array([name in driven for name in names], bool)
    tot = [sum(np.linalg.norm(C[k][keep].reshape(-1, 3) - centre, axis=1).tolist()) for k in (0, 1)]
    return 1 if tot[0] <= tot[1] else -1


def penetration_error(max_travel: float) -> InputError:
    """The error of a pre-shape that opening by ``max_travel`` (rad) does not free."""
    return InputError(
        f"closing: the pre-shape penetrates the object and opening by {max_travel:.3g} rad "
        "does not free it; move the object away from the hand"
    )


def check_sign(sign) -> None:
    if sign not in (1, -1):
        raise InputError(f"closing sign: expected +1 or -1, got {sign!r}")


def close_hand(
    hand: Hand,
    shapes: Callable[[np.ndarray], Sequence[LinkShape]],
    obj: GraspObject,
    x0,
    direction,
    tolerance: float = TOLERANCE,
    contact_type=ContactType.HARD_FINGER,
    limits=None,
    max_travel: float = MAX_TRAVEL,
    step: float = STEP,
    sign: int | None = None,
    method: str = "batched",
) -> ClosingResult:
    """Close ``hand`` from ``x0`` along ``direction`` until its links touch ``obj``.

    Parameters
    ----------
    hand : Hand
        Gives the coupling that says which coordinates move which link.
    shapes : callable
        ``shapes(x) -> sequence of LinkShape`` in P (a :class:`~.links.CapsuleLinks` or
        :class:`~.links.ModelLinks`).
    obj : GraspObject
    x0 : array_like (n,)
        Pre-shape (rad).
    direction : array_like (n,)
        Closing direction in the coordinates (rad per unit travel), e.g. a synergy column.
    tolerance : float
        Contact band (m): a link touches within ``tolerance`` of the surface, either side.
    contact_type : ContactType or str
    limits : array_like (n, 2), optional
        Lower and upper bound (rad) of each coordinate; default ``hand.coordinate_limits``.
    max_travel : float
        Largest move (rad) of any coordinate from ``x0``.
    step : float
        Largest turn (rad) of any coordinate per step.
    sign : {+1, -1}, optional
        Force the closing sign (default: chosen, see the module docstring).
    method : {"batched", "steps"}
        ``"steps"`` takes the steps one posture at a time; ``"batched"`` (default,
        :mod:`.closing_batched`) computes the same steps and bisections ahead in batches of
        postures and gives the same result (the same decisions on the same postures).

    Returns
    -------
    ClosingResult
    """
    if method == "batched":
        from .closing_batched import close_batched

        args = (hand, shapes, obj, x0, direction, tolerance, contact_type, limits, max_travel)
        return close_batched(*args, step, sign)
    if method != "steps":
        raise InputError(f"closing method: expected 'batched' or 'steps', got {method!r}")
    x, d, tol, step, lo, hi = prepare(hand, x0, direction, tolerance, limits, max_travel, step)
    x_start = x.copy()
    count = [0]

    def dist(xx):
        count[0] += 1
        return link_distances(shapes(xx), obj)

    drivers: dict[str, np.ndarray] = {}
    for s in shapes(x):  # a link with several shapes: any of them names its drivers
        drivers[s.name] = drivers.get(s.name, np.zeros(hand.n, bool)) | _drivers(hand, s)
    driven = {name for name, drv in drivers.items() if np.any(drv & (d != 0))}  # d moves them

    if sign is None:
        sign = pick_sign(*shape_centres(shapes, sign_postures(x, d, step)), obj.centre, driven)
    check_sign(sign)
    d = sign * d
    moving = d != 0

    def clear(lds):
        return all(ld.distance > tol for ld in lds if ld.name in driven)

    while not clear(dist(x)):  # open a penetrating pre-shape first
        if np.any((x - step * d < lo - 1e-12) | (x - step * d > hi + 1e-12)):
            raise penetration_error(max_travel)
        x = x - step * d
    x_open = x.copy()
    stopped = [""] * hand.n
    touched: list[str] = []

    def stop_touching(lds):
        for ld in lds:
            if ld.distance <= tol and ld.name not in touched:
                drv = drivers[ld.name] & moving
                touched.append(ld.name)
                for j in np.flatnonzero(drv):
                    stopped[j] = ld.name
                moving[drv] = False

    stop_touching(dist(x))
    while np.any(moving):
        v = np.where(moving, d, 0.0)
        # the largest step to the nearest limit of a moving coordinate
        room = np.where(v > 0, hi - x, np.where(v < 0, x - lo, np.inf)) / np.abs(np.where(v, v, 1))
        h = min(step, float(np.min(room)))
        active = {n for n, drv in drivers.items() if np.any(drv & moving)}

        def g(s, x=x, v=v, active=active):
            lds = dist(x + s * v)
            return min((ld.distance for ld in lds if ld.name in active), default=np.inf), lds

        gh, lds = g(h)
        if gh <= tol:
            if gh < -tol:  # passed through the band: bisect back into it
                a, b = 0.0, h
                for _ in range(_BISECTIONS):
                    m = 0.5 * (a + b)
                    gm, lds_m = g(m)
                    if gm > tol:
                        a = m
                    elif gm < -tol:
                        b = m
                    else:
                        h, lds = m, lds_m
                        break
                else:
                    h, lds = b, g(b)[1]
            x = x + h * v
            stop_touching(lds)
        else:
            x = x + h * v
        at_limit = moving & (((v > 0) & (x >= hi - 1e-12)) | ((v < 0) & (x <= lo + 1e-12)))
        for j in np.flatnonzero(at_limit):
            stopped[j] = "limit"
        moving[at_limit] = False
    result = contacts_from_geometry(shapes(x), obj, tol, contact_type)
    return ClosingResult(
        x, result, tuple(touched), tuple(stopped), int(sign), x - x_start, x_open, count[0] + 1
    )
