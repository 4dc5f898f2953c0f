"""The hand's parts from a compiled ``MjModel``: links, couplings, limits, stiffness, geoms.

Reads only the compiled model's arrays (no XML); see :mod:`.model_file` for what is modelled.
MuJoCo's enumerations are used by value (joint: free 0, ball 1, slide 2, hinge 3; geom: sphere
2, capsule 3, cylinder 5, box 6, mesh 7; equality: joint 2; wrap: joint 1; transmission: joint
0, tendon 3; bias: affine 1) so that this module needs no ``import mujoco``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model.geometry import Geom, GeomKind
from ..model.hand import Coupling, HandInfo
from ..model.tree import Joint, JointType, Link

_GEOM_KINDS = {2: GeomKind.SPHERE, 3: GeomKind.CAPSULE, 5: GeomKind.CYLINDER, 6: GeomKind.BOX}
_GEOM_SIZES = {2: 1, 3: 2, 5: 2, 6: 3}


@dataclass(frozen=True)
class HandParts:
    name: str
    links: tuple[Link, ...]
    C: np.ndarray
    q0: np.ndarray
    coordinates: tuple[str, ...]
    info: HandInfo


def quat_matrix(q) -> np.ndarray:
    """Rotation (3, 3) of a unit quaternion ``(w, x, y, z)`` (MuJoCo's order)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def pose(pos, quat) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = quat_matrix(quat)
    X[:3, 3] = pos
    return X


def _names(model, kind: str, count: int, prefix: str) -> list[str]:
    return [getattr(model, kind)(i).name or f"{prefix}{i}" for i in range(count)]


def _default_root(model, bodies: list[str]) -> int:
    parent = model.body_parentid
    tops = [b for b in range(1, model.nbody) if parent[b] == 0]
    moving = [
        b
        for b in tops
        if any(_in_subtree(parent, model.jnt_bodyid[j], b) for j in range(model.njnt))
    ]
    if len(moving) != 1:
        raise InputError(
            f"hand.root: expected the name of the palm link: the model has {len(moving)} moving "
            f"top-level bodies ({', '.join(bodies[b] for b in moving) or 'none'}); give root"
        )
    return moving[0]


def _in_subtree(parent, b: int, top: int) -> bool:
    while b > 0:
        if b == top:
            return True
        b = parent[b]
    return b == top


def _geoms(model, b: int, geom_names: list[str]) -> tuple[tuple[Geom, ...], list[str]]:
    out, skipped = [], []
    for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b]):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        t = int(model.geom_type[g])
        X = pose(model.geom_pos[g], model.geom_quat[g])
        if t in _GEOM_KINDS:
            size = model.geom_size[g][: _GEOM_SIZES[t]]
            out.append(Geom(_GEOM_KINDS[t], size, X, name=geom_names[g]))
        elif t == 7:
            m = int(model.geom_dataid[g])
            v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
            f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
            V = np.array(model.mesh_vert[v0 : v0 + nv], dtype=float)
            F = np.array(model.mesh_face[f0 : f0 + nf], dtype=np.int64)
            out.append(Geom(GeomKind.MESH, np.zeros(0), X, V, F, geom_names[g]))
        else:
            skipped.append(geom_names[g])
    return tuple(out), skipped


