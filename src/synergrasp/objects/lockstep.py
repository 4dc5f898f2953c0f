"""The engine of :func:`~.closing_batched.close_many`: B closings advanced in lockstep on arrays.

Each candidate's closing is the stepping of :func:`~.closing.close_hand` (``method="steps"``):
open a penetrating pre-shape, then segments between *events* (a link entering the contact
band, a coordinate reaching its limit), each a path of steps ``x_k = x_{k-1} + h_k v`` (the
same floating-point running sums, ``h_k = min(step, room)``) whose first step with a moving
link in the band is the event, bisected back into the band if the step passed through it.
Here every candidate's state is a row of arrays (its posture, moving coordinates, stops,
touched links, the bound ``lb`` (L,) on its links' distances, its phase: opening, scanning a
segment, bisecting, done) and one *round* advances all of them at once: every candidate that
needs distances names its postures, they are computed in one batched call
(:meth:`~.field.LinkField.distances`), and the answers are taken on the arrays of all
candidates (``argmax`` of the first step in band, masks for the bisection's branches); no
Python loop runs over candidates or links.

What is computed ahead does not change a decision, only which postures are evaluated:

- a segment's steps are generated :data:`WINDOW` at a time from the last known posture; the
  steps where a bound on the links' motion (:meth:`~.field.LinkField.motion`) proves that no
  moving link reaches the band are skipped, and the :data:`AHEAD` steps from the first that
  might are evaluated (:data:`CHUNK` without a bound): the event is the first step in band;
- the bisection visits the midpoints ``m = (a + b) / 2`` of a binary tree whose branch each
  distance decides; the :data:`DEPTH` levels below the current bracket are evaluated at once
  and walked level by level on arrays.

``tests/test_closing_batched.py`` checks the decisions against the stepping.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ..errors import InputError
from .closing import penetration_error

#: Steps generated per window of a segment (the motion bound is taken over a window).
WINDOW = 12
#: Steps evaluated per round from the first one where a link may be in the band: about
#: :data:`BUDGET` postures over the scanning candidates, at least :data:`AHEAD` and at most
#: :data:`AHEAD_MAX` each (a round's fixed cost is shared by fewer candidates at the tail).
AHEAD, AHEAD_MAX, BUDGET = 4, 16, 64
#: Steps evaluated per round without a bound on the links' motion, and at least when opening:
#: about :data:`OPEN_BUDGET` postures over the opening candidates, at most :data:`OPEN_MAX`
#: each (a pre-shape deep in the object opens in a round or two).
CHUNK, OPEN_BUDGET, OPEN_MAX = 8, 256, 48
#: Levels of the bisection tree evaluated per round (2^DEPTH - 1 midpoints): DEPTH while
#: at most :data:`FEW` candidates bisect, one level less for more.
DEPTH, FEW = 3, 8
#: The stepping's number of bisections (:data:`~.closing._BISECTIONS`).
BISECTIONS = 50
_LIMIT_TOL = 1e-12
OPEN, SCAN, BISECT, DONE, FAIL = range(5)
#: Codes of ``stopped``: not moved by the direction, at a limit (else a link's index).
NONE, LIMIT = -2, -1


#: The reductions on bool and float arrays as the ufuncs themselves (``ndarray.any``,
#: ``.min`` and ``np.flatnonzero`` go through Python wrappers, a few microseconds per call on
#: the small arrays of a round): the same results; a minimum over no links is inf.
_any, _min = np.logical_or.reduce, partial(np.minimum.reduce, initial=np.inf)


def _where(a: np.ndarray) -> np.ndarray:
    """``np.flatnonzero`` of a 1-D array."""
    return a.nonzero()[0]


def steps(x, dx, K: int) -> np.ndarray:
    """``x, x + dx, x + dx + dx, ...`` (B, K + 1, n) for ``x``, ``dx`` (B, n): the stepping's
    running sums (``np.add.accumulate``: each a sum of the previous one)."""
    X = np.empty((len(x), K + 1, x.shape[1]))
    X[:, 0], X[:, 1:] = x, dx[:, None]
    return np.add.accumulate(X, axis=1, out=X)


class Lockstep:
    """The state of B closings (module docstring) and the rounds that advance them.

    Parameters
    ----------
    field : LinkField
    drv : ndarray (L, n) bool
        The coordinates that move each link (:func:`~.closing.link_drivers`).
    x : ndarray (B, n)
        The checked pre-shapes (rad).
    d : ndarray (n,)
        The closing direction scaled to ``max |d_i| = 1``.
    lo, hi : ndarray (B, n)
        Each coordinate's bounds (:func:`~.closing.prepare`).
    tol, step, max_travel : float
        The contact band (m), the step (rad) and the travel limit (rad; for the error message).
    centre : ndarray (B, 3)
        Each candidate's object centre in P (m), for the closing sign.
    """

    def __init__(self, field, drv, x, d, lo, hi, tol, step, max_travel, centre):
        B, n = x.shape
        self.centre = centre  # (B, 3) each object's centre in P (m)
        L = len(field.names)
        self.field, self.drv, self.tol = field, drv, tol
        self.step, self.max_travel = step, max_travel
        self.x, self.x_start, self.lo, self.hi = x.copy(), x.copy(), lo, hi
        self.driven = np.any(drv & (d != 0), axis=1)  # (L,) the links d moves
        self.d0, self.d = d, np.tile(d, (B, 1))
        self.phase = np.full(B, OPEN)
        self.moving = np.zeros((B, n), bool)
        self.v = np.zeros((B, n))
        # a segment's limits on arrays (:meth:`_segment`): sign, |v|, signed limit, threshold
        self.sg, self.absv, self.wall, self.thr = (np.ones((B, n)) for _ in range(4))
        self.active = np.zeros((B, L), bool)
        self.stopped = np.full((B, n), NONE)
        self.touch = np.full((B, L), -1)  # the event at which each link touched (-1: never)
        self.events = np.zeros(B, int)
        self.lb = np.zeros((B, L))
        self.x_open = np.zeros((B, n))
        self.j = np.zeros(B, int)  # the step of the segment's path at x
        self.kcap = np.zeros(B, int)  # the path's length cap (the stepping's K)
        self.base, self.a, self.b = np.zeros((B, n)), np.zeros(B), np.zeros(B)
        self.row_b, self.it = np.zeros((B, L)), np.zeros(B, int)
        self.counts = np.ones(B, int)  # postures evaluated (the final one included)
        self.errors: dict[int, InputError] = {}
        self.sign = np.ones(B, int)
        self.pending: dict = {}
        self._events: list = []
        self._ends: list = []

    # ---- the first round: the sign and the pre-shapes' distances ----------------------------
    def start(self, rows, sign) -> None:
        """Pick each closing sign (:func:`~.closing.pick_sign`, from the capsules' centres at
        ``x +- step d`` and the objects' centres) unless ``sign`` forces it, and evaluate
        every pre-shape (the opening's first posture); ``rows`` (B,) the object of each
        candidate, in both cases (:meth:`~.field.LinkField.survey`, ``distances``)."""
        x, B = self.x, len(self.x)
        if sign is None:
            S = np.stack([x + sg * self.step * self.d0 for sg in (1, -1)], 1)  # (B, 2, n)
            D, C, names = self.field.survey(x, rows, S)
            driven = {nm for nm, m in zip(self.field.names, self.driven, strict=True) if m}
            keep = np.array([nm in driven for nm in names], bool)
            self.counts += 2
            if keep.any():
                norms = np.linalg.norm(C[:, :, keep] - self.centre[:, None, None, :], axis=-1)
                tot = np.cumsum(norms, axis=-1)[..., -1]  # Python's sum: left to right
                self.sign = np.where(tot[:, 0] <= tot[:, 1], 1, -1)
        else:
            D = self.field.distances(x, rows)
            self.sign = np.full(B, int(sign))
        self.counts += 1
        self.d = self.sign[:, None] * self.d0
        self.moving = self.d != 0
        X = steps(x, -(self.step * self.d), 1)
        self._opened(np.arange(B), X, D[:, None])

    # ---- transitions ------------------------------------------------------------------------
    def _opened(self, idx, X, D) -> None:
        """The opening's answers: postures ``X`` (m, K + 1, n), distances ``D`` (m, K, L) of
        the first K (the stepping's test: clear, else one more opening step if in bounds)."""
        tol = self.tol
        clear = (D[..., self.driven] > tol).all(-1)  # (m, K)
        nxt = X[:, 1:]
        lo, hi = self.lo[idx][:, None], self.hi[idx][:, None]
        out = _any((nxt < lo - _LIMIT_TOL) | (nxt > hi + _LIMIT_TOL), -1)
        stop = clear | out
        has, k = _any(stop, 1), stop.argmax(1)
        r = np.arange(len(idx))
        ok = has & clear[r, k]
        for i in idx[has & ~ok].tolist():
            self.phase[i] = FAIL
            self.errors[i] = penetration_error(self.max_travel)
        on = idx[~has]
        self.x[on] = X[~has, -1]
        g, kg = idx[ok], k[ok]
        self.x[g] = X[ok, kg]
        self.x_open[g] = self.x[g]
        row = D[ok, kg]
        self._touch(g, row)
        self.lb[g] = row
        self._segment(g)

    def _touch(self, idx, row) -> None:
        """The stepping's ``stop_touching``: the links of ``row`` (m, L) in the band and not
        touched before touch now, in link order; each stops the moving coordinates that drive
        it (the first such link a coordinate's)."""
        new = (row <= self.tol) & (self.touch[idx] < 0)
        if not new.any():
            return
        mv = self.moving[idx]
        hit = new[:, :, None] & self.drv[None] & mv[:, None, :]  # (m, L, n)
        any_hit = _any(hit, 1)
        self.stopped[idx] = np.where(any_hit, hit.argmax(1), self.stopped[idx])
        self.moving[idx] = mv & ~any_hit
        self.touch[idx] = np.where(new, self.events[idx][:, None], self.touch[idx])
        self.events[idx] += 1

    def _segment(self, idx) -> None:
        """Start the next segment of candidates ``idx``: the direction ``v`` of the moving
        coordinates, the links that count, the stepping's path length cap; done if none
        moves."""
        if not len(idx):
            return
        mv = self.moving[idx]
        live = _any(mv, 1)
        self.phase[idx[~live]] = DONE
        idx = idx[live]
        if not len(idx):
            return
        mv = mv[live]
        v = np.where(mv, self.d[idx], 0.0)
        self.v[idx] = v
        self.active[idx] = _any(self.drv[None] & mv[:, None, :], -1)
        x, lo, hi = self.x[idx], self.lo[idx], self.hi[idx]
        # the limit each coordinate runs to, signed so that ``wall - sg x`` is the room left
        # (``hi - x`` for v > 0, ``x - lo`` for v < 0, inf for v = 0; negation is exact, so
        # these are the stepping's values bit for bit) and the limit test ``sg x >= thr``
        # (``x >= hi - tol`` for v > 0, ``x <= lo + tol`` for v < 0, never for v = 0)
        sg, absv = np.where(v < 0, -1.0, 1.0), np.abs(np.where(v, v, 1))
        wall = np.where(v > 0, hi, np.where(v < 0, -lo, np.inf))
        self.sg[idx], self.absv[idx], self.wall[idx] = sg, absv, wall
        self.thr[idx] = np.where(
            v > 0, hi - _LIMIT_TOL, np.where(v < 0, -(lo + _LIMIT_TOL), np.inf)
        )
        room0 = _min((wall - sg * x) / absv, axis=1)
        self.kcap[idx] = np.minimum(room0 / self.step, 1e6).astype(int) + 3
        self.j[idx] = 0
        self.phase[idx] = SCAN

    def _end(self, idx) -> None:
        """The end of a segment: the moving coordinates at a limit stop; the next segment."""
        if not len(idx):
            return
        mv = self.moving[idx]
        at = mv & (self.sg[idx] * self.x[idx] >= self.thr[idx])  # the segment's limit test
        self.stopped[idx] = np.where(at, LIMIT, self.stopped[idx])
        self.moving[idx] = mv & ~at
        self._segment(idx)

    def _event(self, idx, x, row) -> None:
        """Candidates ``idx`` reach the event posture ``x`` (m, n) with distances ``row``
        (their touches and segment ends are taken once per round, :meth:`_settle`)."""
        self.x[idx] = x
        self.lb[idx] = row
        self._events.append((idx, row))

    def _settle(self) -> None:
        """This round's events (:meth:`_event`) and segment ends, all candidates at once."""
        if self._events:
            idx = np.concatenate([e[0] for e in self._events])
            self._touch(idx, np.concatenate([e[1] for e in self._events]))
            self._ends.append(idx)
        if self._ends:
            self._end(np.concatenate(self._ends))
        self._events, self._ends = [], []

    # ---- a segment's path -------------------------------------------------------------------
    def _window(self, idx, size: int = WINDOW):
        """The next steps of the paths of ``idx`` from their postures: ``X``, ``bases`` (m, W,
        n), ``hs`` (m, W) (the stepping's ``_path``: running sums, the step to the nearest
        limit and none after it, the first step at a limit last), the number of valid steps
        (m,) and whether the path ends there (m,)."""
        x, v = self.x[idx], self.v[idx]
        rem = self.kcap[idx] - self.j[idx]
        W = int(min(size, rem.max()))
        X = steps(x, self.step * v, W)
        bases = X[:, :-1]
        sg = self.sg[idx][:, None]
        room = _min((self.wall[idx][:, None] - sg * bases) / self.absv[idx][:, None], 2)
        inside = np.arange(W) < rem[:, None]
        short = (room < self.step) & inside
        hs = np.full((len(idx), W), self.step)
        has_s, ks = _any(short, 1), short.argmax(1)
        r = _where(has_s)
        Xs = X[:, 1:].copy()
        if len(r):
            hs[r, ks[r]] = room[r, ks[r]]
            Xs[r, ks[r]] = bases[r, ks[r]] + room[r, ks[r], None] * v[r]
        lim = _any(sg * Xs >= self.thr[idx][:, None], 2)  # a moving coordinate at its limit
        lim &= inside & (~has_s[:, None] | (np.arange(W) <= ks[:, None]))
        end = np.where(has_s, ks, W + rem)  # the last step: first short, or the cap
        end = np.minimum(end, rem - 1)
        end = np.where(_any(lim, 1), np.minimum(end, lim.argmax(1)), end)
        ended = end < W
        return Xs, bases, hs, np.where(ended, end + 1, W), ended

    def _scan_requests(self) -> None:
        """For every scanning candidate without a request: skip the steps its bound clears
        (ending segments where the whole rest is cleared) until the first that may be in the
        band, and name the steps to evaluate from there (``self.pending``)."""
        need = _where(self.phase == SCAN)
        A = min(max(BUDGET // max(len(need), 1), AHEAD), AHEAD_MAX)  # steps per candidate
        A = A if self.field.reach is not None else CHUNK
        reqs = []
        size = WINDOW
        while len(need):
            X, bases, hs, nv, ended = self._window(need, size)
            size = min(2 * size, 4096)  # a long path cleared window by window: longer windows
            W = X.shape[1]
            valid = np.arange(W) < nv[:, None]
            if self.field.reach is not None:
                M = self.field.motion(self.x[need][:, None], X)  # (m, W, L)
                gap = np.where(self.active[need][:, None], self.lb[need][:, None] - M, np.inf)
                maybe = (_min(gap, -1) <= self.tol) & valid
            else:  # no bound: every step may touch (M unused)
                maybe, M = valid, np.zeros(valid.shape + (len(self.field.names),))
            has = _any(maybe, 1)
            r = _where(~has)
            if len(r):  # the whole window cleared: move to its last step
                last, who = nv[r] - 1, need[r]
                self.x[who] = X[r, last]
                self.lb[who] = self.lb[who] - M[r, last]
                self.j[who] += nv[r]
                done = ended[r]
                self._end(who[done])
                again = who[done][self.phase[who[done]] == SCAN]
            else:
                again = np.zeros(0, int)
            h = _where(has)
            if len(h):
                i0 = maybe[h].argmax(1)
                k = np.minimum(i0[:, None] + np.arange(A), nv[h, None] - 1)  # (m, A) clipped
                ok = (i0[:, None] + np.arange(A)) < nv[h, None]
                rh, fin = h[:, None], ended[h] & (k[:, -1] == nv[h] - 1)
                reqs.append((need[h], X[rh, k], bases[rh, k], hs[rh, k], ok, k, fin))
            need = np.concatenate([again, need[r[~ended[r]]]]) if len(r) else again
        keys = ("idx", "X", "bases", "hs", "ok", "k", "ends")
        cat = [np.concatenate([q[i] for q in reqs]) for i in range(len(keys))] if reqs else []
        self.pending = dict(zip(keys, cat, strict=False))  # {} without requests

    def _scanned(self, D) -> None:
        """The answers ``D`` (m, A, L) of the pending steps: the first step in band is the
        event (bisected if it passed through the band), else the scan goes on from the last."""
        p, tol = self.pending, self.tol
        idx, ok = p["idx"], p["ok"]
        G = _min(np.where(self.active[idx][:, None], D, np.inf), -1)
        G = np.where(ok, G, np.inf)
        band = G <= tol
        has, f = _any(band, 1), band.argmax(1)
        r = np.arange(len(idx))
        Gf = G[r, f]
        deep = has & (Gf < -tol)
        e = _where(has & ~deep)
        if len(e):
            self._event(idx[e], p["X"][e, f[e]], D[e, f[e]])
        b = _where(deep)
        if len(b):
            w = idx[b]
            self.base[w] = p["bases"][b, f[b]]
            self.a[w], self.b[w] = 0.0, p["hs"][b, f[b]]
            self.row_b[w], self.it[w] = D[b, f[b]], 0
            self.phase[w] = BISECT
        c = _where(~has)
        if len(c):
            last = ok[c].sum(1) - 1
            w = idx[c]
            self.x[w] = p["X"][c, last]
            self.lb[w] = D[c, last]
            self.j[w] += p["k"][c, last] + 1
            self._ends.append(w[p["ends"][c]])
        self.pending = {}

    # ---- the bisection ----------------------------------------------------------------------
    def _tree(self, idx):
        """The midpoints (m, 2^depth - 1) of the bisection trees below the brackets of
        ``idx``, level by level (node j's children 2j, 2j + 1 in the next level)."""
        lo, hi, ms = self.a[idx][:, None], self.b[idx][:, None], []
        for _ in range(DEPTH if len(idx) <= FEW else DEPTH - 1):
            m = 0.5 * (lo + hi)
            ms.append(m)
            lo = np.stack([lo, m], -1).reshape(len(idx), -1)
            hi = np.stack([m, hi], -1).reshape(len(idx), -1)
        return np.concatenate(ms, 1)

    def _bisected(self, idx, ms, D) -> None:
        """Walk the trees ``ms`` (m, N) with their distances ``D`` (m, N, L): the stepping's
        bisection (in band: done at ``m``; above: ``a = m``; below: ``b = m``; after
        :data:`BISECTIONS` halvings, ``b``)."""
        tol, r = self.tol, np.arange(len(idx))
        act = self.active[idx]
        a, b, row_b, it = self.a[idx], self.b[idx], self.row_b[idx], self.it[idx]
        h, row = np.zeros(len(idx)), np.zeros_like(row_b)
        walking, found, node = it < BISECTIONS, np.zeros(len(idx), bool), np.zeros(len(idx), int)
        for level in range(int(np.log2(ms.shape[1] + 1))):
            flat = (2**level - 1) + node
            m, rw = ms[r, flat], D[r, flat]
            gm = _min(np.where(act, rw, np.inf), -1)
            up, down = walking & (gm > tol), walking & (gm < -tol)
            inband = walking & ~up & ~down
            a, b = np.where(up, m, a), np.where(down, m, b)
            row_b = np.where(down[:, None], rw, row_b)
            h, row = np.where(inband, m, h), np.where(inband[:, None], rw, row)
            found |= inband
            it = it + walking
            node = np.where(up, 2 * node + 1, 2 * node)
            walking &= ~inband & (it < BISECTIONS)
        out = ~found & (it >= BISECTIONS)
        h, row = np.where(out, b, h), np.where(out[:, None], row_b, row)
        self.a[idx], self.b[idx], self.row_b[idx], self.it[idx] = a, b, row_b, it
        fin = _where(found | out)
        if len(fin):
            w = idx[fin]
            self._event(w, self.base[w] + h[fin, None] * self.v[w], row[fin])

    # ---- the rounds -------------------------------------------------------------------------
    def run(self, rows) -> None:
        """Rounds until every candidate is done or failed; ``rows`` (B,) the object of each."""
        L, n = len(self.field.names), self.x.shape[1]
        while True:
            self._scan_requests()
            o = _where(self.phase == OPEN)
            bi = _where(self.phase == BISECT)
            C = min(max(OPEN_BUDGET // max(len(o), 1), CHUNK), OPEN_MAX)  # opening steps each
            Xo = steps(self.x[o], -(self.step * self.d[o]), C)
            ms = self._tree(bi) if len(bi) else np.zeros((0, 1))
            parts, owners = [], []
            if len(o):
                parts.append(Xo[:, :-1].reshape(-1, n))
                owners.append(np.repeat(o, C))
            p = self.pending
            if p:
                parts.append(p["X"][p["ok"]])
                owners.append(np.repeat(p["idx"], p["ok"].sum(1)))  # row-major, as the mask
            if len(bi):
                P = self.base[bi][:, None] + ms[..., None] * self.v[bi][:, None]
                parts.append(P.reshape(-1, n))
                owners.append(np.repeat(bi, ms.shape[1]))
            if not parts:
                return
            who = np.concatenate(owners)
            D = self.field.distances(np.concatenate(parts), rows[who])
            self.counts += np.bincount(who, minlength=len(self.counts))
            at = 0
            if len(o):
                Do = D[: len(o) * C].reshape(len(o), C, L)
                at = len(o) * C
                self._opened(o, Xo, Do)
            if p:
                ok = p["ok"]
                Ds = np.full(ok.shape + (L,), np.inf)
                Ds[ok] = D[at : at + int(ok.sum())]
                at += int(ok.sum())
                self._scanned(Ds)
            if len(bi):
                self._bisected(bi, ms, D[at:].reshape(len(bi), ms.shape[1], L))
            self._settle()
