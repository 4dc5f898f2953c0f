"""The full contact enumeration's screen, shipped and checked.

The full screen of the ashtray (:func:`~.enumeration.contact_enumeration`: 24,300 candidates,
each a grasp model and a margin program) takes minutes, most of a full ``synergrasp
reproduce``. Its result is shipped as ``synergrasp/data/<name>_enumeration.parquet`` (one row
per candidate in listing order: limbs, alpha, thumb, CG rule, centre, structure, S1-alone
closure and margin), written by ``python -m synergrasp.paper.layouts --enumerate`` (or by
``synergrasp reproduce --full-enumeration``, which runs the screen instead of reading it).

A run that reads the shipped screen checks it (:func:`check_screen`): the file must list exactly
the family's candidates in listing order, and a seeded random sample of rows is screened again
and must agree (structure and closure exactly, centre to 1e-9 m, margin to 1e-6); any
disagreement is a :class:`~synergrasp.errors.ModelError` naming the row, never a silently
stale table.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from ..._data import data_path
from ...errors import ModelError
from .candidates import ALPHAS, CG_RULES, THUMBS
from .enumeration import (
    ENUM_LIMBS,
    ENUMERATED,
    ContactEnumeration,
    EnumerationRow,
    _row_screener,
    limb_combinations,
)

#: Rows re-screened by :func:`check_screen` (seeded sample) and its seed.
SCREEN_CHECK = 120
SCREEN_SEED = 13
#: Tolerances of the check: centre (m) and margin (fraction of the total normal force).
CENTRE_ATOL, MARGIN_ATOL = 1e-9, 1e-6
_STRUCT = ("c", "rank_G", "h", "e", "p")


def screen_path(name: str = "ashtray") -> Path:
    """The shipped screen of layout ``name``."""
    return Path(str(data_path(f"{name}_enumeration.parquet")))


def _limbs_text(limbs) -> str:
    return " ".join(f"{f}{link}" for f, link in limbs)


def screen_frame(e: ContactEnumeration):
    """The rows of ``e`` as a DataFrame (listing order): ``limbs`` ("thumb2 thumb3 ..."),
    ``alpha, thumb, rule``, ``cg_x, cg_y, cg_z`` (m, palm frame), ``c, rank_G, h, e, p``,
    ``s1_closure``, ``s1_margin``."""
    import pandas as pd

    return pd.DataFrame(
        [
            {
                "limbs": _limbs_text(r.limbs),
                "alpha": r.alpha,
                "thumb": r.thumb,
                "rule": r.rule,
                **dict(zip(("cg_x", "cg_y", "cg_z"), r.p_PE, strict=True)),
                **dict(zip(_STRUCT, r.structure, strict=True)),
                "s1_closure": r.s1_closure,
                "s1_margin": r.s1_margin,
            }
            for r in e.rows
        ]
    )


def _listing(name: str) -> list[tuple]:
    combos = limb_combinations(ENUM_LIMBS, ENUMERATED[name])
    return [(c, a, t, r) for c in combos for a in ALPHAS for t in THUMBS for r in CG_RULES]


def enumeration_from_frame(df, name: str = "ashtray") -> ContactEnumeration:
    """The :class:`ContactEnumeration` of a screen frame; the frame must list exactly the
    family's candidates (:data:`ENUM_LIMBS` combinations x alphas x thumbs x CG rules) in
    listing order, else :class:`ModelError` (a screen of another family or version)."""
    listing = _listing(name)
    keys = list(zip(df["limbs"], df["alpha"], df["thumb"], df["rule"], strict=True))
    want = [(_limbs_text(c), a, t, r) for c, a, t, r in listing]
    if keys != want:
        bad = next((i for i, (k, w) in enumerate(zip(keys, want, strict=False)) if k != w), None)
        raise ModelError(
            f"contact enumeration screen: expected the {len(want)} candidates of the family in "
            f"listing order, got {len(keys)} rows (first difference at row {bad}); regenerate "
            "it with `python -m synergrasp.paper.layouts --enumerate`"
        )
    rows = tuple(
        EnumerationRow(
            combo,
            float(a),
            t,
            r,
            (float(x), float(y), float(z)),
            tuple(int(v) for v in struct),
            str(st),
            float(m),
        )
        for (combo, a, t, r), x, y, z, *struct, st, m in zip(
            listing,
            df["cg_x"],
            df["cg_y"],
            df["cg_z"],
            *(df[k] for k in _STRUCT),
            df["s1_closure"],
            df["s1_margin"],
            strict=True,
        )
    )
    return ContactEnumeration(name, ENUM_LIMBS, ENUMERATED[name], rows)


@lru_cache(maxsize=2)
def shipped_enumeration(name: str = "ashtray") -> ContactEnumeration:
    """The shipped full screen of layout ``name`` (:func:`screen_path`), read once per process."""
    import pandas as pd

    return enumeration_from_frame(pd.read_parquet(screen_path(name)), name)


def write_screen(e: ContactEnumeration, path: Path | str | None = None) -> Path:
    """Write the screen ``e`` (the full enumeration) to ``path`` (default: the shipped file)."""
    path = screen_path(e.name) if path is None else Path(path)
    screen_frame(e).to_parquet(path, index=False, compression="zstd")
    return path


def check_screen(
    e: ContactEnumeration, n: int = SCREEN_CHECK, seed: int = SCREEN_SEED, progress=None
):
    """Screen a seeded random sample of ``n`` rows of ``e`` again; returns a DataFrame (one row
    per re-screened candidate: ``index, label``, shipped and recomputed ``structure``,
    ``s1_closure``, ``s1_margin``, ``agree``). Raises :class:`ModelError` on any disagreement.
    ``progress(k)`` is called after each row."""
    import pandas as pd

    screen = _row_screener(e.name)
    picks = sorted(
        np.random.default_rng(seed).choice(len(e.rows), min(n, len(e.rows)), replace=False)
    )
    out = []
    for i in picks:
        r = e.rows[i]
        now = screen(r.limbs, r.alpha, r.thumb, r.rule)
        agree = (
            now.structure == r.structure
            and now.s1_closure == r.s1_closure
            and np.allclose(now.p_PE, r.p_PE, rtol=0, atol=CENTRE_ATOL)
            and (
                abs(now.s1_margin - r.s1_margin) <= MARGIN_ATOL
                or (np.isnan(now.s1_margin) and np.isnan(r.s1_margin))
            )
        )
        out.append(
            {
                "index": int(i),
                "label": r.label,
                "structure": " ".join(map(str, r.structure)),
                "structure_now": " ".join(map(str, now.structure)),
                "s1_closure": r.s1_closure,
                "s1_closure_now": now.s1_closure,
                "s1_margin": r.s1_margin,
                "s1_margin_now": now.s1_margin,
                "agree": bool(agree),
            }
        )
        if not agree:
            raise ModelError(
                f"contact enumeration screen: row {i} ({r.label}) re-screened gives structure "
                f"{now.structure}, {now.s1_closure}, margin {now.s1_margin:.9g}; the shipped "
                f"screen says {r.structure}, {r.s1_closure}, {r.s1_margin:.9g}; regenerate it "
                "with `python -m synergrasp.paper.layouts --enumerate`"
            )
        if progress is not None:
            progress(1)
    return pd.DataFrame(out)
