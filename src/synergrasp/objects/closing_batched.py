"""The closing of :mod:`.closing`, its steps and bisections computed ahead, a population at once.

:func:`~.closing.close_hand` with ``method="steps"`` takes one step (or one bisection) at a
time and computes the link distances of each posture as it reaches it: about 100 postures per
candidate, each a forward kinematics and some 15 distance queries, one after the other.
:func:`close_many` makes the same decisions on the same postures for B candidates (pre-shapes
and object poses), but computes postures ahead of need, all candidates' in one batch
(:class:`~.field.LinkField`: one batched forward kinematics and the closed-form distances of
:mod:`.distance` on arrays):

- between two *events* (a link touching, a coordinate reaching its limit) the coordinates that
  move, the direction ``v`` and the links that count do not change, so the steps
  ``x_k = x_{k-1} + h_k v`` up to the first that reaches a limit are known in advance (the same
  floating-point sums the stepping makes, ``h_k = min(step, room)``);
- a step can be an event only if a moving link is within the tolerance there; a link's
  distance changes by no more than its points move, and a move of the joints by ``dq`` moves
  no point of a capsule by more than ``sum_j |dq_j| R_j`` (:meth:`~.links.CapsuleLinks.reach`,
  :meth:`~.field.LinkField.motion`), so from the last posture whose distances are known the
  steps where every moving link's lower bound stays above the tolerance are skipped, and the
  next :data:`AHEAD` steps from the first one that might be an event are computed at once
  (:data:`CHUNK` steps at a time for a link-shape source without that bound); the first step
  whose nearest moving link is within the tolerance is the event;
- the bisection that puts a link back into the band after a step passed through it visits the
  midpoints ``m = (a + b) / 2`` of a binary tree whose branch each distance decides; the
  :data:`DEPTH` levels of that tree below the current bracket are computed at once (the same
  expressions the bisection evaluates) and the bisection walks through them.

Each candidate's closing is a generator that yields the postures it needs and is sent their
distances; :func:`close_many` runs the B generators side by side, one batched distance call per
round. Postures beyond an event are computed and not used, skipped ones are never computed;
the decisions, and so the closed posture, touched links and contacts, are the stepping's
(``tests/test_closing_batched.py``).
"""

from __future__ import annotations

from collections.abc import Generator, Sequence

import numpy as np

from ..checks import check_array
from ..errors import InputError
from ..model.contacts import ContactType
from ..model.hand import Hand
from .closing import (
    _BISECTIONS,
    MAX_TRAVEL,
    STEP,
    ClosingResult,
    check_sign,
    link_drivers,
    pick_sign,
    prepare,
    sign_postures,
)
from .field import LinkField
from .search import closed_contacts
from .shapes import GraspObject

#: Steps computed ahead per batch when opening, and when no bound on the links' motion is
#: known (a generic link-shape source).
CHUNK = 8
#: Steps computed per batch from the first one where a link may be in the band.
AHEAD = 4
#: Levels of the bisection tree computed ahead per batch (2^DEPTH - 1 midpoints).
DEPTH = 2
_LIMIT_TOL = 1e-12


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


def _bisect(base, v, h: float, row_h, active, tol: float):
    """The stepping's bisection of ``[0, h]`` into the band (a generator: yields postures,
    is sent their distances); returns the step taken and its distances."""
    a, b = 0.0, h
    has_active = bool(active.any())
    rows: dict[tuple[float, float], np.ndarray] = {}
    last = {b: row_h}
    for _ in range(_BISECTIONS):
        if (a, b) not in rows:
            nodes = _tree(a, b, DEPTH)
            D = yield np.array([base + m * v for _, _, m in nodes])
            for (lo, hi, _), r in zip(nodes, D, strict=True):
                rows[(lo, hi)] = r
        row = rows[(a, b)]
        m = 0.5 * (a + b)
        last[m] = row
        gm = float(row[active].min()) if has_active else np.inf
        if gm > tol:
            a = m
        elif gm < -tol:
            b = m
        else:
            return m, row
    return b, last[b]


