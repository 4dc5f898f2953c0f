"""Input rules for the barrier's definitions (41)-(42): the paper's formulas evaluated against
:func:`synergrasp.forces.barrier.barrier_function` on test forces.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ....forces.barrier import barrier_function
from . import read
from .verdicts import same

# ---- the barrier's definitions, evaluated against synergrasp.forces.barrier --------------------
_MU, _FMIN, _FMAX, _EPS = 0.5, 1.0, 30.0, 0.5
#: Test forces (t1, t2, n) in N: inside and outside (41)'s switch point, cone interior and edge.
_FORCES = ((0.1, -0.2, 1.2), (0.4, 0.1, 2.0), (2.0, 1.0, 5.0), (0.0, 0.0, 29.8), (0.3, 0.3, 1.45))


def _barrier(f):
    B = barrier_function(np.zeros((3, 0)), ["hard_finger"], _MU, 1.0, _FMIN, _FMAX, _EPS)
    f0 = np.zeros(3)
    f0[B.cones.normal[0]] = f[2]
    t = [i for i in range(3) if i != B.cones.normal[0]]
    f0[t] = f[:2]
    B = barrier_function(np.zeros((3, 0)), ["hard_finger"], _MU, 1.0, _FMIN, _FMAX, _EPS, f0=f0)
    return B, B.psi(np.zeros(0))


def _paper_psi(path, text, f):
    d = read.definitions(path, text)
    expr = re.split(r",", str(text))[0]
    names = {
        "mu": _MU,
        "fmin": _FMIN,
        "fmax": _FMAX,
        "norm_f_ij": float(np.linalg.norm(f)),
        "f_ij3": f[2],
    }
    for k, v in d.items():
        names[k] = read.formula(path, v, names)
    return read.formula(path, expr, names)


def psi_rule(key):
    def ev(ctx, claim):
        err = max(
            abs(
                _paper_psi(claim.path, claim.value, np.array(f))
                - float(_barrier(np.array(f))[1][key][0])
            )
            for f in _FORCES
        )
        ours = {
            "f": "alpha ||f_i|| - f_in, alpha = (1 + mu^2)^-1/2",
            "m": "f_min - f_in",
            "M": "||f_i|| - f_max",
        }[key] + f" (synergrasp.forces.barrier; paper's formula evaluated, |diff| = {err:.1e} N)"
        return ours, *same(err < 1e-12, "the same expression", "a different expression")

    return ev


def V_ij_rule(ctx, claim):
    text = str(claim.value)
    inner = re.match(r"\s*(.+?)\s+inside", text)
    outer = re.search(r",\s*(.+?)\s+outside", text)
    if not (inner and outer):
        read._fail(claim.path, text, "'<formula> inside ..., <formula> outside'")
    d = {
        k: re.sub(r"\s*\([^()]*\s[A-Za-z]{2,}\s[^()]*\)\s*$", "", v)
        for k, v in read.definitions(claim.path, text).items()
    }
    err = 0.0
    for f in _FORCES:
        B, psi = _barrier(np.array(f))
        names = {"eps": _EPS}
        for k in ("d", "a", "b", "c"):
            names[k] = read.formula(claim.path, d.get(k, "nan"), {**names, "nan": math.nan})
        total = 0.0
        for p in np.concatenate(list(psi.values())):
            form = inner.group(1) if p < -_EPS else outer.group(1)
            total += read.formula(claim.path, form, {**names, "psi": float(p)})
        err = max(err, abs(total - B.value(np.zeros(0))) / abs(total))
    ours = (
        "V = 1/(2 psi^2) for psi < -eps, a psi^2 + b psi + c otherwise, a = 3/(2 eps^4), "
        f"b = 4/eps^3, c = 3/eps^2 (synergrasp.forces.barrier; paper's evaluated, rel. diff {err:.1e})"
    )
    return ours, *same(err < 1e-12, "the same function (41)", "a different function")


def quality_rule(ctx, claim):
    text = str(claim.value).replace("V(y*)", "V")
    d = ctx.barrier("cherry")
    d = d[d["status"] == "optimal"]
    err = max(
        abs(read.formula(claim.path, text, {"V": v}) - q) / q
        for v, q in zip(d["V"], d["quality"], strict=True)
    )
    return f"1/V(y*) (column 'quality'; rel. diff {err:.1e})", *same(
        err < 1e-12, "the same index", "a different index"
    )
