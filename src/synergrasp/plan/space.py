"""What the planner searches: the pre-shape's synergy activations and the object's pose in P.

A candidate is a vector ``u`` (d,) in the box ``[-1, 1]^d`` (the optimiser's coordinates, the
same scale on every axis, as CMA-ES wants), decoded by :meth:`SearchSpace.decode` into

- ``sigma`` (k,) (rad): the pre-shape ``x0 = x_base + S[:, :k] sigma`` (``x_base`` the grasp
  file's posture, Santello's mean posture by default), ``sigma_i = sigma_range u_i``;
- ``dp`` (3,) (m): the object centre's offset in P from its nominal position,
  ``dp_i = position_range u_{k+i}``;
- ``omega`` (3,) (rad): a rotation vector in P turning the object about its centre,
  ``R_PO = exp([omega]x) R_PO,nominal``. ``rotation = "free"`` searches all three components
  (``|omega_i| <= rotation_range``), ``"roll"`` only the turn about ``roll_axis`` (the approach
  direction, fixed relative to the object: ``omega = rotation_range u_{k+3} a``), ``"fixed"``
  none. A sphere's orientation changes nothing, so a sphere is always searched ``"fixed"``.

Moving the object in P is moving the hand relative to the object (only the relative pose
matters), so these are the hand's 6 DoF relative to the object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_positive, check_vector
from ..errors import InputError
from ..model.geometry import GeomKind

ROTATIONS = ("free", "roll", "fixed")


def rotation_matrix(omega) -> np.ndarray:
    """``exp([omega]x)`` (3, 3) of a rotation vector ``omega`` (3,) (rad), Rodrigues' formula."""
    w = np.asarray(omega, float)
    th = float(np.linalg.norm(w))
    if th < 1e-15:
        return np.eye(3)
    k = w / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * (K @ K)


@dataclass(frozen=True)
class Decoded:
    """A candidate in physical units: ``sigma`` (k,) rad, ``dp`` (3,) m, ``omega`` (3,) rad."""

    sigma: np.ndarray
    dp: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True)
class SearchSpace:
    """The box the planner searches (see the module docstring).

    Attributes
    ----------
    k : int
        Synergies in the pre-shape (and in the force model).
    sigma_range : float
        Largest |activation| (rad) of each synergy in the pre-shape; default 1 rad.
    position_range : float
        Largest offset (m) of the object centre per axis of P; default 20 mm.
    rotation : {"free", "roll", "fixed"}
    roll_axis : (3,)
        The approach axis in P for ``"roll"`` (unit; default P's z, the paradigmatic palm normal).
    rotation_range : float
        Largest |rotation-vector component| (rad); default pi/2.
    """

    k: int
    sigma_range: float = 1.0
    position_range: float = 0.02
    rotation: str = "free"
    roll_axis: tuple = (0.0, 0.0, 1.0)
    rotation_range: float = np.pi / 2

    def __post_init__(self):
        k = self.k
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
            raise InputError(f"synergies: expected a whole number k >= 0, got {k!r}")
        object.__setattr__(self, "k", int(k))
        object.__setattr__(self, "sigma_range", check_positive(self.sigma_range, "sigma_range"))
        pr = check_positive(self.position_range, "position_range")
        object.__setattr__(self, "position_range", pr)
        object.__setattr__(
            self, "rotation_range", check_positive(self.rotation_range, "rotation_range")
        )
        if self.rotation not in ROTATIONS:
            raise InputError(
                f"rotation: expected one of {', '.join(ROTATIONS)}, got {self.rotation!r}"
            )
        a = check_vector(self.roll_axis, "roll_axis", 3)
        if np.linalg.norm(a) == 0:
            raise InputError("roll_axis: expected a nonzero direction, got all zeros")
        object.__setattr__(self, "roll_axis", tuple(float(v) for v in a / np.linalg.norm(a)))

    def for_object(self, obj) -> SearchSpace:
        """This space, with the rotation dropped for a sphere (its orientation changes nothing)."""
        if obj.geom.kind is GeomKind.SPHERE and self.rotation != "fixed":
            from dataclasses import replace

            return replace(self, rotation="fixed")
        return self

    @property
    def n_rotation(self) -> int:
        return {"free": 3, "roll": 1, "fixed": 0}[self.rotation]

    @property
    def dim(self) -> int:
        """d = k + 3 + (3, 1 or 0)."""
        return self.k + 3 + self.n_rotation

    @property
    def names(self) -> tuple[str, ...]:
        """A name per coordinate of ``u``."""
        rot = {"free": ("omega_x", "omega_y", "omega_z"), "roll": ("roll",), "fixed": ()}
        sig = tuple(f"sigma_{i + 1}" for i in range(self.k))
        return (*sig, "dp_x", "dp_y", "dp_z", *rot[self.rotation])

    def decode(self, u) -> Decoded:
        """``u`` (d,) in [-1, 1]^d -> :class:`Decoded` (values outside are clipped)."""
        u = check_vector(u, "candidate", self.dim)
        sigma, dp, omega = self.decode_many(u[None, :])
        return Decoded(sigma[0], dp[0], omega[0])

    def decode_many(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows ``U`` (m, d) of candidates -> ``sigma`` (m, k), ``dp`` (m, 3) in m and
        ``omega`` (m, 3) in rad, row i :meth:`decode` of ``U[i]`` (the same products, element
        by element: the same bits)."""
        U = np.clip(np.asarray(U, float), -1.0, 1.0)
        k = self.k
        sigma = self.sigma_range * U[:, :k]
        dp = self.position_range * U[:, k : k + 3]
        r = U[:, k + 3 :]
        if self.rotation == "free":
            omega = self.rotation_range * r
        elif self.rotation == "roll":
            omega = (self.rotation_range * r[:, :1]) * np.asarray(self.roll_axis)
        else:
            omega = np.zeros((len(U), 3))
        return sigma, dp, omega
