"""The grasp-file schema: pydantic models that read (and validate) a grasp file's TOML.

Each table of a grasp file is one model here (:class:`HandSpec`, :class:`PostureSpec`, ...);
:class:`GraspFile` is the whole file. The documentation's grasp-file reference is generated
from these models, and files are written from them (``model_dump``) as well as read. Building
the :class:`~synergrasp.model.Grasp` a file describes is :mod:`.grasp_file`'s job.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from ..errors import GraspFileError
from ..model.stiffness import K_SS_NOMINAL, K_STRU_NOMINAL
from .object_schema import ContactSearchSpec, ObjectSpec
from .schema_base import Mat, Vec3, _finite, _Model


class FingerSpec(_Model):
    """A finger given as a DH table."""

    name: str = Field(description="Finger name, unique in the hand.")
    dh: list[Annotated[list[float], Field(min_length=4, max_length=4)]] = Field(
        min_length=1,
        description="One row [alpha (rad), a (m), theta offset (rad), d (m)] per joint.",
    )
    convention: Literal["standard", "modified"] = Field(
        "standard",
        description="'standard': A = Rz(theta+q) Tz(d) Tx(a) Rx(alpha); "
        "'modified': A = Rx(alpha) Tx(a) Rz(theta+q) Tz(d).",
    )
    base: Annotated[
        list[Annotated[list[float], Field(min_length=4, max_length=4)]],
        Field(min_length=4, max_length=4),
    ] = Field(
        default=[[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]],
        description="T_P0: the chain's base frame in the palm frame (4x4, m).",
    )
    joint_names: list[str] | None = Field(None, description="One name per DH row.")
    tip: Vec3 = Field([0.0, 0.0, 0.0], description="End of the last limb in the last frame (m).")

    _check = field_validator("dh", "base", "tip")(lambda v: _finite(v))


class HandSpec(_Model):
    """A built-in hand, fingers as DH tables, or a robot model file (MJCF or URDF)."""

    builtin: Literal["paradigmatic"] | None = Field(None, description="A built-in hand.")
    file: str | None = Field(
        None,
        description="An MJCF (.xml) or URDF (.urdf) file, relative to the grasp file, or "
        "'pkg://<distribution>/<path>' inside an installed Python package (needs the hands extra).",
    )
    root: str | None = Field(
        None, description="With 'file': the palm link (its frame is P); default the model's root."
    )
    variant: Literal["syngrasp20", "table3"] = Field(
        "syngrasp20", description="Paradigmatic hand variant (see synergrasp.hands.paradigmatic)."
    )
    thumb: Literal["syngrasp", "table3"] | None = Field(None, description="Thumb DH alphas.")
    fingers: list[FingerSpec] | list[str] | None = Field(
        None, description="Custom DH fingers; with 'file': the names of the chains to keep."
    )
    coupling: Mat | None = Field(None, description="C (n_joints x n): joints q = C x.")
    coordinate_names: list[str] | None = Field(None, description="Names of the coordinates x.")
    link_radius: float = Field(
        0.009,
        gt=0,
        description="Radius (m) of the capsule around each limb of a DH hand, for "
        "contacts from geometry (9 mm: about a human finger's half thickness).",
    )

    _check = field_validator("link_radius")(lambda v: _finite(v))

    @model_validator(mode="after")
    def _one_kind(self):
        if self.file is not None:
            if self.builtin is not None:
                raise ValueError("expected one of 'builtin' or 'file', got both")
            if self.fingers and not isinstance(self.fingers[0], str):
                raise ValueError("with 'file', 'fingers' lists chain names, e.g. ['rh_ffknuckle']")
            if self.coupling is not None or self.coordinate_names:
                raise ValueError("'coupling' and 'coordinate_names' go with custom 'fingers' only")
            return self
        if self.root is not None:
            raise ValueError("'root' goes with 'file' only")
        if self.fingers and isinstance(self.fingers[0], str):
            raise ValueError("'fingers' as chain names goes with 'file'; give DH tables otherwise")
        if (self.builtin is None) == (self.fingers is None):
            raise ValueError("expected exactly one of 'builtin', 'fingers' or 'file'")
        if self.builtin is not None and (self.coupling is not None or self.coordinate_names):
            raise ValueError("'coupling' and 'coordinate_names' go with custom 'fingers' only")
        if self.coupling is not None:
            _finite(self.coupling, "coupling")
        return self


class PostureSpec(_Model):
    """Hand coordinates (rad): explicit values, or a base posture plus synergy activations."""

    values: list[float] | None = Field(None, description="One angle (rad) per coordinate.")
    base: Literal["zero", "synergy_mean"] = Field(
        "zero", description="Start from zeros or from the synergies' mean posture."
    )
    synergies: list[float] = Field(
        default_factory=list, description="Activations sigma_0 added as S[:, :k] sigma_0."
    )
    adjust: dict[str, float] = Field(
        default_factory=dict, description="Per-coordinate additions (rad), by coordinate name."
    )
    fit_note: str = Field("", description="How the posture was obtained (free text).")

    _check = field_validator("values", "synergies")(lambda v: _finite(v) if v is not None else v)

    @field_validator("adjust")
    @classmethod
    def _adj(cls, v):
        _finite(list(v.values()))
        return v

    @model_validator(mode="after")
    def _values_alone(self):
        if self.values is not None and (self.synergies or self.adjust or self.base != "zero"):
            raise ValueError("'values' gives the whole posture: drop 'base', 'synergies', 'adjust'")
        return self


class SynergySpec(_Model):
    """The full synergy matrix: built in, or read from a CSV file."""

    builtin: Literal["santello", "identity"] | None = Field(
        "santello", description="Built-in full synergy matrix."
    )
    csv: str | None = Field(
        None, description="Path (relative to the grasp file) of an n x n_syn CSV."
    )
    file: str | None = Field(
        None,
        description="Path (relative to the grasp file) of a synergy file with its mean posture: "
        "labelled CSV (a row per synergy and a 'mean' row) or NPZ (S, q_mean).",
    )

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("csv", "file") if getattr(self, k) is not None]
        if "builtin" in self.model_fields_set:
            given.append("builtin")
        if len(given) > 1:
            raise ValueError(f"expected one of 'builtin', 'csv' or 'file', got {', '.join(given)}")
        return self


class StiffnessSpec(_Model):
    """Contact and joint compliance, paper (5)-(7): C_s = I / k_stru, C_q = I / k_ss by default."""

    k_stru: float = Field(K_STRU_NOMINAL, gt=0, description="Contact stiffness (N/m).")
    k_ss: float = Field(K_SS_NOMINAL, gt=0, description="Joint stiffness (N·m/rad).")
    C_s: Mat | None = Field(None, description="Full structural compliance (c x c, m/N).")
    C_q: Mat | None = Field(None, description="Full joint compliance (n x n, rad/(N·m)).")
    k_z: float = Field(
        math.inf, gt=0, description="Synergy stiffness (N·m per unit activation); inf: rigid."
    )

    _check = field_validator("k_stru", "k_ss", "C_s", "C_q")(
        lambda v: _finite(v) if v is not None else v
    )


class ContactEntry(_Model):
    """One contact: by the paper's nearest-point rule, or an explicit point with normal or frame."""

    finger: str | None = Field(None, description="The DH finger touching the object.")
    link: int | str = Field(
        description="Limb 1..m of the DH finger, or the name of any link of the hand (the palm "
        "included), as the model file names it."
    )
    placement: Literal["nearest", "explicit", "fraction"] | None = Field(
        None,
        description="'nearest' (default without a point), 'explicit' (with a point) or "
        "'fraction' (with a fraction).",
    )
    fraction: float | None = Field(
        None,
        ge=0.0,
        le=1.0,
        description="Position along the limb, 0 = its base joint, 1 = its end (SynGrasp's "
        "SGaddContact alpha); normal towards the object centre unless 'normal' is given.",
    )
    type: Literal["hard_finger", "soft_finger", "frictionless", "pcwf", "sf", "pc"] | None = Field(
        None, description="Contact model of this contact; forces.contact_type if not set."
    )
    point: Vec3 | None = Field(None, description="Contact point in P (m).")
    normal: Vec3 | None = Field(None, description="Normal in P, into the object.")
    frame: Annotated[list[Vec3], Field(min_length=3, max_length=3)] | None = Field(
        None, description="R_PC: rows of the 3x3 matrix whose columns are t1, t2, n."
    )

    _check = field_validator("point", "normal", "frame", "fraction")(
        lambda v: _finite(v) if v is not None else v
    )

    @field_validator("link", mode="before")
    @classmethod
    def _link(cls, v):
        if isinstance(v, bool) or not isinstance(v, int | str):
            kind = "a whole number" if isinstance(v, float) else "a link number or name"
            raise ValueError(f"expected {kind}, got {v!r}")
        if isinstance(v, int) and v < 1:
            raise ValueError(f"expected a number >= 1, got {v}")
        return v

    @model_validator(mode="after")
    def _finger_for_numbers(self):
        if isinstance(self.link, int) and self.finger is None:
            raise ValueError(
                "expected 'finger' with a link number, got none; add 'finger' or name the link"
            )
        if isinstance(self.link, str) and self.finger is not None:
            raise ValueError(
                f"expected no 'finger' with a named link, got finger = {self.finger!r}; drop "
                "'finger', or give the finger's link number"
            )
        return self

    @model_validator(mode="after")
    def _placement(self):
        placement = self.placement or (
            "explicit"
            if self.point is not None
            else "fraction"
            if self.fraction is not None
            else "nearest"
        )
        if placement == "fraction":
            if self.fraction is None or self.point is not None or self.frame is not None:
                raise ValueError(
                    "a 'fraction' contact needs 'fraction' (0..1) and takes no point or frame"
                )
            return self
        if self.fraction is not None:
            raise ValueError(f"'fraction' goes with placement 'fraction', not {placement!r}")
        if placement == "nearest" and (self.point or self.normal or self.frame):
            raise ValueError("a 'nearest' contact takes no point, normal or frame")
        if placement == "explicit":
            if self.point is None:
                raise ValueError("an explicit contact needs 'point'")
            if (self.normal is None) == (self.frame is None):
                raise ValueError("an explicit contact needs exactly one of 'normal' or 'frame'")
        return self