def _closing(
    hand: Hand, field: LinkField, drv, obj: GraspObject, x0, direction, tol_args, sign
) -> Generator[tuple[str, np.ndarray], np.ndarray, tuple]:
    """One candidate's closing (module docstring): yields ``("d", X)`` (postures whose link
    distances it needs) or ``("c", X)`` (whose shape centres); returns the closed posture,
    touched links, stops, sign, pre-shape and opened posture."""
    x, d, tol, step, lo, hi = prepare(hand, x0, direction, *tol_args)
    x_start = x.copy()
    driven_mask = np.any(drv & (d != 0), axis=1)
    if sign is None:
        C, names = yield ("c", sign_postures(x, d, step))
        driven = {n for n, m in zip(field.names, driven_mask, strict=True) if m}
        sign = pick_sign(C, names, obj.centre, driven)
    check_sign(sign)
    d = sign * d
    moving = d != 0

    D_x = None
    n_ahead = 1  # most pre-shapes are clear: ask for the pre-shape alone first
    while D_x is None:  # open a penetrating pre-shape first
        X = _steps(x, -(step * d), n_ahead)
        D = yield ("d", X[:-1])
        clear = np.asarray((D[:, driven_mask] > tol).all(axis=1))  # (K,) for the type checker
        out = np.asarray(((X[1:] < lo - _LIMIT_TOL) | (X[1:] > hi + _LIMIT_TOL)).any(axis=1))
        stop = clear | out
        if not stop.any():
            x, n_ahead = X[-1], CHUNK
            continue
        k = int(stop.argmax())
        if not clear[k]:
            raise InputError(
                f"closing: the pre-shape penetrates the object and opening by {tol_args[2]:.3g} "
                "rad does not free it; move the object away from the hand"
            )
        x, D_x = X[k], D[k]
    x_open = x.copy()
    stopped = [""] * hand.n
    touched: list[str] = []

    def stop_touching(row):
        for i in (row <= tol).nonzero()[0].tolist():
            name = field.names[i]
            if name not in touched:
                hit = drv[i] & moving
                touched.append(name)
                for j in hit.nonzero()[0].tolist():
                    stopped[j] = name
                moving[hit] = False

    stop_touching(D_x)
    lb = D_x  # a lower bound (L,) of every link's distance at x (exact where just computed)
    while moving.any():
        v = np.where(moving, d, 0.0)
        active = (drv & moving).any(axis=1)
        X, bases, hs = _path(x, v, step, lo, hi, moving)
        i, event = 0, False
        while i < len(X) and not event:
            if field.reach is not None:  # skip the steps where no moving link can be in band
                M = field.motion(x, X[i:])
                maybe = (lb[active] - M[:, active]).min(axis=1, initial=np.inf) <= tol
                if not maybe.any():
                    lb = lb - M[-1]
                    x, i = X[-1], len(X)
                    break
                i += int(maybe.argmax())
            sel = slice(i, min(i + (CHUNK if field.reach is None else AHEAD), len(X)))
            D = yield ("d", X[sel])
            G = np.where(active, D, np.inf).min(axis=1)
            in_band = G <= tol
            if in_band.any():
                first = int(in_band.argmax())
                k = i + first
                x, row = X[k], D[first]
                if G[first] < -tol:  # passed through the band: bisect back into it
                    gen = _bisect(bases[k], v, float(hs[k]), row, active, tol)
                    h, row = yield from _tagged(gen)
                    x = bases[k] + h * v
                stop_touching(row)
                lb, event = row, True
            else:
                x, lb, i = X[sel][-1], D[-1], sel.stop
        at_limit = moving & (
            ((v > 0) & (x >= hi - _LIMIT_TOL)) | ((v < 0) & (x <= lo + _LIMIT_TOL))
        )
        for j in at_limit.nonzero()[0].tolist():
            stopped[j] = "limit"
        moving[at_limit] = False
    return x, tuple(touched), tuple(stopped), int(sign), x_start, x_open


