"""``synergrasp hand``: the kinematic tree of a hand model file (or of a grasp file's hand)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..hands.model_file import load_hand
from ..io.grasp_file import build_hand, load_grasp_file
from ._common import print_json


def register(sub) -> None:
    p = sub.add_parser(
        "hand",
        help="the kinematic tree of a hand model file (MJCF, URDF) or a grasp file's hand",
        description="Print a hand's links, joints (type, axis, limits, effort), couplings, "
        "coordinates and stiffness, and where each came from.",
    )
    p.add_argument(
        "file", metavar="FILE", help="an .xml / .urdf model file, pkg://..., or a grasp file"
    )
    p.add_argument("--root", help="the palm link (default: the model's root)")
    p.add_argument("--fingers", metavar="A,B,...", help="chains to keep (default: all)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def hand_dict(hand) -> dict:
    """What ``hand --json`` prints."""
    links = []
    for lk in hand.tree.links:
        links.append(
            {
                "name": lk.name,
                "parent": lk.parent,
                "chain": hand.chain_of(lk.name),
                "joints": [
                    {
                        "name": j.name,
                        "type": j.type.value,
                        "axis": j.axis,
                        "pos": j.pos,
                        "limits": j.limits,
                        "effort": j.effort,
                    }
                    for j in lk.joints
                ],
                "geoms": [{"name": g.name, "kind": g.kind.value, "size": g.size} for g in lk.geoms],
            }
        )
    info = hand.info
    return {
        "name": hand.name,
        "source": info.source,
        "root": hand.tree.root,
        "chains": list(hand.finger_names),
        "links": links,
        "couplings": [vars(c) for c in info.couplings],
        "coordinates": list(hand.coordinate_names),
        "coupling_C": hand.coupling,
        "offset_q0": hand.offset,
        "coordinate_limits": hand.coordinate_limits,
        "effort_limits": hand.effort_limits,
        "joint_stiffness": hand.joint_stiffness,
        "stiffness_source": info.stiffness_source,
        "notes": list(info.notes),
    }


def _fmt(v) -> str:
    return np.array2string(np.asarray(v, float), precision=4, suppress_small=True)


def hand_text(hand) -> str:
    info = hand.info
    lines = [
        f"hand {hand.name} ({info.source}): {len(hand.link_names)} links, {hand.n_joints} joints, "
        f"{hand.n} coordinates; root (palm frame P) {hand.tree.root!r}; "
        f"chains {', '.join(hand.finger_names)}",
        "links (parent <- link: joints; collision geoms):",
    ]
    for lk in hand.tree.links:
        geoms = ", ".join(g.kind.value for g in lk.geoms) or "none"
        head = f"  {lk.name}" + (f" <- {lk.parent}" if lk.parent else " (root)")
        lines.append(f"{head}; geoms: {geoms}")
        for j in lk.joints:
            effort = "" if not np.isfinite(j.effort) else f" effort {j.effort:.4g}"
            lines.append(
                f"      joint {j.name}: {j.type.value} axis {_fmt(j.axis)} limits "
                f"{_fmt(j.limits)}{effort}"
            )
    lines.append("couplings (q_joint = multiplier · q_of + offset):")
    for c in info.couplings or ():
        of = f"{c.multiplier:.6g} · {c.of} + " if c.of else ""
        lines.append(f"  {c.joint} = {of}{c.offset:.6g}   from {c.source}")
    if not info.couplings:
        lines.append("  none")
    lines.append(f"coordinates x ({hand.n}): {', '.join(hand.coordinate_names)}")
    eff = hand.effort_limits
    lines.append(
        f"effort limits per coordinate: {'none in the file' if eff is None else _fmt(eff)}"
    )
    K = hand.joint_stiffness
    diag = "" if K is None else f" (diagonal {_fmt(np.diag(K))} N·m/rad)"
    lines.append(f"joint stiffness: {info.stiffness_source}{diag}")
    lines += [f"note: {n}" for n in info.notes]
    return "\n".join(lines)


def run(args) -> int:
    fingers = None if args.fingers is None else [f for f in args.fingers.split(",") if f]
    used = None
    if Path(args.file).suffix.lower() == ".toml":
        gf = load_grasp_file(args.file)
        hand = build_hand(gf.hand, Path(args.file).parent)
        used = grasp_stiffness_source(gf, hand)
    else:
        hand = load_hand(args.file, root=args.root, fingers=fingers)
    if args.json:
        print_json(hand_dict(hand) | ({"grasp_stiffness": used} if used else {}))
    else:
        print(hand_text(hand) + (f"\ngrasp stiffness used: {used}" if used else ""))
    return 0


def grasp_stiffness_source(gf, hand) -> str:
    """Which joint stiffness a grasp file's grasp uses, and where it comes from."""
    st = gf.stiffness
    if st.C_q is not None:
        return "the grasp file's stiffness.C_q"
    if "k_ss" in st.model_fields_set or hand.joint_stiffness is None:
        how = "the grasp file's stiffness.k_ss" if "k_ss" in st.model_fields_set else "the default"
        return f"k_ss = {st.k_ss:g} N·m/rad on every coordinate ({how})"
    return f"the model file's: {hand.info.stiffness_source}"