def build_parts(model, label: str, root, fingers, ratio: float) -> HandParts:
    """See :mod:`.model_file`; ``label`` names the file in messages."""
    bodies = _names(model, "body", model.nbody, "body")
    jnames = _names(model, "joint", model.njnt, "joint")
    gnames = _names(model, "geom", model.ngeom, "geom")
    parent = model.body_parentid
    if root is None:
        r = _default_root(model, bodies)
    elif root not in bodies[1:]:
        raise InputError(
            f"hand.root: expected a link of {label} ({', '.join(map(repr, bodies[1:12]))}"
            f"{', ...' if model.nbody > 12 else ''}), got {root!r}"
        )
    else:
        r = bodies.index(root)
    kept = [b for b in range(model.nbody) if _in_subtree(parent, b, r)]
    chains = [b for b in kept if parent[b] == r]
    if fingers is not None:
        names = [bodies[b] for b in chains]
        for f in fingers:
            if f not in names:
                raise InputError(
                    f"hand.fingers: expected chains of {bodies[r]!r} ({', '.join(map(repr, names))}), "
                    f"got {f!r}"
                )
        chains = [b for b in chains if bodies[b] in fingers]
        kept = [b for b in kept if b == r or any(_in_subtree(parent, b, c) for c in chains)]
    kept_set = set(kept)
    notes: list[str] = []

    # joint ids in tree order ------------------------------------------------------------------
    def body_joints(b: int) -> range:  # the root's own joints are held at qpos0: P is its frame
        return (
            range(0)
            if b == r
            else range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
        )

    joints = [j for b in kept for j in body_joints(b)]
    jindex = {j: k for k, j in enumerate(joints)}
    nq = len(joints)
    jn = [jnames[j] for j in joints]
    effort_src: dict[str, str] = {}
    effort: dict[int, float] = {}

    # actuators: which joints they drive, stiffness, effort ---------------------------------
    def transmission(a: int) -> np.ndarray | None:
        vec = np.zeros(nq)
        gear = float(model.actuator_gear[a][0])
        tid = int(model.actuator_trnid[a][0])
        if model.actuator_trntype[a] == 0 and tid in jindex:
            vec[jindex[tid]] = gear
            return vec
        if model.actuator_trntype[a] == 3:
            wraps = _tendon_joints(model, tid)
            if wraps and all(j in jindex for j, _ in wraps):
                for j, c in wraps:
                    vec[jindex[j]] += gear * c
                return vec
        return None

    anames = _names(model, "actuator", model.nu, "actuator")
    K_q = np.zeros((nq, nq))
    driven, stiff_from = set(), []
    for a in range(model.nu):
        vec = transmission(a)
        if vec is None:
            continue
        driven |= {jn[k] for k in np.flatnonzero(vec)}
        kp = -float(model.actuator_biasprm[a][1])
        if model.actuator_biastype[a] == 1 and kp > 0:
            K_q += kp * np.outer(vec, vec)
            stiff_from.append(anames[a])
        if model.actuator_trntype[a] == 0 and model.actuator_forcelimited[a]:
            k = int(np.flatnonzero(vec)[0])
            if jn[k] not in effort_src and not model.jnt_actfrclimited[joints[k]]:
                e = float(np.max(np.abs(model.actuator_forcerange[a])) * abs(vec[k]))
                effort_src[jn[k]] = f"actuator {anames[a]!r} forcerange × |gear|"
                effort[joints[k]] = e

    # joints and links -----------------------------------------------------------------------
    links = []
    for b in kept:
        lj = []
        for j in body_joints(b):
            t = int(model.jnt_type[j])
            if t in (0, 1):
                kind = "free" if t == 0 else "ball"
                raise InputError(
                    f"{label}: joint {jnames[j]!r}: a {kind} joint is not supported; expected "
                    "hinge, slide or none (fixed) below the palm"
                )
            limits = model.jnt_range[j] if model.jnt_limited[j] else np.array([-np.inf, np.inf])
            e = effort.get(j, np.inf)
            if model.jnt_actfrclimited[j]:
                e = float(np.max(np.abs(model.jnt_actfrcrange[j])))
                effort_src[jnames[j]] = "the joint's actuatorfrcrange (URDF <limit effort>)"
            lj.append(
                Joint(
                    jnames[j],
                    JointType.REVOLUTE if t == 3 else JointType.PRISMATIC,
                    model.jnt_axis[j],
                    model.jnt_pos[j],
                    float(model.qpos0[model.jnt_qposadr[j]]),
                    limits,
                    e,
                )
            )
        X_pre = np.eye(4) if b == r else pose(model.body_pos[b], model.body_quat[b])
        geoms, skipped = _geoms(model, b, gnames)
        if skipped:
            notes.append(f"link {bodies[b]!r}: geoms {skipped} (plane/ellipsoid/other) not kept")
        links.append(
            Link(
                bodies[b], None if b == r else bodies[parent[b]], X_pre, tuple(lj), np.eye(4), geoms
            )
        )

    # couplings ------------------------------------------------------------------------------
    deps: dict[int, tuple[int | None, float, float, str]] = {}

    def add(dep: int, of: int | None, mult: float, off: float, src: str):
        if dep in deps:
            raise InputError(
                f"{label}: joint {jnames[dep]!r} is coupled twice ({deps[dep][3]}; {src}); "
                "keep one coupling per joint"
            )
        deps[dep] = (of, mult, off, src)

    enames = _names(model, "equality", model.neq, "equality")
    for e in range(model.neq):
        if not model.eq_active0[e]:
            continue
        j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        if model.eq_type[e] != 2:
            if model.eq_type[e] in (0, 1) and {model.eq_obj1id[e], model.eq_obj2id[e]} & kept_set:
                notes.append(f"equality {enames[e]!r} (connect/weld) is not modelled")
            continue
        if j1 not in jindex and (j2 < 0 or j2 not in jindex):
            continue
        pc = np.asarray(model.eq_data[e][:5], dtype=float)
        if j2 >= 0 and np.any(pc[2:] != 0):
            deg = int(np.flatnonzero(pc)[-1])
            raise InputError(
                f"{label}: equality {enames[e]!r}: joint {jnames[j1]!r} is a polynomial of degree "
                f"{deg} of {jnames[j2]!r} (polycoef {pc.tolist()}); expected a linear coupling "
                "(polycoef c0 c1 0 0 0)"
            )
        if j1 not in jindex or (j2 >= 0 and j2 not in jindex):
            raise InputError(
                f"{label}: equality {enames[e]!r} couples a kept joint to one outside the hand "
                f"({jnames[j1]!r}, {jnames[j2] if j2 >= 0 else None!r}); keep both (root, fingers)"
            )
        y0 = float(model.qpos0[model.jnt_qposadr[j1]])
        if j2 < 0:
            add(j1, None, 0.0, y0 + pc[0], f"equality {enames[e]!r} (constant)")
        else:
            x0 = float(model.qpos0[model.jnt_qposadr[j2]])
            add(j1, j2, pc[1], y0 + pc[0] - pc[1] * x0, f"equality {enames[e]!r}")
    tnames = _names(model, "tendon", model.ntendon, "tendon")
    ignored = 0
    for t in range(model.ntendon):
        wraps = _tendon_joints(model, t)
        if not wraps or not all(j in jindex for j, _ in wraps):
            continue
        lim = model.tendon_range[t]
        if len(wraps) == 2 and model.tendon_limited[t]:
            span = sum(abs(c) * np.ptp(model.jnt_range[j]) for j, c in wraps)
            if lim[1] - lim[0] <= ratio * span:
                (ja, ca), (jb, cb) = wraps
                if jnames[ja] in driven and jnames[jb] not in driven:
                    (ja, ca), (jb, cb) = (jb, cb), (ja, ca)
                mid = 0.5 * (lim[0] + lim[1])
                add(ja, jb, -cb / ca, mid / ca, f"fixed tendon {tnames[t]!r}")
                continue
        ignored += 1
    if ignored:
        notes.append(f"{ignored} fixed tendons are length limits, not couplings; not modelled")

    C, q0 = _coupling_matrix(nq, jindex, deps, jnames, label)
    independent = [k for k in range(nq) if joints[k] not in deps]
    coords = tuple(jn[k] for k in independent)
    couplings = tuple(
        Coupling(jnames[d], jnames[of] if of is not None else "", m, o, src)
        for d, (of, m, o, src) in sorted(deps.items())
    )

    # per-coordinate effort and stiffness ------------------------------------------------------
    all_joints = {j.name: j for lk in links for j in lk.joints}
    efforts = np.array([all_joints[c].effort for c in coords])
    K = C.T @ K_q @ C
    if stiff_from and np.linalg.eigvalsh(0.5 * (K + K.T))[0] > 0:
        stiffness = 0.5 * (K + K.T)
        src = f"position-actuator gains kp·gear² of {len(stiff_from)} actuators ({stiff_from[0]}, ...), K = C^T K_q C"
    else:
        stiffness = None
        loose = [c for i, c in enumerate(coords) if K[i, i] <= 0]
        src = (
            "none in the file (no position actuators); the grasp's k_ss or C_q is used"
            if not stiff_from
            else f"actuators leave {len(loose)} coordinates without stiffness ({', '.join(loose[:4])}"
            f"{', ...' if len(loose) > 4 else ''}); the grasp's k_ss or C_q is used"
        )
    info = HandInfo(
        source=label,
        couplings=couplings,
        effort_limits=efforts if np.isfinite(efforts).any() else None,
        joint_stiffness=stiffness,
        stiffness_source=src,
        notes=tuple(notes),
    )
    name = model.names[: model.names.index(b"\0")].decode() if model.names else ""
    if not name or name == "MuJoCo Model":  # MuJoCo's name for a model without one
        name = label.rsplit(".", 1)[0]
    return HandParts(name, tuple(links), C, q0, coords, info)


