"""The closing of :mod:`.closing` for a population of candidates at once, the same decisions.

:func:`~.closing.close_hand` with ``method="steps"`` takes one step (or one bisection) at a
time and computes the link distances of each posture as it reaches it: about 100 postures per
candidate, each a forward kinematics and some 15 distance queries, one after the other.
:func:`close_many` makes the same decisions on the same postures for B candidates (pre-shapes
and object poses), but advances all B closings in lockstep (:mod:`.lockstep`: each round, the
postures every candidate needs, all candidates' in one batch of :class:`~.field.LinkField`
(one batched forward kinematics and the closed-form distances of :mod:`.distance` on arrays),
and the decisions taken on arrays over all candidates):

- between two *events* (a link touching, a coordinate reaching its limit) the coordinates that
  move, the direction ``v`` and the links that count do not change, so the steps
  ``x_k = x_{k-1} + h_k v`` up to the first that reaches a limit are known in advance (the same
  floating-point sums the stepping makes, ``h_k = min(step, room)``);
- a step can be an event only if a moving link is within the tolerance there; a link's
  distance changes by no more than its points move, and a move of the joints by ``dq`` moves
  no point of a capsule by more than ``sum_j |dq_j| R_j`` (:meth:`~.links.CapsuleLinks.reach`,
  :meth:`~.field.LinkField.motion`), so from the last posture whose distances are known the
  steps where every moving link's lower bound stays above the tolerance are skipped, and the
  next steps from the first one that might be an event are computed at once; the first step
  whose nearest moving link is within the tolerance is the event;
- the bisection that puts a link back into the band after a step passed through it visits the
  midpoints ``m = (a + b) / 2`` of a binary tree whose branch each distance decides; the levels
  of that tree below the current bracket are computed at once (the same expressions the
  bisection evaluates) and walked level by level.

Postures beyond an event are computed and not used, skipped ones are never computed;
the decisions, and so the closed posture, touched links and contacts, are the stepping's
(``tests/test_closing_batched.py``).

On :class:`~.field.LinkField`'s fast path (a DH hand's capsules against a primitive) the
closings are not taken in lockstep but one after another in C (:mod:`.closing_compiled`, the
same decisions and postures bit for bit); the lockstep takes every other case.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..checks import check_array, check_positive, check_vector
from ..errors import InputError
from ..model.contacts import ContactType
from ..model.hand import Hand
from .closing import MAX_TRAVEL, STEP, ClosingResult, check_band, check_sign, link_drivers
from .closing_compiled import CompiledRun, applies
from .field import LinkField
from .lockstep import LIMIT, NONE, Lockstep
from .search import closed_contacts_many
from .shapes import GraspObject


def close_many(
    hand: Hand,
    shapes,
    objs: Sequence[GraspObject],
    X0,
    direction,
    tolerance,
    contact_type=ContactType.HARD_FINGER,
    limits=None,
    max_travel: float = MAX_TRAVEL,
    step: float = STEP,
    sign: int | None = None,
) -> list[ClosingResult | InputError]:
    """Close the hand from each pre-shape ``X0[i]`` (B, n) on the object ``objs[i]`` (the same
    shape at B poses), as :func:`~.closing.close_hand` does one by one (same parameters);
    a candidate whose closing fails gets its :class:`~synergrasp.errors.InputError` instead."""
    X0 = check_array(np.atleast_2d(np.asarray(X0, float)), "pre-shapes", (None, hand.n))
    if len(objs) != len(X0):
        raise InputError(
            f"objects: expected one per pre-shape ({len(X0)}), got {len(objs)}; pass the object "
            "at each candidate's pose"
        )
    t = ContactType.parse(contact_type)
    if limits is None:  # once for all candidates
        limits = hand.coordinate_limits
    else:
        limits = check_array(limits, "limits", (hand.n, 2))
    try:  # the checks of closing.prepare, once: a bad argument fails every candidate
        d = check_vector(direction, "closing direction", hand.n)
        if not np.any(d != 0):
            raise InputError("closing direction: expected a nonzero direction, got all zeros")
        step = check_positive(step, "step")
        max_travel = check_positive(max_travel, "max_travel")
        tol = check_band(tolerance)
        if sign is not None:
            check_sign(sign)
    except InputError as exc:
        return [exc] * len(X0)
    d = d / np.max(np.abs(d))
    lo, hi = X0 - max_travel, X0 + max_travel  # closing.prepare's bounds, all at once
    lo = np.minimum(np.maximum(lo, limits[:, 0]), X0)
    hi = np.maximum(np.minimum(hi, limits[:, 1]), X0)
    field = LinkField(hand, shapes, objs, X0[0], tol)
    drv = _drivers(hand, shapes, field)
    rows = np.arange(len(X0))
    centre = np.array([o.centre for o in objs]).reshape(len(X0), 3)
    args = (field, drv, X0, d, lo, hi, tol, step, max_travel, centre)
    if applies(field):  # the whole closing of each candidate in C (:mod:`.closing_compiled`)
        run = CompiledRun(*args, sign)
    else:
        run = Lockstep(*args)
        run.start(rows, sign)
        run.run(rows)
    out: list = list(map(run.errors.get, range(len(X0))))
    done = [i for i, e in enumerate(out) if e is None]
    finals = field.link_distances(run.x[done], done) if done else []
    names = np.array(("limit", "", *field.names), object)
    closed = closed_contacts_many(finals, tol, t)
    st = run.stopped[done]
    stops = names[np.where(st == LIMIT, 0, np.where(st == NONE, 1, st + 2))].tolist()
    touch, travel = run.touch[done].tolist(), run.x[done] - run.x_start[done]
    for j, (i, gc) in enumerate(zip(done, closed, strict=True)):
        ev = touch[j]  # the links in the order they touched (link order within an event)
        order = sorted((k for k, e in enumerate(ev) if e >= 0), key=ev.__getitem__)
        out[i] = ClosingResult(
            run.x[i].copy(),
            gc,
            tuple(field.names[k] for k in order),
            tuple(stops[j]),
            int(run.sign[i]),
            travel[j],
            run.x_open[i].copy(),
            int(run.counts[i]),
        )
    return out


def _drivers(hand: Hand, shapes, field: LinkField) -> np.ndarray:
    """The coordinates that move each link of ``field`` (L, n) bool
    (:func:`~.closing.link_drivers`), kept on the link-shape source for its hand and links."""
    key = (field.names, field.fingers, field.links)
    cache = getattr(shapes, "__dict__", {}).get("_drivers")
    if cache is not None and cache[0] is hand and cache[1] == key:
        return cache[2]
    drv = np.array(
        [link_drivers(hand, f, lk) for f, lk in zip(field.fingers, field.links, strict=True)],
        bool,
    ).reshape(len(field.names), hand.n)  # bool also without links
    drv.flags.writeable = False
    if hasattr(shapes, "__dict__"):
        object.__setattr__(shapes, "_drivers", (hand, key, drv))
    return drv


def close_batched(
    hand, shapes, obj, x0, direction, tolerance, contact_type, limits, max_travel, step, sign
) -> ClosingResult:
    """:func:`~.closing.close_hand` of one candidate through :func:`close_many`."""
    args = (tolerance, contact_type, limits, max_travel, step, sign)
    x0 = hand.check_coordinates(x0, "pre-shape")
    (res,) = close_many(hand, shapes, [obj], x0[None], direction, *args)
    if isinstance(res, InputError):
        raise res
    return res
