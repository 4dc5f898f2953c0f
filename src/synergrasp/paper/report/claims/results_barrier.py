"""Result rules for the barrier V (Section 5.3): its trend against the number of synergies and
its sensitivity to mu, f_min and f_max.
"""

from __future__ import annotations

import re

import numpy as np

from . import read
from .curves import monotone, plateau_from
from .verdicts import DIFFERS, NOT_COMPARABLE, RECON, verdict

_PART = {"friction": "V_f", "mu": "V_f", "fmin": "V_m", "fmax": "V_M"}


def v_trend(ctx, claim):
    text = str(claim.value)
    sign = read.direction(claim.path, text)
    m = re.search(r"s\s*=\s*(\d+)\s*\.\.\s*(\d+)", text)
    if not m:
        read._fail(claim.path, text, "'s=<a>..<b>'")
    first_p, flat_p = int(m.group(1)), int(m.group(2))
    dom_p = _PART[
        read.word(
            claim.path,
            read.search(claim.path, r"dominant term ([^;]+)", text).group(1),
            {"friction": "friction", "v_mu": "mu", "fmin": "fmin", "fmax": "fmax"},
        )
    ]
    theta_part = read.search(claim.path, r"theta_\d+[^;]*", text).group(0)
    theta_p, theta_dir = (
        int(read.after(claim.path, theta_part, "theta_")),
        read.direction(claim.path, theta_part),
    )
    follows_p = "Theta follows V" in text
    d = ctx.barrier("cherry").set_index("s").sort_index()
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "V never defined", DIFFERS, f"no strictly feasible force; {RECON}"
    first = int(ok.index[0])
    mono, flat = monotone(ok["V"], sign), plateau_from(ok["V"], flat_p)
    dom = ok[["V_f", "V_m", "V_M"]].mean().idxmax()
    th = ok[[c for c in ok.columns if c.startswith("theta_")]]
    most = int(np.argmax(theta_dir * (th.iloc[-1].to_numpy() - th.iloc[0].to_numpy()))) + 1
    follows = bool(np.corrcoef(ok["Theta"], ok["V"])[0, 1] > 0) if len(ok) > 2 else False
    ours = (
        f"V defined from s = {first}, {'monotone' if mono else 'not monotone'}, "
        f"{'constant' if flat else 'not constant'} from s = {flat_p}; dominant part {dom}; "
        f"theta_{most} changes most; {'Theta follows V' if follows else 'Theta does not follow V'}"
    )
    good = (
        mono
        and flat
        and first == first_p
        and dom == dom_p
        and most == theta_p
        and follows == follows_p
    )
    return ours, *verdict(
        good, "every part of the trend holds", f"at least one part differs; {RECON}"
    )


def _monotone_in(ctx, layout, col, sign_V):
    """Does V rise (``sign_V = +1``) or fall with ``col`` at every s where all are defined?"""
    piv = ctx.barrier(layout, col).pivot_table(index="s", columns=col, values="V").dropna()
    if piv.empty or piv.shape[1] < 2:
        return None, "no s where every setting is defined", []
    ok = bool(np.all(sign_V * np.diff(piv.to_numpy(), axis=1) > 0))
    word = "rises" if sign_V > 0 else "falls"
    return (
        ok,
        f"{word} with {col} at every s ({len(piv)} s values)" if ok else f"not monotone in {col}",
        list(piv.columns),
    )


def v_sensitivity(layout, names=("mu", "fmin", "fmax")):
    """V against mu, f_min, f_max: tightening a constraint (less friction, more least force, a
    smaller largest force) raises V, relaxing lowers it (the direction read from the text if it
    says one, else this physical reading of Figs. 12 and 19)."""

    def ev(ctx, claim):
        text = f"{claim.value} ({claim.path.rsplit('/', 1)[1].replace('_', ' ')})"
        relax = -1
        if re.search(r"\b(lowers|raises)\b", text):
            relax = read.direction(claim.path, text)
        named = [n for n in names if re.search(rf"\b{n}\b", text)]
        if not named:
            read._fail(claim.path, text, "the parameters varied (mu, fmin, fmax)")
        col = {"mu": ("mu", 1), "fmin": ("f_min", -1), "fmax": ("f_max", 1)}
        checks, missing = [], []
        for n in named:
            c, relax_dir = col[n]
            ok, txt, values = _monotone_in(ctx, layout, c, relax * relax_dir)
            rng = re.search(rf"\b{n}\s+({read._NUM})\s*->\s*({read._NUM})", text)
            if rng and not {float(rng.group(1)), float(rng.group(2))} <= set(values):
                missing.append(f"{n} {rng.group(1)} -> {rng.group(2)}")
            checks.append((ok, f"V {txt}"))
        ours = "; ".join(t for _, t in checks)
        if missing:
            return ours, NOT_COMPARABLE, "we do not study " + ", ".join(missing)
        return ours, *verdict(
            all(c is True for c, _ in checks),
            f"V {'falls' if relax < 0 else 'rises'} as the constraints are relaxed",
            "some direction differs (see our value)",
        )

    return ev
