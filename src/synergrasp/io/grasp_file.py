"""Grasp files: one TOML file describes a grasp completely (SI units, palm frame P).

The schema is the pydantic model :class:`GraspFile`; the documentation's grasp-file reference is
generated from it. A minimal file::

    [hand]
    builtin = "paradigmatic"

    [posture]
    base = "synergy_mean"

    [object]
    centre = [-0.0265, 0.080, -0.058]      # m, in P

    [[contacts]]
    finger = "thumb"
    link = 4                                # nearest point of the limb to the centre

Errors name the file and the field: ``grasp.toml: contacts[1].link: ...``.
"""

from __future__ import annotations

import tomllib
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import check_tau_max
from ..errors import GraspFileError, SynergraspError, SynergraspWarning
from ..hands.paradigmatic import paradigmatic_hand
from ..model.contacts import ContactType
from ..model.grasp import ContactSpec, Grasp
from ..model.hand import Hand
from ..model.kinematics import DHConvention, Finger
from ..model.synergies import SynergyBasis, santello_synergies
from ..model.synergy_pca import warn_if_not_orthonormal
from .grasp_objects import SearchOutcome, build_object, object_w_E, search_contacts
from .grasp_schema import GraspFile, HandSpec, parse_grasp_file
from .synergy_file import load_synergy_file

__all__ = [
    "GraspFile",
    "GraspSetup",
    "build_grasp",
    "build_grasp_setup",
    "build_hand",
    "builtin_grasp_path",
    "load_grasp",
    "load_grasp_file",
    "load_grasp_setup",
    "parse_grasp_file",
]


def build_hand(spec: HandSpec, base_dir: Path | None = None) -> Hand:
    """The :class:`~synergrasp.model.hand.Hand` of a grasp file's ``[hand]`` table (built-in,
    DH or a model file, the latter relative to ``base_dir``)."""
    if spec.file is not None:
        from ..hands.model_file import load_hand

        try:
            return load_hand(spec.file, spec.root, spec.fingers, base_dir=base_dir)
        except SynergraspError as exc:
            msg = str(exc)
            raise GraspFileError(msg if msg.startswith("hand.") else f"hand.file: {msg}") from None
    if spec.builtin == "paradigmatic":
        return paradigmatic_hand(spec.variant, spec.thumb)
    if spec.fingers is None:  # HandSpec's validator rules this out
        raise GraspFileError("hand: expected exactly one of 'builtin' or 'fingers', got neither")
    fingers = []
    for i, f in enumerate(spec.fingers):
        if isinstance(f, str):  # HandSpec's validator rules this out
            raise GraspFileError(f"hand.fingers[{i}]: expected a DH table, got the name {f!r}")
        try:
            fingers.append(
                Finger(
                    f.name,
                    np.array(f.dh),
                    np.array(f.base),
                    tuple(f.joint_names or ()),
                    DHConvention(f.convention),
                    np.array(f.tip),
                )
            )
        except SynergraspError as exc:
            raise GraspFileError(f"hand.fingers[{i}]: {exc}") from None
    C = None if spec.coupling is None else np.array(spec.coupling)
    try:
        return Hand(tuple(fingers), C, tuple(spec.coordinate_names or ()), name="custom")
    except SynergraspError as exc:
        raise GraspFileError(f"hand: {exc}") from None


def build_synergies(gf: GraspFile, hand: Hand, base_dir: Path, source: str):
    """The synergy matrix (n, n_s) or :class:`SynergyBasis` and the mean posture (n,) (rad) of
    the ``[synergies]`` table.

    A synergy file (``csv`` or ``file``, see :mod:`.synergy_file`) must carry its mean posture,
    unless the grasp file gives the posture explicitly (``posture.values``, or
    ``posture.base = "zero"`` written out); columns that are not orthonormal give a
    :class:`~synergrasp.model.synergy_pca.SynergyWarning`.
    """
    spec = gf.synergies
    rel = spec.csv if spec.csv is not None else spec.file
    if rel is not None:
        key = "csv" if spec.csv is not None else "file"
        sf = load_synergy_file(base_dir / rel, f"{source}: synergies.{key}: {rel}")
        if sf.S.shape[0] != hand.n:
            raise GraspFileError(
                f"{source}: synergies: expected a matrix with {hand.n} rows (one per hand "
                f"coordinate), got {sf.S.shape[0]} rows"
            )
        if sf.coordinate_names and tuple(sf.coordinate_names) != tuple(hand.coordinate_names):
            raise GraspFileError(
                f"{source}: synergies.{key}: expected the coordinates "
                f"{', '.join(hand.coordinate_names)}, got {', '.join(sf.coordinate_names)}"
            )
        q_mean = sf.q_mean
        explicit = gf.posture.values is not None or (
            "base" in gf.posture.model_fields_set and gf.posture.base == "zero"
        )
        if q_mean is None and not explicit:
            raise GraspFileError(
                f"{source}: synergies.{key}: {rel!r} has no mean posture; add a row labelled "
                "'mean' (the posture the synergies are centred on, rad; `synergrasp synergies` "
                "writes one) or use an NPZ file with q_mean, or give the posture explicitly "
                '(posture.values, or posture.base = "zero")'
            )
        if q_mean is None:
            q_mean = np.zeros(hand.n)
        elif q_mean.shape != (hand.n,):
            raise GraspFileError(
                f"{source}: synergies.{key}: expected a mean posture of {hand.n} angles, got "
                f"{q_mean.size}"
            )
        warn_if_not_orthonormal(sf.S, f"{source}: synergies.{key}: {rel}")
        synergies: SynergyBasis | np.ndarray = SynergyBasis(
            S=sf.S, q_mean=q_mean, coordinate_names=tuple(hand.coordinate_names), name=rel
        )
    elif spec.builtin == "identity":
        synergies = np.eye(hand.n)
        q_mean = np.zeros(hand.n)
    else:
        if gf.hand.builtin != "paradigmatic":
            raise GraspFileError(
                f"{source}: synergies.builtin: 'santello' needs the paradigmatic hand; "
                "give synergies.csv or builtin = 'identity' for a custom hand"
            )
        synergies = santello_synergies()
        q_mean = synergies.q_mean
    S_full = synergies.S if isinstance(synergies, SynergyBasis) else synergies
    if S_full.shape[0] != hand.n:
        raise GraspFileError(
            f"{source}: synergies: expected a matrix with {hand.n} rows (one per hand "
            f"coordinate), got {S_full.shape[0]} rows"
        )
    return synergies, q_mean


