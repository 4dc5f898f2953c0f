"""Readers of the claims file's values: every number, set, word and formula a rule compares is
read here from the paper's text, never written into a rule.

Each reader raises :class:`~synergrasp.errors.InputError` naming the claim when the text does
not say what the rule needs, so an edited claims file is refused rather than misread.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from typing import NoReturn, TypeVar

from ....errors import InputError

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"

_T = TypeVar("_T")


def _fail(path: str, text, what: str) -> NoReturn:
    raise InputError(
        f"claims {path}: expected {what}, got {text!r}; fix the claims file (see "
        "synergrasp.paper.report.claims)"
    )


def search(path: str, pattern: str, text) -> re.Match[str]:
    """``re.search(pattern, str(text))``; a claim that does not match fails with :func:`_fail`."""
    m = re.search(pattern, str(text))
    if m is None:
        _fail(path, text, f"text matching {pattern!r}")
    return m


def number(path: str, value, unit: str | None = None) -> float:
    """A number: the value itself, or the first number of the text (followed by ``unit`` if
    given, e.g. ``"0.284 N"``)."""
    if isinstance(value, bool) or value is None:
        _fail(path, value, "a number")
    if isinstance(value, int | float):
        return float(value)
    pat = rf"({_NUM})\s*{re.escape(unit)}(?![\w/])" if unit else rf"({_NUM})"
    m = re.search(pat, str(value))
    if not m:
        _fail(path, value, f"a number{' in ' + unit if unit else ''}")
    return float(m.group(1))


def numbers(path: str, value) -> list[float]:
    """Every number of a list or a text, in order."""
    if isinstance(value, list):
        return [number(path, v) for v in value]
    out = [float(v) for v in re.findall(_NUM, str(value))]
    if not out:
        _fail(path, value, "numbers")
    return out


def synergies(path: str, value) -> list[int]:
    """Synergy indices of ``["S5", "S6"]`` or of a text ``"only S1, S3, S4"``, in order."""
    text = " ".join(value) if isinstance(value, list) else str(value)
    out = [int(v) for v in re.findall(r"\bS(\d+)\b", text)]
    if not out:
        _fail(path, value, "synergies S<i>")
    return out


def word(path: str, value, choices: dict[str, _T]) -> _T:
    """The meaning of the first of ``choices`` (a phrase, case-insensitive) in the text; longer
    phrases first, so ``"not force closure"`` wins over ``"force closure"``."""
    text = str(value).lower()
    for phrase in sorted(choices, key=len, reverse=True):
        if re.search(rf"(?<!\w){re.escape(phrase)}(?!\w)", text):
            return choices[phrase]
    _fail(path, value, "one of " + ", ".join(repr(c) for c in choices))


def closure(path: str, value) -> bool:
    """Does the text say force closure (True) or not (False)?"""
    return word(
        path,
        value,
        {
            "force closure": True,
            "force-closure": True,
            "not force closure": False,
            "no force closure": False,
            "no force-closure": False,
            "not force-closure": False,
        },
    )


def direction(path: str, value) -> int:
    """-1 for "decreases"/"lowers", +1 for "increases"/"raises" (the first such word)."""
    words = {
        "decrease": -1,
        "decreases": -1,
        "lowers": -1,
        "falls": -1,
        "increase": 1,
        "increases": 1,
        "raises": 1,
        "rises": 1,
    }
    m = re.search(r"\b(" + "|".join(words) + r")\b", str(value).lower())
    if not m:
        _fail(path, value, "a direction (decreases / increases)")
    return words[m.group(1)]


def percent(path: str, value) -> float:
    """``"2.38%"`` -> 2.38."""
    return number(path, value, "%")


def after(path: str, value, key: str) -> float:
    """The number after ``key`` and ``=`` (or ``>=``), e.g. ``after(.., "s>=", "needs s>=4")``."""
    m = re.search(rf"{re.escape(key)}\s*({_NUM})", str(value))
    if not m:
        _fail(path, value, f"'{key} <number>'")
    return float(m.group(1))


# ---- formulas --------------------------------------------------------------------------------
_OPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}


def formula(path: str, text: str, names: dict[str, float]) -> float:
    """Evaluate a paper formula (``"3/(2 eps^4)"``, ``"alpha*||f_ij|| - f_ij3"``) with ``names``.

    ``||x||`` is the name ``|x|``-free ``norm_x``; ``^`` is a power, ``^-1/2`` the power -1/2;
    a space or a bracket between factors is a product. Only arithmetic is allowed."""
    s = re.sub(r"\|\|(\w+)\|\|", r" norm_\1 ", text)
    s = re.sub(r"\^\s*(-?\d+/\d+)", r"**(\1)", s).replace("^", "**")
    s = re.sub(r"(\d|\w|\))\s+(?=[\w(])", r"\1*", s.strip())
    s = re.sub(r"(\d)(?=[A-Za-z_(])", r"\1*", s)
    try:
        tree = ast.parse(s, mode="eval")
    except SyntaxError:
        _fail(path, text, "an arithmetic formula")

    def ev(n):
        if isinstance(n, ast.Expression):
            return ev(n.body)
        if isinstance(n, ast.Constant) and isinstance(n.value, int | float):
            return float(n.value)
        if isinstance(n, ast.Name) and n.id in names:
            return float(names[n.id])
        if isinstance(n, ast.BinOp) and type(n.op) in _OPS:
            return _OPS[type(n.op)](ev(n.left), ev(n.right))
        if isinstance(n, ast.UnaryOp) and type(n.op) in _OPS:
            return _OPS[type(n.op)](ev(n.operand))
        _fail(path, text, f"a formula in {sorted(names)}")

    return ev(tree)


def definitions(path: str, text: str) -> dict[str, str]:
    """``"x = 1, a = 3/(2 eps^4), b = 4/eps^3"`` -> ``{"x": "1", "a": "3/(2 eps^4)", ...}``
    (each ``name = formula`` up to the next comma or semicolon at bracket depth 0)."""
    parts, depth, cur = [], 0, ""
    for ch in str(text):
        depth += ch == "("
        depth -= ch == ")"
        if ch in ",;" and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    out = {}
    for p in parts:
        m = re.fullmatch(r"\s*([A-Za-z_]\w*)\s*=\s*(.+?)\s*", p)
        if m:
            out[m.group(1)] = m.group(2)
    return out


#: SI factor and quantity of the units the claims file may name (value_SI = factor * value).
UNITS = {
    "N": ("force", 1.0),
    "mm": ("length", 1e-3),
    "m": ("length", 1.0),
    "N/mm": ("contact stiffness", 1e3),
    "N/m": ("contact stiffness", 1.0),
    "N mm/rad": ("joint stiffness", 1e-3),
    "N m/rad": ("joint stiffness", 1.0),
    "N·mm/rad": ("joint stiffness", 1e-3),
    "N·m/rad": ("joint stiffness", 1.0),
}


def unit(path: str, value) -> tuple[str, float]:
    """``(quantity, SI factor)`` of a unit name (see :data:`UNITS`)."""
    key = re.sub(r"\s+", " ", str(value).strip())
    if key not in UNITS:
        _fail(path, value, "a unit among " + ", ".join(UNITS))
    return UNITS[key]


def is_close(a: float, b: float, rtol: float) -> bool:
    return not (math.isnan(a) or math.isnan(b)) and abs(a - b) <= rtol * abs(b)
