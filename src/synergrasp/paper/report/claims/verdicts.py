"""Verdict words, tolerances and the value a rule reads (:class:`Claim`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

MATCHES, DIFFERS, NOT_COMPARABLE = "matches", "differs", "not comparable"
SAME, DIFFERENT = "same", "different"
RESULT_VERDICTS = (MATCHES, DIFFERS, NOT_COMPARABLE)
INPUT_VERDICTS = (SAME, DIFFERENT, NOT_COMPARABLE)
#: Relative tolerance for a number to "match" the paper's (which prints 2-3 digits).
RTOL = 0.05
#: Relative tolerance for "constant" (plateau) and "non-increasing" checks on our curves.
FLAT = 1e-6
#: The reason of a claim used to select the reconstruction (see synergrasp.paper.layouts.select_layout).
SELECTED = "used to select the reconstruction (S1-alone force closure is the selection criterion), not evidence"
RECON = "our posture, CG and link lengths are reconstructions (the paper's are not published; see the reconstruction-sensitivity table)"


@dataclass(frozen=True)
class Claim:
    """One claim: its ``path``, the paper's ``value`` (from the claims file) and the whole
    file (``claims``), for rules that read a sibling (e.g. the subset a value is about)."""

    path: str
    value: object
    claims: dict

    def sibling(self, name: str):
        node = self.claims
        for key in self.path.split("/")[:-1]:
            node = node[key]
        return node[name]


def verdict(ok: bool, why_ok: str, why_not: str) -> tuple[str, str]:
    """A result's verdict: (matches, why_ok) or (differs, why_not)."""
    return (MATCHES, why_ok) if ok else (DIFFERS, why_not)


def same(ok: bool, why_ok: str, why_not: str) -> tuple[str, str]:
    """An input's verdict: (same, why_ok) or (different, why_not)."""
    return (SAME, why_ok) if ok else (DIFFERENT, why_not)


def fmt(v, unit="") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undefined"
    return f"{v:.3g}{(' ' + unit) if unit else ''}"