class ForcesSpec(_Model):
    """Contact model, friction, force limits and the external wrench (paper (32)-(34))."""

    contact_type: Literal["hard_finger", "soft_finger", "frictionless", "pcwf", "sf", "pc"] = Field(
        "hard_finger", description="Default contact model."
    )
    mu: float = Field(1.0, gt=0, description="Friction coefficient.")
    mu_t: float = Field(1.0, gt=0, description="Torsional friction coefficient (soft fingers).")
    f_min: float = Field(0.1, ge=0, description="Least normal force (N).")
    f_max: float = Field(math.inf, gt=0, description="Largest contact force (N); inf for none.")
    w_E: Annotated[list[float], Field(min_length=6, max_length=6)] = Field(
        [0.0] * 6, description="External wrench: force (N) then moment about E (N·m), in P."
    )
    tau_max: float | list[float] | None = Field(
        None,
        description="Torque limit per hand coordinate (N·m): one number for all, or a list of "
        "n (inf: unlimited); if omitted, a model-file hand's effort limits, else none.",
    )

    _check = field_validator("mu", "mu_t", "f_min", "w_E")(lambda v: _finite(v))

    @model_validator(mode="after")
    def _bounds(self):
        if self.f_min > self.f_max:
            raise ValueError(
                f"expected f_min <= f_max, got f_min = {self.f_min} > f_max = {self.f_max}"
            )
        return self