def build_posture(gf: GraspFile, hand: Hand, S_full: np.ndarray, q_mean, source: str):
    """The posture x (n,) (rad) of the ``[posture]`` table."""
    p = gf.posture
    if p.values is not None:
        if len(p.values) != hand.n:
            raise GraspFileError(
                f"{source}: posture.values: expected {hand.n} angles (one per coordinate "
                f"{', '.join(hand.coordinate_names)}), got {len(p.values)}"
            )
        return np.array(p.values)
    x = (q_mean if p.base == "synergy_mean" else np.zeros(hand.n)).copy()
    if p.synergies:
        if len(p.synergies) > S_full.shape[1]:
            raise GraspFileError(
                f"{source}: posture.synergies: expected at most {S_full.shape[1]} "
                f"activations, got {len(p.synergies)}"
            )
        x = x + S_full[:, : len(p.synergies)] @ np.array(p.synergies)
    for name, dv in p.adjust.items():
        if name not in hand.coordinate_names:
            raise GraspFileError(
                f"{source}: posture.adjust: unknown coordinate {name!r}; expected one of "
                f"{', '.join(hand.coordinate_names)}"
            )
        x[hand.coordinate_names.index(name)] += dv
    return x


def build_contacts(gf: GraspFile, hand: Hand, source: str) -> tuple[ContactSpec, ...]:
    """The contact specifications of the ``[[contacts]]`` list."""
    default_type = ContactType.parse(gf.forces.contact_type)
    specs = []
    for i, c in enumerate(gf.contacts or ()):
        if isinstance(c.link, str):
            if c.link not in hand.link_names:
                shown = ", ".join(map(repr, hand.link_names[:30]))
                raise GraspFileError(
                    f"{source}: contacts[{i}].link: unknown link {c.link!r} of hand {hand.name!r}; "
                    f"expected one of {shown}{', ...' if len(hand.link_names) > 30 else ''}"
                )
            specs.append(_contact_spec(c, "", default_type))
            continue
        if not hand.fingers:
            raise GraspFileError(
                f"{source}: contacts[{i}].link: hand {hand.name!r} is a kinematic tree, so a "
                f"link number means nothing; name the link, e.g. link = {hand.link_names[-1]!r}"
            )
        if c.finger not in hand.finger_names:
            raise GraspFileError(
                f"{source}: contacts[{i}].finger: unknown finger {c.finger!r}; expected one of "
                f"{', '.join(hand.finger_names)}"
            )
        m = hand.finger(c.finger).n_joints
        if c.link > m:
            raise GraspFileError(
                f"{source}: contacts[{i}].link: expected a link 1..{m} of finger {c.finger!r}, "
                f"got {c.link}"
            )
        specs.append(_contact_spec(c, c.finger, default_type))
    return tuple(specs)


def _contact_spec(c, finger: str, default_type: ContactType) -> ContactSpec:
    t = ContactType.parse(c.type) if c.type else default_type
    return ContactSpec(
        finger,
        c.link,
        t,
        None if c.point is None else np.array(c.point),
        None if c.frame is None else np.array(c.frame),
        None if c.normal is None else np.array(c.normal),
        c.fraction,
    )


@contextmanager
def _warnings_naming(source: str):
    """Re-emit the sanity warnings raised inside with the file's name in front (also when an
    error follows them)."""
    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SynergraspWarning)
            yield
    finally:
        for w in caught:
            if issubclass(w.category, SynergraspWarning):
                warnings.warn(f"{source}: {w.message}", w.category, stacklevel=5)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