def _tendon_joints(model, t: int) -> list[tuple[int, float]]:
    """``(joint id, coef)`` of a fixed tendon's wraps; empty if it wraps anything else."""
    a, n = model.tendon_adr[t], model.tendon_num[t]
    if np.any(model.wrap_type[a : a + n] != 1):
        return []
    return [(int(model.wrap_objid[w]), float(model.wrap_prm[w])) for w in range(a, a + n)]


def _coupling_matrix(nq, jindex, deps, jnames, label):
    """``C`` (nq, n) and ``q_0`` (nq,) from the dependencies, following chains of couplings."""
    joints = sorted(jindex, key=jindex.get)
    independent = [j for j in joints if j not in deps]
    col = {j: i for i, j in enumerate(independent)}
    rows: dict[int, tuple[np.ndarray, float]] = {}

    def row(j: int, path: tuple[int, ...]) -> tuple[np.ndarray, float]:
        if j in rows:
            return rows[j]
        if j in path:
            cyc = " -> ".join(jnames[k] for k in path[path.index(j) :] + (j,))
            raise InputError(
                f"{label}: couplings form a cycle ({cyc}); expected each mimic / equality chain "
                "to end at an independent joint"
            )
        if j not in deps:
            r = np.zeros(len(independent))
            r[col[j]] = 1.0
            rows[j] = (r, 0.0)
            return rows[j]
        of, m, off, _ = deps[j]
        if of is None:
            rows[j] = (np.zeros(len(independent)), off)
        else:
            r, o = row(of, path + (j,))
            rows[j] = (m * r, m * o + off)
        return rows[j]

    C = np.zeros((nq, len(independent)))
    q0 = np.zeros(nq)
    for j in joints:
        C[jindex[j]], q0[jindex[j]] = row(j, ())
    return C, q0
