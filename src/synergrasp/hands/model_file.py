"""Hands from robot model files: MJCF (``.xml``) and URDF (``.urdf``), compiled by MuJoCo.

Both formats are compiled by the ``mujoco`` package (the MJCF reference implementation, which
also reads URDF); the hand is then built from the *compiled* model, so every origin convention
(URDF ``xyz``/``rpy``; MJCF ``pos`` with ``quat``/``axisangle``/``euler``/``xyaxes``/``zaxis``,
``<compiler angle>``, default classes, ``<include>``) is resolved exactly as MuJoCo resolves
it: link l's ``X_pre`` is ``(body_pos[l], body_quat[l])``, its joints sit at ``jnt_pos`` about
``jnt_axis`` with ``ref = qpos0`` (see :mod:`synergrasp.model.tree`). URDF files are also read
by ``yourdfpy`` first, only to reject what MuJoCo would silently convert (a ``floating`` or
``planar`` joint). ``mujoco`` is imported here, lazily; the hand it gives is plain numpy.

What is taken from the file (:func:`load_hand`):

- the links below ``root`` (default: the model's root, the world's child whose subtree moves;
  its frame is the palm frame P; joints above it are held at their reference ``qpos0``), and
  of its chains (child links) only ``fingers`` if given;
- hinge and slide joints (revolute, prismatic); a body without joints is a fixed joint; free
  and ball joints are errors;
- couplings ``q = C x + q_0``: URDF ``<mimic>`` (MuJoCo turns it into a joint equality) and MJCF
  joint equalities, ``q_1 - qpos0_1 = c_0 + c_1 (q_2 - qpos0_2)`` from ``polycoef``
  (nonlinear coefficients are an error; an equality with no second joint holds ``q_1``
  constant); and a **fixed tendon over exactly two joints whose length range is at most**
  :data:`TENDON_COUPLING_RATIO` **of the span its joints' limits allow**, read as the equality
  ``a_1 q_1 + a_2 q_2 = mid-range`` (Shadow's ``J0 = 1.142 J1``); the dependent joint is the
  one no actuator drives (the first listed if both or neither). Other tendons are limits, not
  couplings, and are ignored (a note says so);
- joint limits (``range`` / URDF ``<limit>``), effort limits (``actuatorfrcrange``, URDF
  ``effort``; else a joint actuator's ``forcerange`` times ``|gear|``);
- joint stiffness from position-like actuators (affine bias ``-kp · length``): each adds
  ``kp · a a^T`` to ``K_q`` with ``a`` its transmission over the joints (``gear`` for a joint,
  ``gear · coef`` for a fixed tendon), and the hand's stiffness is ``K = C^T K_q C`` when that
  is positive definite;
- every collision geom (``contype`` or ``conaffinity`` non-zero) of a kept link as a
  :class:`~synergrasp.model.geometry.Geom`, meshes with MuJoCo's compiled vertices.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from ..errors import InputError
from ..model.hand import Hand
from ..model.tree import KinematicTree
from ._mj import build_parts

#: A two-joint fixed tendon is a coupling when its length range is at most this fraction of the
#: span of ``a_1 q_1 + a_2 q_2`` over the joints' limits (Shadow: 0.002 / 0.0237 = 0.084).
TENDON_COUPLING_RATIO = 0.1

PKG_PREFIX = "pkg://"


def resolve_model_path(file: str, base_dir: Path | None = None) -> Path:
    """A model file's path: ``pkg://<distribution>/<path>`` is ``<path>`` among the installed
    files of the Python distribution (wheel) ``<distribution>`` (``importlib.metadata``);
    anything else is a path, relative to ``base_dir`` (the grasp file's folder)."""
    if file.startswith(PKG_PREFIX):
        dist, _, rel = file[len(PKG_PREFIX) :].partition("/")
        try:
            d = importlib.metadata.distribution(dist)
        except importlib.metadata.PackageNotFoundError:
            raise InputError(
                f"hand.file: expected an installed Python package {dist!r}, got {file!r}; "
                f"install it (pip install {dist})"
            ) from None
        path = Path(str(d.locate_file(rel)))
    else:
        path = Path(file)
        if base_dir is not None and not path.is_absolute():
            path = Path(base_dir) / path
    if not path.is_file():
        raise InputError(f"hand.file: expected a model file, got {file!r} (no such file)")
    return path


def _check_urdf_joints(path: Path) -> None:
    try:
        import yourdfpy
    except ImportError:
        raise InputError(
            "hand.file: reading URDF needs yourdfpy; pip install 'synergrasp[hands]'"
        ) from None
    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises parser-specific types
        raise InputError(f"{path.name}: cannot read the URDF ({exc})") from None
    for j in urdf.robot.joints:
        if j.type in ("floating", "planar"):
            raise InputError(
                f"{path.name}: joint {j.name!r}: type {j.type!r} is not supported; expected "
                "revolute, continuous, prismatic or fixed (a hand's joints move one coordinate each)"
            )


def _package_file(uri: str, path: Path) -> str:
    """``package://NAME/rest`` (ROS) as a path: ``rest`` inside the nearest folder above the URDF
    named ``NAME`` or holding ``NAME``; an :class:`InputError` if there is none."""
    name, _, rest = uri[len("package://") :].partition("/")
    for folder in path.resolve().parents:
        for root in (folder, folder / name):
            if root.name == name and (root / rest).is_file():
                return str(root / rest)
    raise InputError(
        f"{path.name}: mesh {uri!r} not found: no folder {name!r} above the URDF holds {rest!r}; "
        "keep the package's folder layout or give the mesh as a relative path"
    )


def compile_model(path: Path):
    """MuJoCo's compiled ``MjModel`` of an MJCF or URDF file (fixed links kept, inertias made
    valid: they play no part in kinematics); an :class:`InputError` carries MuJoCo's message."""
    try:
        import mujoco
    except ImportError:
        raise InputError(
            "hand.file: reading model files needs mujoco; pip install 'synergrasp[hands]'"
        ) from None
    if path.suffix.lower() == ".urdf":
        _check_urdf_joints(path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))  # pyright: ignore[reportAttributeAccessIssue]  # mujoco stubs
        if path.suffix.lower() == ".urdf":
            for mesh in spec.meshes:
                if mesh.file.startswith("package://"):
                    mesh.file = _package_file(mesh.file, path)
                elif mesh.file.startswith("file://"):
                    mesh.file = mesh.file[len("file://") :]
        spec.compiler.fusestatic = False
        spec.compiler.balanceinertia = True
        spec.compiler.boundmass = 1e-9
        spec.compiler.boundinertia = 1e-15
        return spec.compile()
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        msg = msg.removeprefix("Error: ")
        raise InputError(f"{path.name}: MuJoCo cannot compile the model: {msg}") from None


def load_hand(
    path, root: str | None = None, fingers=None, name: str | None = None, base_dir=None
) -> Hand:
    """A :class:`~synergrasp.model.hand.Hand` from an MJCF (``.xml``) or URDF (``.urdf``) file.

    Parameters
    ----------
    path : str or Path
        The model file, or ``pkg://<distribution>/<path>`` (:func:`resolve_model_path`).
    root : str, optional
        The palm link (its frame is P); default the model's root.
    fingers : sequence of str, optional
        Which chains (child links of ``root``) to keep; default all.
    name : str, optional
        The hand's label; default the model's name.
    base_dir : Path, optional
        Folder that a relative ``path`` is relative to.

    Returns
    -------
    Hand
        Coordinates: the independent joints in tree order (rad; m for prismatic joints).
    """
    file = resolve_model_path(str(path), base_dir)
    model = compile_model(file)
    parts = build_parts(model, file.name, root, fingers, TENDON_COUPLING_RATIO)
    return Hand(
        coupling=parts.C,
        coordinate_names=parts.coordinates,
        name=name or parts.name,
        tree=KinematicTree(parts.links),
        offset=parts.q0,
        info=parts.info,
    )
