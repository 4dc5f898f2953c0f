"""Shape checks on our curves (cost or V against the number of synergies s)."""

from __future__ import annotations

import math

import numpy as np

from .verdicts import FLAT


def defined(c):
    return c.dropna()


def monotone(c, sign: int = -1) -> bool:
    """Non-increasing (``sign = -1``) or non-decreasing (``+1``) where defined."""
    d = defined(c).to_numpy()
    return bool(np.all(sign * np.diff(d) >= -(FLAT * np.abs(d[:-1]) + 1e-12)))


def non_increasing(c) -> bool:
    return monotone(c, -1)


def plateau_from(c, s0) -> bool:
    d = defined(c)
    d = d[d.index >= s0]
    return bool(len(d) and np.all(np.abs(d - d.iloc[0]) <= FLAT * abs(d.iloc[0]) + 1e-12))


def trend(
    ctx,
    layout: str,
    cost: str,
    sign: int = -1,
    s0: int | None = None,
    variant="nominal",
    table="order",
) -> tuple[bool, str]:
    """(ok, text): monotone in direction ``sign`` where defined, constant from ``s0`` (our
    e_s = e if None) and only from there."""
    c = ctx.curve(layout, cost, variant, table=table)
    reach = ctx.e_reach(layout)
    s0 = reach if s0 is None else s0
    if defined(c).empty:
        return False, "never force-closure"
    first = defined(c).index.min()
    mono, pl = monotone(c, sign), plateau_from(c, s0)
    before = c.get(s0 - 1, math.nan)
    starts = math.isnan(before) or abs(before - c.get(s0, math.nan)) > FLAT * abs(before)
    word = "non-increasing" if sign < 0 else "non-decreasing"
    text = (
        f"defined from s = {first}, {word if mono else 'NOT ' + word}, "
        f"{'constant' if pl else 'NOT constant'} from s = {s0} (our e_s = e at s = {reach})"
        + ("" if starts else ", but already flat before")
    )
    return mono and pl and starts, text
