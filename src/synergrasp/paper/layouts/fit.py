"""Geometric fits of the layouts: posture (Santello mean plus synergy activations) and object
centre fitted by least squares so that the contact limbs touch a modelled object shape
(see :func:`fit_layout`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from ...errors import InputError
from ...hands.paradigmatic import paradigmatic_hand
from ...model.contacts import nearest_point_on_segment
from ...model.kinematics import limb_segment
from ...model.synergies import santello_synergies


@dataclass(frozen=True)
class ObjectShape:
    """The object shape used to fit a layout (not part of the force model).

    ``kind = "sphere"``: radius ``a`` (m). ``kind = "spheroid"``: oblate spheroid with semi-axes
    ``a, a, b`` (m), its short axis along the palm normal z_P.
    """

    kind: str
    a: float
    b: float | None = None

    def __post_init__(self):
        if self.kind not in ("sphere", "spheroid"):
            raise InputError(f"shape kind: expected 'sphere' or 'spheroid', got {self.kind!r}")
        if self.kind == "spheroid" and (self.b is None or not 0 < self.b <= self.a):
            raise InputError(f"spheroid: expected 0 < b <= a, got a = {self.a}, b = {self.b}")

    def residual(self, d: np.ndarray) -> float:
        """Surface residual g(d) (m) of a point at ``d`` (3,) (m, in P) from the centre:
        zero on the surface, negative inside."""
        if self.kind == "sphere":
            return float(np.linalg.norm(d)) - self.a
        a, b = self.a, cast(float, self.b)  # a spheroid has b
        return a * (math.sqrt((d[0] ** 2 + d[1] ** 2) / a**2 + d[2] ** 2 / b**2) - 1.0)

    def describe(self) -> str:
        if self.kind == "sphere":
            return f"sphere of radius {self.a * 1e3:g} mm"
        b = cast(float, self.b)  # a spheroid has b
        return (
            f"oblate spheroid, semi-axes {self.a * 1e3:g}, {self.a * 1e3:g}, {b * 1e3:g} mm, "
            "short axis along z_P"
        )


@dataclass(frozen=True)
class LayoutSpec:
    """What to fit: contact limbs, object shape, free posture parameters and weights.

    ``contacts``: ((finger, link), ...); ``n_synergies``: k synergies with free activations;
    ``adjust``: coordinate names with free additions; ``p_PE0`` (3,) m: start for the centre;
    ``lam`` (m/rad): regularisation weight; ``t_pad``: least position of the contact along its
    limb.
    """

    name: str
    description: str
    contacts: tuple[tuple[str, int], ...]
    shape: ObjectShape
    n_synergies: int
    p_PE0: tuple[float, float, float]
    adjust: tuple[str, ...] = ()
    lam: float = 1e-3
    t_pad: float = 0.3
    object_name: str = ""
    hand_variant: str = "syngrasp20"


CHERRY = LayoutSpec(
    name="cherry",
    description=(
        "Precision grasp of a cherry (sphere of radius 11 mm) by the thumb, index and middle "
        "distal limbs; reconstruction of the paper's Section 5.3 layout."
    ),
    contacts=(("thumb", 4), ("index", 4), ("middle", 4)),
    shape=ObjectShape("sphere", 0.011),
    n_synergies=3,
    p_PE0=(-0.025, 0.075, -0.060),
    t_pad=0.5,
    object_name="cherry",
)

ASHTRAY = LayoutSpec(
    name="ashtray",
    description=(
        "Power grasp of an ashtray (oblate spheroid, 45 mm radius, 15 mm half-thickness) by six "
        "limbs: thumb distal, index distal, middle middle and distal, ring distal, little "
        "distal; reconstruction of the paper's Section 5.4 layout."
    ),
    contacts=(
        ("thumb", 4),
        ("index", 4),
        ("middle", 3),
        ("middle", 4),
        ("ring", 4),
        ("little", 4),
    ),
    shape=ObjectShape("spheroid", 0.045, 0.015),
    n_synergies=4,
    p_PE0=(-0.005, 0.080, -0.045),
    t_pad=0.3,
    object_name="ashtray",
)

SPECS = {"cherry": CHERRY, "ashtray": ASHTRAY}


@dataclass(frozen=True, eq=False)
class LayoutFit:
    """The result of :func:`fit_layout`.

    ``sigma0`` (k,) rad, ``delta`` {name: rad}, ``posture`` (15,) rad, ``p_PE`` (3,) m;
    ``touch`` (n_contacts,) m: surface residual of each contact point; ``t`` (n_contacts,):
    position of each contact along its limb; ``penetration`` m: deepest penetration of another
    limb (>= 0); ``cost``: the least-squares objective (half the sum of squares); ``nfev``.
    """

    spec: LayoutSpec
    sigma0: np.ndarray
    delta: dict[str, float]
    posture: np.ndarray
    p_PE: np.ndarray
    touch: np.ndarray
    t: np.ndarray
    penetration: float
    cost: float
    nfev: int
    success: bool
    extra: dict = field(default_factory=dict)

    def fit_note(self) -> str:
        """A plain-text record of the procedure and the residuals (for ``posture.fit_note``)."""
        s = self.spec
        touch = ", ".join(
            f"{f}{l} {v * 1e3:+.3f} mm" for (f, l), v in zip(s.contacts, self.touch, strict=True)
        )
        adj = f" plus adjustments of {', '.join(s.adjust)}" if s.adjust else ""
        return (
            f"Fitted by synergrasp.paper.layouts.fit_{s.name}(): Santello mean posture plus the first "
            f"{s.n_synergies} synergies{adj}, and the object centre, by scipy.optimize."
            f"least_squares minimising (a) the surface residual of each contact limb's point "
            f"nearest to the centre on a {s.shape.describe()}, (b) 0.01 m * max(0, {s.t_pad} - t) "
            f"for the contact's position t along its limb, (c) 10 * penetration of every other "
            f"limb, sampled at 6 points per limb, "
            + ("(d) 10 * max(0, z_E + b) (object below the palm plane), " if s.shape.b else "")
            + f"and (e) {s.lam:g} m/rad * the activations as regularisation. Residuals reached: "
            f"touch {touch}; deepest penetration of another limb {self.penetration * 1e3:.3f} mm; "
            f"objective {self.cost:.3e}. A reconstruction: the paper's posture, centre and link "
            "lengths are not published."
        )


def _limb_segments(hand, x) -> dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]:
    frames = hand.finger_frames(x)
    out = {}
    for f in hand.fingers:
        for link in range(1, f.n_joints + 1):
            a, b = limb_segment(f, frames[f.name], link)
            if np.linalg.norm(b - a) > 0.0:  # zero-length abduction links carry no surface
                out[(f.name, link)] = (a, b)
    return out


_SAMPLES = np.linspace(0.0, 1.0, 6)


def fit_layout(spec: LayoutSpec) -> LayoutFit:
    """Fit posture and object centre so that the contact limbs touch the object (module doc)."""
    from scipy.optimize import least_squares

    hand = paradigmatic_hand(spec.hand_variant)
    basis = santello_synergies()
    k, n_adj = spec.n_synergies, len(spec.adjust)
    adj_idx = [hand.coordinate_names.index(nm) for nm in spec.adjust]
    contacts = tuple(spec.contacts)
    shape = spec.shape

    def unpack(v):
        sigma0, delta, p_PE = v[:k], v[k : k + n_adj], v[k + n_adj :]
        x = basis.q_mean + basis.S[:, :k] @ sigma0
        x[adj_idx] += delta
        return x, p_PE, sigma0, delta

    def evaluate(v):
        x, p_PE, sigma0, delta = unpack(v)
        segs = _limb_segments(hand, x)
        touch, pad, t_all, pen = [], [], [], []
        for key in contacts:
            p, t = nearest_point_on_segment(*segs[key], p_PE)
            touch.append(shape.residual(p - p_PE))
            pad.append(0.01 * max(0.0, spec.t_pad - t))
            t_all.append(t)
        for key, (a, b) in segs.items():
            if key in contacts:
                continue
            for t in _SAMPLES:
                pen.append(min(0.0, shape.residual(a + t * (b - a) - p_PE)))
        palm = [10.0 * max(0.0, p_PE[2] + shape.b)] if shape.b else []
        r = np.concatenate(
            [touch, pad, 10.0 * np.asarray(pen), palm, spec.lam * sigma0, spec.lam * delta]
        )
        return r, np.array(touch), np.array(t_all), max(0.0, -min(pen, default=0.0))

    v0 = np.concatenate([np.zeros(k + n_adj), np.asarray(spec.p_PE0, dtype=float)])
    x_scale = np.concatenate([np.ones(k + n_adj), np.full(3, 0.01)])
    sol = least_squares(
        lambda v: evaluate(v)[0], v0, x_scale=x_scale, xtol=1e-12, ftol=1e-12, gtol=1e-12
    )
    x, p_PE, sigma0, delta = unpack(sol.x)
    _, touch, t, pen = evaluate(sol.x)
    return LayoutFit(
        spec=spec,
        sigma0=sigma0.copy(),
        delta={nm: float(d) for nm, d in zip(spec.adjust, delta, strict=True)},
        posture=x,
        p_PE=p_PE.copy(),
        touch=touch,
        t=t,
        penetration=float(pen),
        cost=float(sol.cost),
        nfev=int(sol.nfev),
        success=bool(sol.success),
    )


def fit_cherry() -> LayoutFit:
    """The cherry layout's fit (:data:`CHERRY`)."""
    return fit_layout(CHERRY)


def fit_ashtray() -> LayoutFit:
    """The ashtray layout's fit (:data:`ASHTRAY`)."""
    return fit_layout(ASHTRAY)