class GraspFile(_Model):
    """The whole grasp file."""

    name: str = Field("grasp", description="A label for reports.")
    description: str = Field("", description="Free text.")
    hand: HandSpec = Field(description="The hand.")
    posture: PostureSpec = Field(PostureSpec(), description="The hand's posture at the grasp.")  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults
    object: ObjectSpec = Field(description="The object.")
    synergies: SynergySpec = Field(SynergySpec(), description="The full synergy matrix.")  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults
    stiffness: StiffnessSpec = Field(StiffnessSpec(), description="Compliance.")  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults
    forces: ForcesSpec = Field(ForcesSpec(), description="Contact model and force limits.")  # pyright: ignore[reportCallIssue]  # pydantic: positional Field defaults
    contacts: list[ContactEntry] | None = Field(
        None, min_length=1, description="The contacts, one table each (or [contact_search])."
    )
    contact_search: ContactSearchSpec | None = Field(
        None, description="Contacts from geometry, instead of the [[contacts]] list."
    )

    @model_validator(mode="after")
    def _contacts_or_search(self):
        if self.contact_search is None and not self.contacts:
            raise ValueError(
                "expected a [[contacts]] list or a [contact_search] table, got neither"
            )
        if self.contact_search is not None and self.contacts:
            raise ValueError("expected [[contacts]] or [contact_search], not both")
        if self.contact_search is not None and self.object.shape is None:
            raise ValueError("[contact_search] needs the object's shape: add object.shape")
        return self


