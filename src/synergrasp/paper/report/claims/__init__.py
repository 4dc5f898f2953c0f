"""Every claim of the paper's ``claims.json`` beside our value, decided by a rule.

:func:`claim_paths` flattens the claims file into leaf paths (``cherry/c``, ...). :data:`RULES`
has one :class:`Rule` per path: its ``section`` ("result": something the paper computed, or
"input": a value, unit or definition the reconstruction takes from the paper) and a function
that reads the paper's value **from the claims file** (never from code: :mod:`.read` parses the
numbers, sets and words of the text) and compares ours with it. Results are "matches",
"differs" or "not comparable"; inputs are "same", "different" or "not comparable", listed on
their own and never counted as matches. :func:`claims_table` refuses to run if a path has no
rule, so no claim is silently dropped; :func:`claims_summary` counts the two sections apart.

Numbers match within a relative tolerance :data:`RTOL` (the paper prints 2-3 digits), counts
and sets must be equal, trends are checked as each reason says.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ....errors import InputError
from ..context import ReportContext
from .verdicts import (
    DIFFERENT,
    DIFFERS,
    INPUT_VERDICTS,
    MATCHES,
    NOT_COMPARABLE,
    RESULT_VERDICTS,
    RTOL,
    SAME,
    Claim,
)


@dataclass(frozen=True)
class Rule:
    """How one claim is decided: ``section`` ("result" or "input") and
    ``evaluate(ctx, claim) -> (ours, verdict, reason)``."""

    section: str
    evaluate: Callable[[ReportContext, Claim], tuple[str, str, str]]

    def __call__(self, ctx: ReportContext, paper, claims: dict | None = None, path: str = ""):
        return self.evaluate(ctx, Claim(path, paper, claims or {}))


def claim_paths(claims: dict) -> list[tuple[str, object]]:
    """Leaf ``(path, value)`` pairs of the claims file (``_description`` excluded)."""
    out = []

    def walk(o, p):
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, [*p, k])
        else:
            out.append(("/".join(p), o))

    for k, v in claims.items():
        if k != "_description":
            walk(v, [k])
    return out


def _rules() -> dict[str, Rule]:
    from .inputs import INPUT_RULES
    from .results import RESULT_RULES
    from .subsets import SUBSET_RULES

    out = {p: Rule("input", f) for p, f in INPUT_RULES.items()}
    out |= {p: Rule("result", f) for p, f in RESULT_RULES.items()}
    return out | {p: Rule(section, f) for p, (section, f) in SUBSET_RULES.items()}


#: One rule per claim path.
RULES: dict[str, Rule] = _rules()


def load_claims(path: Path | str) -> dict:
    try:
        return json.loads(Path(path).read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"claims file: {path} not found; give --claims PATH") from None


def evaluate_claim(path: str, ctx: ReportContext, claims: dict) -> dict:
    """The row of one claim: ``path, layout, section, paper, ours, verdict, reason``."""
    value = dict(claim_paths(claims))[path]
    rule = RULES[path]
    if value is None and rule.section == "result":
        ours, verdict, reason = "-", NOT_COMPARABLE, "the paper states no value (null)"
    else:
        ours, verdict, reason = rule.evaluate(ctx, Claim(path, value, claims))
    allowed = RESULT_VERDICTS if rule.section == "result" else INPUT_VERDICTS
    assert verdict in allowed, (path, verdict)
    return {
        "path": path,
        "layout": path.split("/")[0],
        "section": rule.section,
        "paper": value if isinstance(value, str) else json.dumps(value),
        "ours": ours,
        "verdict": verdict,
        "reason": reason,
    }


def claims_table(claims: dict, ctx: ReportContext) -> list[dict]:
    """One row per claim (:func:`evaluate_claim`), in the claims file's order."""
    paths = [p for p, _ in claim_paths(claims)]
    missing = [p for p in paths if p not in RULES]
    if missing:
        raise InputError(
            f"claims: no rule for {len(missing)} claim(s): {', '.join(missing[:5])}; "
            "add them to synergrasp.paper.report.claims.RULES"
        )
    return [evaluate_claim(p, ctx, claims) for p in paths]


def claims_summary(rows: list[dict]) -> dict:
    """``{"results": {verdict: n}, "inputs": {verdict: n}}``: the paper's result claims
    counted apart from the inputs and definitions we take from it."""
    res = [r["verdict"] for r in rows if r["section"] == "result"]
    inp = [r["verdict"] for r in rows if r["section"] == "input"]
    return {
        "results": {v: res.count(v) for v in RESULT_VERDICTS},
        "inputs": {v: inp.count(v) for v in INPUT_VERDICTS},
    }


def summary_line(summary: dict) -> str:
    """``"of the paper's 40 result claims: 20 match, 15 differ, 5 not comparable; ..."``."""
    r, i = summary["results"], summary["inputs"]
    return (
        f"of the paper's {sum(r.values())} result claims: {r[MATCHES]} match, {r[DIFFERS]} "
        f"differ, {r[NOT_COMPARABLE]} not comparable; {sum(i.values())} inputs and "
        f"definitions taken from it (not evidence): {i[SAME]} the same, {i[DIFFERENT]} "
        f"different, {i[NOT_COMPARABLE]} not comparable"
    )


__all__ = [
    "DIFFERENT",
    "DIFFERS",
    "MATCHES",
    "NOT_COMPARABLE",
    "RTOL",
    "RULES",
    "SAME",
    "Rule",
    "claim_paths",
    "claims_summary",
    "claims_table",
    "evaluate_claim",
    "load_claims",
    "summary_line",
]
