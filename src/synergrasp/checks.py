"""Validators for arrays at the public boundary.

Each ``check_*`` function returns the validated array as ``float64`` (so it can be used inline)
or raises :class:`~synergrasp.errors.InputError` with a message of the form
``"<name>: expected ..., got ..."`` followed by how to fix it.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

from .errors import InputError

#: Tolerance on ``|R^T R - I|`` and ``|det R - 1|`` accepted for a rotation matrix.
ROTATION_TOL = 1e-6


def _shape_str(shape: Sequence[int | None]) -> str:
    return "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"


def _numbers(x, name: str) -> np.ndarray:
    """``x`` as a float64 array, or an InputError naming ``name``."""
    try:
        return np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name}: expected an array of numbers, got {type(x).__name__} ({exc})"
        ) from None


def check_array(x, name: str, shape: Sequence[int | None] | None = None) -> np.ndarray:
    """Return ``x`` as a finite float64 array of the given shape (``None`` = any length).

    Raises
    ------
    InputError
        If ``x`` cannot be converted to numbers, has the wrong shape or holds NaN or infinity.
    """
    a = _numbers(x, name)
    if shape is not None:
        ok = a.ndim == len(shape) and all(
            s is None or s == d for s, d in zip(shape, a.shape, strict=False)
        )
        if not ok:
            raise InputError(
                f"{name}: expected shape {_shape_str(shape)}, got {tuple(a.shape)}; "
                "pass an array of that shape"
            )
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        where = "" if a.ndim == 0 else f" at index {tuple(int(i) for i in bad)}"
        raise InputError(
            f"{name}: expected finite numbers, got {a[tuple(bad)]}{where}; remove NaN/inf"
        )
    return a


def parse_choice(cls, value, name: str):
    """The member of the string enum ``cls`` named ``value`` (case-insensitive), or an
    :class:`InputError` listing the names."""
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value).lower())
    except ValueError:
        raise InputError(
            f"{name}: expected one of {', '.join(m.value for m in cls)}, got {value!r}"
        ) from None


def check_rank_G(rank_G) -> int:
    """Return ``rank_G`` as an int after checking it is a whole number 0..6 (the rank of G)."""
    if (
        isinstance(rank_G, bool)
        or not isinstance(rank_G, numbers.Integral)
        or not (0 <= int(rank_G) <= 6)
    ):
        raise InputError(
            f"rank_G: expected the rank of the grasp matrix, a whole number 0..6, got {rank_G!r}; "
            "pass InternalForces.rank_G"
        )
    return int(rank_G)


def check_vector(x, name: str, size: int | None = None) -> np.ndarray:
    """Return ``x`` as a finite 1-D float64 array of length ``size`` (any length if ``None``)."""
    return check_array(x, name, (size,))


def check_positive(x, name: str) -> float:
    """Return ``x`` as a float after checking it is finite and strictly positive."""
    v = float(check_array(x, name, ()))
    if not v > 0.0:
        raise InputError(f"{name}: expected a number > 0, got {v}")
    return v


def check_nonnegative(x, name: str) -> float:
    """Return ``x`` as a float after checking it is finite and >= 0."""
    v = float(check_array(x, name, ()))
    if not v >= 0.0:
        raise InputError(f"{name}: expected a number >= 0, got {v}")
    return v


def check_rotation(R, name: str = "R", tol: float = ROTATION_TOL) -> np.ndarray:
    """Return ``R`` (3, 3) after checking it is a proper rotation: ``R^T R = I``, ``det R = +1``.

    Raises
    ------
    InputError
        If ``R`` is not 3x3, not finite, not orthonormal to ``tol`` or a reflection.
    """
    R = check_array(R, name, (3, 3))
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: err = inf, refused below
        err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > tol:
        raise InputError(
            f"{name}: expected an orthonormal 3x3 rotation (max|R^T R - I| <= {tol:g}), "
            f"got max|R^T R - I| = {err:.3g}; orthonormalise the frame or give the normal only"
        )
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > tol:
        raise InputError(f"{name}: expected det(R) = +1 (right-handed frame), got {det:.6g}")
    return R


def check_transform(T, name: str = "T", tol: float = ROTATION_TOL) -> np.ndarray:
    """Return ``T`` (4, 4) after checking it is a rigid homogeneous transform."""
    T = check_array(T, name, (4, 4))
    check_rotation(T[:3, :3], f"{name}[:3, :3]", tol)
    if np.max(np.abs(T[3] - [0.0, 0.0, 0.0, 1.0])) > tol:
        raise InputError(f"{name}: expected last row [0, 0, 0, 1], got {T[3].tolist()}")
    return T


def check_unit_vector(n, name: str = "n", tol: float = 1e-9) -> np.ndarray:
    """Return ``n`` (3,) normalised, after checking it is finite and not (near) zero."""
    n = check_vector(n, name, 3)
    big = float(np.max(np.abs(n)))
    if big > 1.0:  # scale first: the norm of huge entries would overflow to inf (and n / inf = 0)
        n = n / big
    norm = float(np.linalg.norm(n))
    if norm <= tol:
        raise InputError(f"{name}: expected a non-zero 3-vector, got {n.tolist()}")
    return n / norm


def check_choice(value, name: str, choices: Sequence[str]) -> str:
    """Return ``value`` after checking it is one of ``choices``."""
    if value not in choices:
        raise InputError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def check_tau_max(tau_max, n: int, name: str = "tau_max") -> np.ndarray | None:
    """Return torque limits as an (n,) float64 array of numbers > 0 (N·m; ``inf`` for an
    unlimited coordinate), a number broadcast to all ``n`` coordinates, or None for none."""
    if tau_max is None:
        return None
    a = _numbers(tau_max, name)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(
            f"{name}: expected a number or a list of {n} numbers (N·m, one per hand coordinate), "
            f"got shape {tuple(a.shape)}; give one limit per coordinate"
        )
    bad = np.nonzero(~(a > 0.0))[0]
    if bad.size:
        raise InputError(
            f"{name}: expected limits > 0 (N·m; inf for none), got {a[bad[0]]} at index "
            f"{int(bad[0])}; a zero limit would forbid any torque on that coordinate"
        )
    return a