def _shown(value) -> str:
    """A short rendering of an offending input value for a message."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


#: Messages for pydantic's error types: "expected ..., got ..." with the offending input.
_TYPE_MESSAGES = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected a whole number",
    "int_parsing": "expected a whole number",
    "int_from_float": "expected a whole number",
    "string_type": "expected a text string in quotes",
    "list_type": "expected an array [...]",
    "dict_type": "expected a table",
    "model_type": "expected a table",
    "model_attributes_type": "expected a table",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "finite_number": "expected a finite number",
}


def _error_message(e: Mapping[str, Any], reference: str = "grasp-file") -> str:
    t, ctx, got = e["type"], e.get("ctx", {}), e.get("input")
    if t == "missing":
        return f"required field is missing; add it (see the {reference} reference)"
    if t == "extra_forbidden":
        return f"unknown field; check its spelling against the {reference} reference"
    if t in _TYPE_MESSAGES:
        return f"{_TYPE_MESSAGES[t]}, got {_shown(got)}"
    if t == "literal_error":
        return f"expected one of {ctx.get('expected', '?')}, got {_shown(got)}"
    if t in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(t, "<=")
        bound = next(iter(ctx.values()), "?")
        return f"expected a number {op} {bound}, got {_shown(got)}"
    if t in ("too_short", "too_long"):
        n = ctx.get("min_length") if t == "too_short" else ctx.get("max_length")
        bound = "at least" if t == "too_short" else "at most"
        items = "item" if n == 1 else "items"
        return f"expected {bound} {n} {items}, got {ctx.get('actual_length')}"
    return e["msg"].removeprefix("Value error, ")


def _format_validation(err: ValidationError, reference: str = "grasp-file") -> str:
    """One line naming each invalid field (first three); ``reference`` names the format's docs."""
    parts = []
    for e in err.errors():
        loc = ""
        for item in e["loc"]:
            loc += f"[{item}]" if isinstance(item, int) else (f".{item}" if loc else str(item))
        parts.append(f"{loc or 'file'}: {_error_message(e, reference)}")
    return "; ".join(parts[:3]) + (f" (and {len(parts) - 3} more)" if len(parts) > 3 else "")


def parse_grasp_file(data: dict, source: str = "grasp file") -> GraspFile:
    """Validate a parsed TOML document; :class:`GraspFileError` names the field."""
    try:
        return GraspFile.model_validate(data)
    except ValidationError as err:
        raise GraspFileError(f"{source}: {_format_validation(err)}") from None
