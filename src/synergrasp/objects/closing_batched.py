"""The closing of :mod:`.closing`, with its steps and bisections computed ahead in batches.

:func:`~.closing.close_hand` with ``method="steps"`` takes one step (or one bisection) at a
time and computes the link distances of each posture as it reaches it: about 100 postures per
candidate, each a forward kinematics and some 15 distance queries, one after the other.
:func:`close_batched` makes the same decisions on the same postures, but computes the postures
ahead of need in batches (:class:`~.field.LinkField`: one batched forward kinematics and the
closed-form distances of :mod:`.distance` on arrays):

- between two *events* (a link touching, a coordinate reaching its limit) the coordinates that
  move, the direction ``v`` and the links that count do not change, so the next :data:`CHUNK`
  steps ``x_k = x_{k-1} + h_k v`` are known in advance (the same floating-point sums the
  stepping makes, ``h_k = min(step, room)``, stopping at the first step that reaches a limit);
  their distances are computed at once and the first step whose nearest moving link is within
  the tolerance is the event;
- the bisection that puts a link back into the band after a step passed through it visits the
  midpoints ``m = (a + b) / 2`` of a binary tree whose branch each distance decides; the
  :data:`DEPTH` levels of that tree below the current bracket are computed at once (the same
  expressions the bisection evaluates) and the bisection is then walked through them.

Postures beyond an event are computed and not used (a chunk is cheap next to 16 sequential
calls); the decisions, and so the closed posture, touched links and contacts, are those of the
stepping (``tests/test_closing_batched.py`` compares the two on seeded candidates).
"""

from __future__ import annotations

import numpy as np

from ..model.contacts import ContactType
from ..model.hand import Hand
from .closing import _BISECTIONS, ClosingResult, closing_sign, link_drivers, prepare
from .field import LinkField
from .search import geometry_contacts
from .shapes import GraspObject

#: Steps computed ahead per batch.
CHUNK = 16
#: Levels of the bisection tree computed ahead per batch (2^DEPTH - 1 midpoints).
DEPTH = 3


def _tree(a: float, b: float, depth: int) -> list[tuple[float, float, float]]:
    """``(a, b, m)`` of the bisection tree's nodes below ``(a, b)``, ``depth`` levels."""
    out, level = [], [(a, b)]
    for _ in range(depth):
        nxt = []
        for lo, hi in level:
            m = 0.5 * (lo + hi)
            out.append((lo, hi, m))
            nxt += [(lo, m), (m, hi)]
        level = nxt
    return out


def close_batched(
    hand: Hand,
    shapes,
    obj: GraspObject,
    x0,
    direction,
    tolerance,
    contact_type,
    limits,
    max_travel,
    step,
    sign,
) -> ClosingResult:
    """:func:`~.closing.close_hand` (same parameters and result), postures batched (module
    docstring)."""
    from ..errors import InputError

    x, d, tol, step, lo, hi = prepare(hand, x0, direction, tolerance, limits, max_travel, step)
    x_start = x.copy()
    field = LinkField(hand, shapes, obj, x, tol)
    drv = np.array(
        [link_drivers(hand, f, lk) for f, lk in zip(field.fingers, field.links, strict=True)]
    )
    drv = drv.reshape(len(field.names), hand.n)
    driven_mask = np.any(drv & (d != 0), axis=1)
    driven = {n for n, m in zip(field.names, driven_mask, strict=True) if m}
    sign = closing_sign(field.centres, obj, x, d, step, driven, sign)
    d = sign * d
    moving = d != 0

    # open a penetrating pre-shape first (the stepping's loop, CHUNK postures at a time)
    D_x = None
    while D_x is None:
        X = [x]
        for _ in range(CHUNK - 1):
            X.append(X[-1] - step * d)
        D = field.distances(np.array(X))
        for k in range(len(X)):
            if np.all(D[k][driven_mask] > tol):
                x, D_x = X[k], D[k]
                break
            nxt = X[k] - step * d
            if np.any((nxt < lo - 1e-12) | (nxt > hi + 1e-12)):
                raise InputError(
                    f"closing: the pre-shape penetrates the object and opening by "
                    f"{max_travel:.3g} rad does not free it; move the object away from the hand"
                )
        else:
            x = X[-1] - step * d
    x_open = x.copy()
    stopped = [""] * hand.n
    touched: list[str] = []

    def stop_touching(row):
        for i in np.flatnonzero(row <= tol):
            name = field.names[i]
            if name not in touched:
                hit = drv[i] & moving
                touched.append(name)
                for j in np.flatnonzero(hit):
                    stopped[j] = name
                moving[hit] = False

    stop_touching(D_x)
    while np.any(moving):
        v = np.where(moving, d, 0.0)
        active = np.any(drv & moving, axis=1)

        def g(row, active=active):
            return float(np.min(row[active])) if np.any(active) else np.inf

        bases, hs, X = [], [], []
        xk = x
        for _ in range(CHUNK):
            room = np.where(v > 0, hi - xk, np.where(v < 0, xk - lo, np.inf))
            h = min(step, float(np.min(room / np.abs(np.where(v, v, 1)))))
            bases.append(xk)
            hs.append(h)
            xk = xk + h * v
            X.append(xk)
            if np.any(moving & (((v > 0) & (xk >= hi - 1e-12)) | ((v < 0) & (xk <= lo + 1e-12)))):
                break
        D = field.distances(np.array(X))
        for k in range(len(X)):
            gh = g(D[k])
            x = X[k]
            if gh <= tol:
                row = D[k]
                if gh < -tol:  # passed through the band: bisect back into it
                    h, row = _bisect(field, bases[k], v, hs[k], D[k], g, tol)
                    x = bases[k] + h * v
                stop_touching(row)
                break
        at_limit = moving & (((v > 0) & (x >= hi - 1e-12)) | ((v < 0) & (x <= lo + 1e-12)))
        for j in np.flatnonzero(at_limit):
            stopped[j] = "limit"
        moving[at_limit] = False
    result = geometry_contacts(field.link_distances(x), tol, ContactType.parse(contact_type))
    return ClosingResult(
        x,
        result,
        tuple(touched),
        tuple(stopped),
        int(sign),
        x - x_start,
        x_open,
        field.evaluated,
    )


def _bisect(field: LinkField, base, v, h: float, row_h, g, tol: float):
    """The stepping's bisection of ``[0, h]`` (``g(row)``: the nearest moving link's distance)
    into the band, :data:`DEPTH` levels of midpoints at a time: the step taken and its row."""
    a, b = 0.0, h
    rows: dict[tuple[float, float], np.ndarray] = {}
    last = {b: row_h}
    for _ in range(_BISECTIONS):
        key = (a, b)
        if key not in rows:
            nodes = _tree(a, b, DEPTH)
            D = field.distances(np.array([base + m * v for _, _, m in nodes]))
            for (lo, hi, _), r in zip(nodes, D, strict=True):
                rows[(lo, hi)] = r
        row = rows[key]
        m = 0.5 * (a + b)
        last[m] = row
        gm = g(row)
        if gm > tol:
            a = m
        elif gm < -tol:
            b = m
        else:
            return m, row
    return b, last[b]
