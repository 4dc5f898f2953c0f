"""Arguments and helpers shared by sub-commands."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import sys
from collections.abc import Iterable

from ..errors import InputError, SynergraspWarning
from ..io.grasp_file import load_grasp_setup
from ..io.jsonable import to_jsonable


def require_extra(command: str, extra: str, modules: Iterable[str]) -> None:
    """Fail before any work if an optional package ``command`` needs is not installed.

    ``extra`` is the name of the optional-dependency group in ``pyproject.toml`` that installs
    ``modules`` (top-level import names); raises :class:`InputError` (one CLI line, exit 2).
    """
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise InputError(
            f"{command}: expected the optional packages {', '.join(missing)} (the '{extra}' "
            f"extra), got them not installed; install them with: pip install 'synergrasp[{extra}]'"
        )


def add_grasp_argument(p) -> None:
    p.add_argument("grasp", metavar="GRASP.toml", help="grasp file")


def add_synergy_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--synergies", type=int, metavar="N", help="engage the first N synergies")
    g.add_argument(
        "--subset", metavar="I,J,...", help="engage these synergies (1-based), e.g. 1,3,4"
    )


def parse_subset(text: str | None) -> list[int] | None:
    """``"1,3,4"`` → ``[1, 3, 4]``; a clear error for anything else."""
    if text is None:
        return None
    try:
        out = [int(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        raise InputError(
            f"--subset: expected comma-separated synergy numbers like 1,3,4, got {text!r}"
        ) from None
    if not out:
        raise InputError("--subset: expected at least one synergy number")
    return out


def grasp_setup(args):
    """The :class:`~synergrasp.io.grasp_file.GraspSetup` of ``args.grasp`` (grasp, object,
    contact search), its grasp with any ``--mu``/``--mu-t``/``--f-min``/``--f-max`` overrides of
    :func:`add_force_overrides`."""
    setup = load_grasp_setup(args.grasp)
    return dataclasses.replace(setup, grasp=apply_force_overrides(setup.grasp, args))


def grasp_and_synergies(args):
    """The grasp of ``args.grasp`` (with the overrides, see :func:`grasp_setup`) and the
    ``first``/``subset`` selection."""
    grasp = grasp_setup(args).grasp
    return grasp, {"first": args.synergies, "subset": parse_subset(args.subset)}


#: Warnings caught while the command runs (``warnings.catch_warnings(record=True)`` in
#: :func:`synergrasp.cli.app.main`), and the sanity-warning lines already printed.
CAUGHT: list = []
SHOWN: set[str] = set()


def sanity_warnings() -> list[dict]:
    """The distinct sanity warnings caught so far: ``{"category": ..., "message": ...}``."""
    out, seen = [], set()
    for w in CAUGHT:
        text = str(w.message).replace("\n", " ")
        if issubclass(w.category, SynergraspWarning) and text not in seen:
            seen.add(text)
            out.append({"category": w.category.__name__, "message": text})
    return out


def flush_warnings() -> None:
    """Print each sanity warning not yet printed to stderr, one line each."""
    for w in sanity_warnings():
        if w["message"] not in SHOWN:
            SHOWN.add(w["message"])
            print(f"synergrasp: warning: {w['message']} [{w['category']}]", file=sys.stderr)


def print_json(obj) -> None:
    """``obj`` as JSON on stdout; a dict gains ``warnings``: the sanity warnings (may be [])."""
    if isinstance(obj, dict):
        obj = {**obj, "warnings": sanity_warnings()}
    json.dump(to_jsonable(obj), sys.stdout, indent=1)
    sys.stdout.write("\n")


def add_force_overrides(p, limits: bool = True) -> None:
    """``--mu``, ``--mu-t`` (and with ``limits`` ``--f-min``, ``--f-max``) replacing the grasp
    file's values."""
    p.add_argument("--mu", type=float, help="friction coefficient (overrides the file)")
    p.add_argument("--mu-t", type=float, help="torsional friction coefficient, m (overrides)")
    if limits:
        p.add_argument("--f-min", type=float, help="least normal force, N (overrides)")
        p.add_argument("--f-max", type=float, help="largest contact force, N; inf for none")


def apply_force_overrides(grasp, args):
    """``grasp`` with the ``--mu``/``--mu-t``/``--f-min``/``--f-max`` values given."""
    keys = ("mu", "mu_t", "f_min", "f_max")
    new = {k: v for k in keys if (v := getattr(args, k, None)) is not None}
    return dataclasses.replace(grasp, **new) if new else grasp


def contact_rows(grasp, f) -> list[dict]:
    """Per contact: finger, link, type, force in its contact frame and in the palm frame."""
    from ..forces.optimize import palm_forces

    f_P, m_P = palm_forces(grasp.resolved_contacts, f)
    rows, o = [], 0
    for i, ct in enumerate(grasp.resolved_contacts):
        rows.append(
            {
                "finger": ct.finger,
                "link": ct.link,
                "type": ct.type.value,
                "f_contact": f[o : o + ct.size],
                "f_palm": f_P[i],
                "m_palm": m_P[i],
            }
        )
        o += ct.size
    return rows


def format_contact_rows(rows) -> str:
    """The rows of :func:`contact_rows` as a text table (N, N·m)."""
    out = [
        "  contact            type          f (contact frame: t1 t2 n [m_n])     f (palm: x y z)"
    ]
    for r in rows:
        fc = " ".join(f"{v:9.4f}" for v in r["f_contact"])
        fp = " ".join(f"{v:9.4f}" for v in r["f_palm"])
        out.append(
            f"  {(r['finger'] + ' ' + str(r['link'])).strip():18s} {r['type']:13s} {fc:38s} {fp}"
        )
    return "\n".join(out)