def _path(x, v, step: float, lo, hi, moving):
    """The stepping's postures from ``x`` along ``v`` up to the first that reaches a limit:
    ``X`` (K, n), each step's start ``bases`` (K, n) and length ``hs`` (K,) (the same sums
    ``x + h v`` with ``h = min(step, room)`` the stepping makes)."""
    absv = np.abs(np.where(v, v, 1))
    room0 = float(np.min(np.where(v > 0, hi - x, np.where(v < 0, x - lo, np.inf)) / absv))
    K = int(min(room0 / step, 1e6)) + 3
    X = _steps(x, step * v, K)
    bases = X[:-1]
    room = np.min(np.where(v > 0, hi - bases, np.where(v < 0, bases - lo, np.inf)) / absv, axis=1)
    hs = np.full(K, step)
    short = room < step
    if short.any():  # the step to the nearest limit, and none after it
        k = int(short.argmax())
        hs[k] = room[k]
        X = X[: k + 2].copy()
        X[k + 1] = bases[k] + room[k] * v
    X = X[1:]
    lim = moving & (((v > 0) & (X >= hi - _LIMIT_TOL)) | ((v < 0) & (X <= lo + _LIMIT_TOL)))
    first = lim.any(axis=1)
    n = int(first.argmax()) + 1 if first.any() else len(X)
    return X[:n], bases[:n], hs[:n]


def _steps(x, dx, K: int) -> np.ndarray:
    """``x, x + dx, x + dx + dx, ...`` (K + 1, n): the stepping's running sums."""
    X = np.empty((K + 1, len(x)))
    X[0], X[1:] = x, dx
    return np.add.accumulate(X, axis=0, out=X)


def _tagged(gen):
    """Pass a generator's bare posture requests on as ``("d", X)``; return its value."""
    try:
        req = next(gen)
        while True:
            req = gen.send((yield ("d", req)))
    except StopIteration as stop:
        return stop.value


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
    field = LinkField(hand, shapes, objs, X0[0], float(tolerance))
    drv = np.array(
        [link_drivers(hand, f, lk) for f, lk in zip(field.fingers, field.links, strict=True)]
    ).reshape(len(field.names), hand.n)
    if limits is None:  # once for all candidates
        limits = hand.coordinate_limits
    else:
        limits = check_array(limits, "limits", (hand.n, 2))
    tol_args = (tolerance, limits, max_travel, step, True)
    out: list = [None] * len(X0)
    gens, reqs, counts = {}, {}, [1] * len(X0)

    def advance(i, value):
        try:
            req = next(gens[i]) if value is None else gens[i].send(value)
        except StopIteration as stop:
            out[i] = stop.value
            reqs.pop(i, None)
        except InputError as exc:
            out[i] = exc
            reqs.pop(i, None)
        else:
            reqs[i] = req
            counts[i] += len(req[1])

    for i, x0 in enumerate(X0):
        gens[i] = _closing(hand, field, drv, objs[i], x0, direction, tol_args, sign)
        advance(i, None)
    while reqs:
        answers: dict[int, object] = {}
        for kind in ("d", "c"):
            ids = [i for i, (k, _) in reqs.items() if k == kind]
            if not ids:
                continue
            X = np.concatenate([reqs[i][1] for i in ids])
            rows = np.repeat(ids, [len(reqs[i][1]) for i in ids])
            if kind == "d":
                D, cut = field.distances(X, rows), np.cumsum([len(reqs[i][1]) for i in ids])
                answers.update(zip(ids, np.split(D, cut[:-1]), strict=True))
            else:
                C, names = field.centres(X)
                answers.update((i, (C[2 * j : 2 * j + 2], names)) for j, i in enumerate(ids))
        for i, ans in answers.items():
            advance(i, ans)
    done = [i for i, r in enumerate(out) if isinstance(r, tuple)]
    finals = field.link_distances(np.array([out[i][0] for i in done]), done) if done else []
    for i, links in zip(done, finals, strict=True):
        x, touched, stopped, sg, x_start, x_open = out[i]
        gc = closed_contacts(links, float(tolerance), t)
        out[i] = ClosingResult(x, gc, touched, stopped, sg, x - x_start, x_open, counts[i])
    return out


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