@dataclass(frozen=True)
class GraspSetup:
    """A grasp file built: the :class:`~synergrasp.model.grasp.Grasp`, the object
    (a :class:`~synergrasp.objects.GraspObject`, ``None`` without ``object.shape``) and what
    ``[contact_search]`` found (``None`` without it)."""

    grasp: Grasp
    object: object = None
    search: SearchOutcome | None = None


def build_grasp_setup(
    gf: GraspFile, base_dir: Path | None = None, source: str = "grasp file"
) -> GraspSetup:
    """The :class:`GraspSetup` a validated :class:`GraspFile` describes.

    Each table is built by its own function (:func:`build_hand`, :func:`build_synergies`,
    :func:`build_posture`, :func:`build_contacts`; the object and ``[contact_search]`` by
    :mod:`.grasp_objects`); errors name the file and the field.
    """
    base_dir = base_dir or Path(".")
    try:
        try:
            hand = build_hand(gf.hand, base_dir)
        except GraspFileError as exc:  # names the field; add the file
            raise GraspFileError(f"{source}: {exc}") from None
        synergies, q_mean = build_synergies(gf, hand, base_dir, source)
        S_full = synergies.S if isinstance(synergies, SynergyBasis) else synergies
        x = build_posture(gf, hand, S_full, q_mean, source)
        obj = build_object(gf, base_dir, source)
        search = None
        if gf.contact_search is not None:
            search = search_contacts(gf, hand, obj, x, S_full, source)
            x, specs = search.posture, search.contacts
        else:
            specs = build_contacts(gf, hand, source)
        st, fo = gf.stiffness, gf.forces
        # torque limits: the file's [forces] tau_max, else the model file's effort limits
        if fo.tau_max is not None:
            tau_max = check_tau_max(fo.tau_max, hand.n, "forces.tau_max")
        else:
            tau_max = hand.effort_limits
        C_q = None if st.C_q is None else np.array(st.C_q)
        if C_q is None and "k_ss" not in st.model_fields_set and hand.joint_stiffness is not None:
            C_q = np.linalg.inv(hand.joint_stiffness)  # the model file's actuator stiffness
        with _warnings_naming(source):
            grasp = Grasp(
                hand=hand,
                posture=x,
                p_PE=obj.centre if obj is not None else np.array(gf.object.centre),
                contacts=specs,
                synergies=synergies,
                k_stru=st.k_stru,
                k_ss=st.k_ss,
                C_s=None if st.C_s is None else np.array(st.C_s),
                C_q=C_q,
                mu=fo.mu,
                mu_t=fo.mu_t,
                f_min=fo.f_min,
                f_max=fo.f_max,
                w_E=np.array(fo.w_E) + object_w_E(gf, obj),
                name=gf.name,
                tau_max=tau_max,
                k_z=st.k_z,
            )
        grasp.resolved_contacts  # noqa: B018  (place contacts now, so errors surface here)
        return GraspSetup(grasp, obj, search)
    except GraspFileError:
        raise
    except SynergraspError as exc:
        raise GraspFileError(f"{source}: {exc}") from None


def build_grasp(gf: GraspFile, base_dir: Path | None = None, source: str = "grasp file") -> Grasp:
    """The :class:`~synergrasp.model.grasp.Grasp` a validated :class:`GraspFile` describes
    (:func:`build_grasp_setup`'s grasp)."""
    return build_grasp_setup(gf, base_dir, source).grasp


def load_grasp_file(path) -> GraspFile:
    """Read and validate a grasp file without building the model."""
    path = Path(path)
    try:
        text = path.read_text("utf-8")
    except FileNotFoundError:
        raise GraspFileError(f"{path}: file not found") from None
    except UnicodeDecodeError as exc:
        raise GraspFileError(
            f"{path.name}: cannot read the file: expected UTF-8 text, got byte "
            f"0x{exc.object[exc.start]:02x} at position {exc.start}; save the file as UTF-8"
        ) from None
    except OSError as exc:
        raise GraspFileError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GraspFileError(f"{path.name}: malformed TOML: {exc}") from None
    return parse_grasp_file(data, path.name)


def load_grasp(path) -> Grasp:
    """Read, validate and build the :class:`~synergrasp.model.grasp.Grasp` of a grasp file."""
    path = Path(path)
    return build_grasp(load_grasp_file(path), path.parent, path.name)


def load_grasp_setup(path) -> GraspSetup:
    """Read, validate and build a grasp file's :class:`GraspSetup` (grasp, object, search)."""
    path = Path(path)
    return build_grasp_setup(load_grasp_file(path), path.parent, path.name)


def builtin_grasp_path(name: str) -> Path:
    """Path of a grasp file shipped with the package (``synergrasp/data/grasps/<name>.toml``)."""
    from .._data import data_path

    p = data_path("grasps", f"{name}.toml")
    if not p.is_file():
        raise GraspFileError(f"grasp: no built-in grasp named {name!r}")
    return Path(str(p))
