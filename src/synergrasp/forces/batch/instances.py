"""The instances of a batch, as the batched solvers (:mod:`.solve`) read them.

Two forms, one interface:

- :class:`Instances`: any sequence of :class:`~synergrasp.forces.problem.ForceProblem` — each
  with its own cones (contact types, ``mu``, ``mu_t``), ``E_s``, ``f0``, ``rank_G``, limits
  (``f_min``, ``f_max``, ``tau_max``), ``J`` and ``S`` (e.g. a sweep over object offsets,
  where every offset has its own ``G``, ``J``, ``K``);
- :class:`SharedInstances`: one validated template problem and a list of ``E_s`` (the synergy
  subsets of one grasp), read as arrays without a Python object per instance (a
  :class:`ForceProblem` is made only for an instance the Clarabel path must solve).

The solvers group instances by the *layout* of their cone program (:meth:`Instances.layouts`:
contact types and ``e_s``, for the GFO also the cost's rows, the ``f_max`` bound and the number
of limited coordinates) and stack the per-instance data of each group: ``E_s`` (B, c, e),
``f0`` (B, c), cone scales (B, c) when ``mu`` or ``mu_t`` differ, limits (B,), torque rows.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from ...checks import check_array
from ...errors import InputError
from ..cones import contact_cones
from ..gfo_program import Cost, weight_of
from ..problem import ForceProblem


def _groups(keys: list) -> dict:
    """Instance numbers (array) of each distinct key (None: no program), first-seen order."""
    out: dict = {}
    for i, key in enumerate(keys):
        out.setdefault(key, []).append(i)
    return {key: np.array(idx, dtype=int) for key, idx in out.items() if key is not None}


class Instances:
    """A batch of :class:`ForceProblem` s (see the module doc); ``cost`` fixes the weights."""

    def __init__(self, problems, cost: Cost = Cost.F2):
        self.problems = list(problems)
        self.cost = cost
        self._W: list = [None] * len(self.problems)
        self._Wu: list = [None] * len(self.problems)
        if cost is not Cost.FINF:
            seen: dict = {}
            for i, p in enumerate(self.problems):
                key = (id(p.J) if cost is not Cost.F2 else 0, id(p.S) if cost is Cost.ETA2 else 0)
                key += (p.c,)
                if key not in seen:
                    W = weight_of(cost, p.J, p.S)
                    W = np.eye(p.c) if W is None else W  # f2: W = I
                    seen[key] = (W, W / (np.linalg.norm(W, 2) or 1.0))
                self._W[i], self._Wu[i] = seen[key]

    def __len__(self) -> int:
        return len(self.problems)

    @property
    def c(self) -> int:
        """Largest number of force components (the width of the result arrays)."""
        return max((p.c for p in self.problems), default=0)

    def problem(self, i: int) -> ForceProblem:
        return self.problems[i]

    def e_of(self, i: int) -> int:
        """``e_s`` of instance ``i``."""
        return self.problems[i].e

    def duplicates(self, idx) -> np.ndarray | None:
        """For instances ``idx`` of one layout, the position in ``idx`` of each one's
        representative (an earlier instance posing the very same programs, else itself), or None
        when there is none to share (each problem here has its own data)."""
        return None

    def layouts(self, gfo: bool) -> dict:
        """Instance numbers of each program layout (structurally impossible ones left out)."""
        keys = []
        for i, p in enumerate(self.problems):
            if p.structural_reason() is not None:
                keys.append(None)
            elif not gfo:
                keys.append((p.cones.pattern, p.e))
            else:
                r = 0 if self._W[i] is None else self._W[i].shape[0]
                keys.append((p.cones.pattern, p.e, r, p.has_f_max, len(p.tau_rows)))
        return _groups(keys)

    def cones(self, idx):
        """``(cones, scale)``: the first instance's cones and the cone scales (B, c), or None
        when all share the cones object (same types, ``mu`` and ``mu_t``)."""
        cones = self.problems[int(idx[0])].cones
        if all(self.problems[int(i)].cones is cones for i in idx):
            return cones, None
        return cones, np.stack([self.problems[int(i)].cones.scale for i in idx])

    def E(self, idx) -> np.ndarray:
        return np.stack([self.problems[int(i)].E_s for i in idx])

    def f0(self, idx) -> np.ndarray:
        return np.stack([self.problems[int(i)].f0 for i in idx])

    def limits(self, idx):
        """``f_min``, ``f_max`` (B,) N."""
        ps = [self.problems[int(i)] for i in idx]
        return np.array([p.f_min for p in ps]), np.array([p.f_max for p in ps])

    def tau(self, idx, E, F0):
        """``(J^T E (B, t, e), J^T f0 (B, t), tau_max (B, t))`` of the limited coordinates, or
        None without torque limits (a layout has one number ``t`` of them)."""
        ps = [self.problems[int(i)] for i in idx]
        if not ps[0].tau_rows:
            return None
        Jt = np.stack([p.J[:, list(p.tau_rows)].T for p in ps])  # pyright: ignore[reportOptionalSubscript]  # tau rows need J
        lim = np.stack([p.tau_max[list(p.tau_rows)] for p in ps])  # pyright: ignore[reportOptionalSubscript]
        return np.einsum("btc,bce->bte", Jt, E), np.einsum("btc,bc->bt", Jt, F0), lim

    def _shared_w(self, idx):
        first = self._Wu[int(idx[0])]
        return first if all(self._Wu[int(i)] is first for i in idx) else None

    def weighted(self, idx, E, F0):
        """``(W_u E (B, r, e), W_u f0 (B, r))`` with ``W_u = W / ||W||_2`` (None for finf)."""
        if self.cost is Cost.FINF:
            return None, None
        Wu = self._shared_w(idx)
        if Wu is not None:
            return np.matmul(Wu, E), F0 @ Wu.T
        WE = np.stack([self._Wu[int(i)] @ Eb for i, Eb in zip(idx, E, strict=True)])
        Wf0 = np.stack([self._Wu[int(i)] @ fb for i, fb in zip(idx, F0, strict=True)])
        return WE, Wf0

    def values(self, idx, f) -> np.ndarray:
        """``Psi`` (B,) of forces ``f`` (B, c): ``max|f_j|`` or ``||W f||`` (unscaled W)."""
        if self.cost is Cost.FINF:
            return np.max(np.abs(f), axis=1)
        W = self._W[int(idx[0])] if idx.size else None
        if W is not None and all(self._W[int(i)] is W for i in idx):
            return np.linalg.norm(f @ W.T, axis=1)
        return np.array(
            [np.linalg.norm(self._W[int(i)] @ fb) for i, fb in zip(idx, f, strict=True)]
        )


class SharedInstances(Instances):
    """Many ``E_s`` sharing one validated template problem (cones, ``rank_G``, limits, ``J``),
    each with its own ``f0`` (rows of ``F0``, or the template's) and ``S`` (``S_list``)."""

    def __init__(self, template: ForceProblem, E_list, F0=None, S_list=None, cost=Cost.F2):
        self.template, self.E_list, self.F0, self.S_list = template, E_list, F0, S_list
        self.cost = cost
        t = template
        self.e_s = np.array([E.shape[1] for E in E_list], dtype=int)
        W = None
        if cost is Cost.ETA2 and S_list is None:
            weight_of(cost, t.J, None)  # the error message of a missing S (or J)
        elif cost is Cost.ETA2:
            weight_of(cost, t.J, np.zeros((0 if t.J is None else t.J.shape[1], 0)))  # needs J
        elif cost is not Cost.FINF:
            W = weight_of(cost, t.J, t.S)
            W = np.eye(t.c) if W is None else W  # f2: W = I
        self._W0 = W
        if W is None or cost is Cost.F2:
            self._Wu0 = W  # f2: W = I, ||I||_2 = 1
        else:
            self._Wu0 = W / (np.linalg.norm(W, 2) or 1.0)

    def __len__(self) -> int:
        return len(self.E_list)

    @property
    def c(self) -> int:
        return self.template.c

    def e_of(self, i: int) -> int:
        return int(self.e_s[i])

    def problem(self, i: int) -> ForceProblem:
        t = self.template
        f0 = t.f0 if self.F0 is None else self.F0[i]
        S = None if self.S_list is None else self.S_list[i]
        return ForceProblem(
            t.cones, self.E_list[i], t.rank_G, f0, t.f_min, t.f_max, t.J, S, t.tau_max
        )

    def layouts(self, gfo: bool) -> dict:
        t = self.template
        if t.rank_G < 6:
            return {}
        e0 = int(self.e_s[0]) if self.e_s.size else 0
        if not (gfo and self.cost is Cost.ETA2) and np.all(self.e_s == e0):  # one size
            return {(e0,): np.arange(self.e_s.size)} if e0 >= 1 else {}
        if gfo and self.cost is Cost.ETA2:  # the cost's rows: one per engaged synergy
            r = np.array([np.asarray(S).shape[1] for S in self.S_list or ()], dtype=int)
        else:
            r = np.zeros_like(self.e_s)
        # one integer per (e_s, r), sorted as the pairs are; instances in order within each
        code = self.e_s.astype(np.int64) * (int(r.max(initial=0)) + 1) + r
        order = np.argsort(code, kind="stable")
        cut = np.flatnonzero(np.diff(code[order])) + 1
        out = {}
        for idx in np.split(order, cut):
            if idx.size == 0 or self.e_s[idx[0]] < 1:
                continue
            i = int(idx[0])
            key = (
                (int(self.e_s[i]), int(r[i]))
                if gfo and self.cost is Cost.ETA2
                else (int(self.e_s[i]),)
            )
            out[key] = idx
        return out

    def cones(self, idx):
        return self.template.cones, None

    def duplicates(self, idx) -> np.ndarray | None:
        # one template: instances with the same E_s array object (and the template's f0, no own
        # S) pose identical programs, e.g. the subsets that span all of range(F)
        if self.F0 is not None or self.S_list is not None:
            return None
        first: dict[int, int] = {}
        rep = np.array(
            [first.setdefault(id(self.E_list[i]), j) for j, i in enumerate(idx.tolist())]
        )
        return None if rep.size == 0 or bool(np.all(rep == np.arange(rep.size))) else rep

    def E(self, idx) -> np.ndarray:
        return np.stack([self.E_list[int(i)] for i in idx])

    def f0(self, idx) -> np.ndarray:
        if self.F0 is None:
            return np.broadcast_to(self.template.f0, (idx.size, self.template.c)).copy()
        return self.F0[idx]

    def limits(self, idx):
        t = self.template
        return np.full(idx.size, t.f_min), np.full(idx.size, t.f_max)

    def tau(self, idx, E, F0):
        t = self.template
        if not t.tau_rows:
            return None
        rows = list(t.tau_rows)
        Jt = t.J[:, rows].T  # pyright: ignore[reportOptionalSubscript]  # tau rows need J
        lim = np.broadcast_to(t.tau_max[rows], (idx.size, len(rows)))  # pyright: ignore[reportOptionalSubscript]
        return np.einsum("tc,bce->bte", Jt, E), F0 @ Jt.T, lim

    def _w(self, i: int):
        """``(W, W_u)`` of instance ``i`` (eta2: its own ``S``)."""
        if self._W0 is not None:
            return self._W0, self._Wu0
        S = np.asarray(self.S_list[i], dtype=float)  # pyright: ignore[reportOptionalSubscript]  # eta2 needs S_list
        W = cast(np.ndarray, weight_of(Cost.ETA2, self.template.J, S))  # eta2: never None
        return W, W / (np.linalg.norm(W, 2) or 1.0)

    def weighted(self, idx, E, F0):
        if self.cost is Cost.FINF:
            return None, None
        if self._Wu0 is not None:
            return np.matmul(self._Wu0, E), F0 @ self._Wu0.T
        Wu = [self._w(int(i))[1] for i in idx]
        WE = np.stack([w @ Eb for w, Eb in zip(Wu, E, strict=True)])
        return WE, np.stack([w @ fb for w, fb in zip(Wu, F0, strict=True)])

    def values(self, idx, f) -> np.ndarray:
        if self.cost is Cost.FINF:
            return np.max(np.abs(f), axis=1)
        if self._W0 is not None:
            return np.linalg.norm(f @ self._W0.T, axis=1)
        return np.array(
            [np.linalg.norm(self._w(int(i))[0] @ fb) for i, fb in zip(idx, f, strict=True)]
        )


def shared_instances(
    E_list,
    types,
    mu,
    mu_t,
    rank_G,
    f0=None,
    f_min=0.1,
    f_max=math.inf,
    J=None,
    S_list=None,
    tau_max=None,
    cost: Cost = Cost.F2,
) -> SharedInstances:
    """One validated template problem and the ``E_s`` of every instance (shapes checked);
    ``f0`` (c,) or (B, c), ``S_list`` one (n, s) each (see :func:`.solve.batched_gfo`)."""
    c = contact_cones(types, mu, mu_t).c
    B = len(E_list)
    F0 = None if f0 is None else check_array(np.broadcast_to(np.asarray(f0, float), (B, c)), "f0")
    t = ForceProblem.from_arrays(
        np.zeros((c, 0)),
        types,
        mu,
        mu_t,
        rank_G,
        None if F0 is None or B == 0 else F0[0],
        f_min,
        f_max,
        J,
        None,
        tau_max,
    )
    n = None if t.J is None else t.J.shape[1]
    E_list = [
        E if type(E) is np.ndarray and E.dtype == np.float64 else np.asarray(E, dtype=float)
        for E in E_list
    ]
    bad = next((i for i, E in enumerate(E_list) if E.ndim != 2 or E.shape[0] != c), None)
    if bad is not None:
        raise InputError(f"E_list[{bad}]: expected shape ({c}, any), got {E_list[bad].shape}")
    if S_list is not None:
        S_list = [np.asarray(S, dtype=float) for S in S_list]
        for i, S in enumerate(S_list):
            if S.ndim != 2 or (n is not None and S.shape[0] != n):
                raise InputError(f"S_list[{i}]: expected shape ({n}, any), got {S.shape}")
    # one f0 (c,) for all: the template's (what lets instances sharing an E_s share programs)
    one_f0 = f0 is not None and np.ndim(f0) == 1
    return SharedInstances(t, E_list, None if one_f0 else F0, S_list, cost)


class BlockInstances(Instances):
    """Several :class:`SharedInstances` blocks read as one batch (instance numbers run through
    the blocks in order): e.g. a sweep's problems, one block per (object offset, stiffness,
    ``mu``, limits) with the synergy subsets of that model. Blocks of one program layout are
    solved together whatever their grasps."""

    def __init__(self, blocks, cost: Cost = Cost.F2):
        self.blocks, self.cost = list(blocks), cost
        self.starts = np.concatenate([[0], np.cumsum([len(b) for b in self.blocks])]).astype(int)

    def __len__(self) -> int:
        return int(self.starts[-1])

    @property
    def c(self) -> int:
        return max((b.c for b in self.blocks), default=0)

    def _split(self, idx):
        """``(block, local indices)`` of sorted global indices ``idx``, in order."""
        idx = np.asarray(idx, dtype=int)
        blk = np.searchsorted(self.starts, idx, side="right") - 1
        cut = np.flatnonzero(np.diff(blk)) + 1
        for part in np.split(np.arange(idx.size), cut):
            if part.size:
                b = int(blk[part[0]])
                yield self.blocks[b], idx[part] - self.starts[b]

    def _cat(self, idx, method, *arrays):
        """``method`` of every block on its part of ``idx`` (and of the per-instance
        ``arrays``), results concatenated along the first axis."""
        out, o = [], 0
        for blk, loc in self._split(idx):
            out.append(getattr(blk, method)(loc, *(a[o : o + loc.size] for a in arrays)))
            o += loc.size
        if isinstance(out[0], tuple):
            return tuple(
                None if p[0] is None else np.concatenate(p) for p in zip(*out, strict=True)
            )
        return np.concatenate(out)

    def _locate(self, i: int):
        b = int(np.searchsorted(self.starts, i, side="right") - 1)
        return self.blocks[b], i - int(self.starts[b])

    def problem(self, i: int) -> ForceProblem:
        blk, j = self._locate(i)
        return blk.problem(j)

    def e_of(self, i: int) -> int:
        blk, j = self._locate(i)
        return blk.e_of(j)

    def layouts(self, gfo: bool) -> dict:
        out: dict = {}
        for blk, start in zip(self.blocks, self.starts[:-1], strict=True):
            t = blk.template
            for key, idx in blk.layouts(gfo).items():
                full = (t.cones.pattern, key[0])
                if gfo:
                    r = {Cost.FINF: 0, Cost.F2: t.c}.get(self.cost)
                    if r is None:  # tau2: n rows; eta2: one per engaged synergy
                        r = key[1] if self.cost is Cost.ETA2 else t.J.shape[1]  # pyright: ignore[reportOptionalMemberAccess]  # tau2 needs J
                    full += (r, t.has_f_max, len(t.tau_rows))
                out.setdefault(full, []).append(idx + start)
        return {k: np.concatenate(v) for k, v in out.items()}

    def duplicates(self, idx) -> np.ndarray | None:
        out, o, any_dup = [], 0, False
        for blk, loc in self._split(idx):
            r = blk.duplicates(loc)
            any_dup |= r is not None
            out.append(o + (np.arange(loc.size) if r is None else r))
            o += loc.size
        return np.concatenate(out) if any_dup else None

    def cones(self, idx):
        parts = [(blk.template.cones, loc.size) for blk, loc in self._split(idx)]
        first = parts[0][0]
        if all(c is first for c, _ in parts):
            return first, None
        return first, np.concatenate([np.broadcast_to(c.scale, (n, c.c)) for c, n in parts])

    def E(self, idx) -> np.ndarray:
        return cast(np.ndarray, self._cat(idx, "E"))

    def f0(self, idx) -> np.ndarray:
        return cast(np.ndarray, self._cat(idx, "f0"))

    def limits(self, idx):
        return self._cat(idx, "limits")

    def tau(self, idx, E, F0):
        if not self._locate(int(idx[0]))[0].template.tau_rows:
            return None
        return self._cat(idx, "tau", E, F0)

    def weighted(self, idx, E, F0):
        return self._cat(idx, "weighted", E, F0)

    def values(self, idx, f) -> np.ndarray:
        if not idx.size:
            return np.zeros(0)
        return cast(np.ndarray, self._cat(idx, "values", f))
