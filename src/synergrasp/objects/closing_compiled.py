"""The closing of :func:`~.closing_batched.close_many` compiled, for a DH hand's capsules.

Where :class:`~.field.LinkField` has its fast path (the capsules of a DH hand,
:class:`~.links.CapsuleLinks`, against a sphere, capsule, box or cylinder), the whole closing
of each candidate runs in C (``_closing.c``, C99, built at install by setup.py): the
stepping of :func:`~.closing.close_hand` (``method="steps"``) line for line, one candidate
after another. The lockstep of :mod:`.lockstep` exists because a Python loop over candidates
and steps costs microseconds per iteration; in C it costs nothing, so each closing is taken
sequentially, as the stepping takes it:

- the closing sign from the driven capsules' midpoints at ``x +- step d``
  (:func:`~.closing.pick_sign`); the opening of a penetrating pre-shape (``x <- x - step d``
  until every driven link is clear of the band; out of bounds: the stepping's
  :class:`~synergrasp.errors.InputError`);
- segments of steps ``x <- x + h v``, ``h = min(step, room)``, whose first step with an
  active link in the band is an event, bisected back into the band (50 halvings) where it
  passed through; the links in the band touch and stop the moving coordinates that drive
  them; a coordinate at its limit stops there;
- the link poses the DH product ``T_Pi = T_P0 A_1 ... A_i``
  (:func:`~synergrasp.model.kinematics.forward_kinematics`), the distances the closed forms
  of :func:`~.distance.segment_gaps` (the cylinder's cutoff at the band).

The postures are the stepping's floating-point expressions (no fused multiply-add:
setup.py's ``-ffp-contract=off``), so the same decisions give the same postures bit for bit;
the distances agree with the numpy paths to rounding (1e-16 m), far below anything a
decision compares them with (``tests/test_closing_compiled.py``: every decision of hundreds
of seeded candidates per primitive the same as the lockstep's and the stepping's, the
postures and contacts bit for bit the lockstep's). What is not computed changes no decision:

- a scan step whose every active link the motion bound (:meth:`~.field.LinkField.motion`)
  proves outside the band from the last posture whose distances are known is not evaluated
  (its answer, no event, is known; the lockstep skips such steps too);
- after the opening only the *active* links (those a moving coordinate drives) are measured,
  and a posture's measuring stops at the first below the band (the nearest is then below it:
  the bisection's branch is decided). An untouched link that is not active cannot touch
  later: every link is measured at the opening's last posture, where one in the band touches;
  a link becomes inactive only after a posture where it was active, and so measured (an
  event) or proved outside the band (a step), and outside the band it stays, since no
  coordinate that moves it moves again. So the stepping's touches (every link of the row in
  the band) are the active links' ones;
- as the numpy closed forms give a lower bound above the band where it decides every
  comparison (a cylinder's enclosing capsule, :func:`~.distance.segment_cylinder`), a box's
  separation from the capsule's axis along O's axes is taken where it exceeds the band, and a
  cylinder's enclosing capsule where its nearest point is on its lateral part with the link's
  axis outside it (that point is on the cylinder too: the same distance to rounding, without
  the bisection).

The closed postures' contacts are then taken by :func:`~.closing_batched.close_many` as for
the lockstep. Without the extension (no C compiler at install), or with :data:`ENABLED`
``False``, the lockstep closes every candidate (one warning says how to build it); a
candidate whose opening and segments take more than :data:`MAX_STEPS` steps together (a
direction with tiny entries, bounds far apart) is handed to the lockstep too, so every C
loop is bounded. A signal (Ctrl-C) is checked between candidates in the main thread: the
call raises its exception.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import SynergraspWarning
from ..model.geometry import GeomKind
from ..model.kinematics import DHConvention, dh_link_name
from .closing import penetration_error
from .lockstep import Lockstep

try:
    from . import _closing  # built by setup.py; typed by _closing.pyi
except ImportError:  # pragma: no cover - a build without a C compiler
    _closing = None

#: Module switch: ``False`` sends every closing through the numpy lockstep.
ENABLED = True
#: Steps of one candidate's opening and segments beyond which it is handed to the lockstep.
MAX_STEPS = 1_000_000
#: Whether a scan step cleared by the motion bound is skipped (the same decisions either way).
SKIP = True
_KINDS = {GeomKind.SPHERE: 0, GeomKind.CAPSULE: 1, GeomKind.BOX: 2, GeomKind.CYLINDER: 3}
_PENETRATES, _LONG = 1, 2  # the statuses of _closing.c (0: closed)
MISSING_MESSAGE = (
    "synergrasp.objects: the compiled closing (synergrasp.objects._closing) is not built, so "
    "the closing of a DH hand runs in numpy, several times slower; reinstall with a C compiler "
    "(pip install -e .) to build it"
)
_warned = False


def applies(field) -> bool:
    """Whether the compiled closing takes ``field``'s candidates: its fast path with a capsule
    to close (the C code takes at least one finger and one capsule), the switch on and the
    extension built (a missing extension warns once)."""
    global _warned
    if not (ENABLED and field.fast and field.names and field.shapes.hand.fingers):
        return False
    if _closing is None:
        if not _warned:
            _warned = True
            warnings.warn(MISSING_MESSAGE, SynergraspWarning, stacklevel=3)
        return False
    return True


def hand_plan(shapes) -> dict[str, np.ndarray]:
    """The arrays of ``shapes.hand`` the compiled closing reads (cached on ``shapes``):
    ``dh`` (J, 4) every joint's DH row, ``fingers`` (F, 3) each finger's first joint, joints
    and convention (0 standard, 1 modified), ``base`` (F, 4, 4), ``coupling`` (J, n),
    ``offset`` (J,), ``caps`` (S, 2) each capsule's start and end frame (finger f's frames
    0..m numbered from ``sum_{g < f} (m_g + 1)``; frame 0 the base), ``tip`` (S, 3) the point
    in the end frame (the finger's tip for its last limb, else 0; m) and ``reach`` (S, J)
    (:meth:`~.links.CapsuleLinks.reach`)."""
    cached = shapes.__dict__.get("_compiled_plan")
    if cached is not None:
        return cached
    hand = shapes.hand
    J = hand.n_joints
    dh, fingers, base = np.zeros((J, 4)), [], []
    frame_of, first = {}, {}  # a link's index in hand.link_names, a finger -> frame, frame 0
    frame = 0
    index = {name: i for i, name in enumerate(hand.link_names)}
    for f in hand.fingers:
        sl = hand.joint_slice(f.name)
        dh[sl] = f.dh
        fingers.append((sl.start, f.n_joints, int(f.convention is DHConvention.MODIFIED)))
        base.append(f.base)
        frame_of.update(
            {index[dh_link_name(f.name, i)]: frame + i for i in range(1, f.n_joints + 1)}
        )
        first[f.name] = frame
        frame += f.n_joints + 1
    # the capsules' ends where CapsuleLinks.segments takes them (its segment plan)
    start, _, end, tip = shapes._segment_plan()
    based = shapes._segment_masks()[0]
    caps = [
        (first[name] if b else frame_of[int(i)], frame_of[int(e)])
        for (_, name, _), i, e, b in zip(shapes.labels(), start, end, based, strict=True)
    ]
    plan = {
        "dh": dh,
        "fingers": np.array(fingers, np.int64).reshape(-1, 3),
        "base": np.ascontiguousarray(base, float),
        "coupling": np.ascontiguousarray(hand.coupling, float),
        "offset": np.ascontiguousarray(hand.offset, float),
        "caps": np.array(caps, np.int64).reshape(-1, 2),
        "tip": np.ascontiguousarray(tip, float).reshape(-1, 3),
        "reach": np.ascontiguousarray(shapes.reach(), float),
    }
    object.__setattr__(shapes, "_compiled_plan", plan)
    return plan


class CompiledRun:
    """The compiled closings of B candidates, with the results :class:`~.lockstep.Lockstep`
    leaves (``x``, ``x_start``, ``x_open`` (B, n) rad; ``stopped`` (B, n) and ``touch``
    (B, L) codes; ``sign``, ``counts`` (B,); ``errors`` {candidate: InputError})."""

    def __init__(self, field, drv, X0, d, lo, hi, tol, step, max_travel, centre, sign):
        plan = hand_plan(field.shapes)
        B, n = X0.shape
        L = len(field.names)
        geom = field.objs[0].geom
        size = np.zeros(3)
        size[: len(geom.size)] = geom.size
        self.x_start = X0.copy()  # as the lockstep's (X0 is the caller's)
        self.x, self.x_open = np.empty((B, n)), np.empty((B, n))
        self.stopped, self.touch = np.empty((B, n), np.int64), np.empty((B, L), np.int64)
        self.sign, self.counts = np.empty(B, np.int64), np.empty(B, np.int64)
        status = np.empty(B, np.int64)
        drv = np.ascontiguousarray(drv, bool)
        c = np.ascontiguousarray
        _closing.close_batch(  # pyright: ignore[reportOptionalMemberAccess]
            plan["dh"],
            plan["fingers"],
            plan["base"],
            plan["coupling"],
            plan["offset"],
            plan["caps"],
            plan["tip"],
            drv,
            np.any(drv & (d != 0), axis=1),
            plan["reach"],
            size,
            c(field.poses, float),
            c(centre, float),
            c(X0, float),
            c(d, float),
            c(lo, float),
            c(hi, float),
            self.x,
            self.x_open,
            self.stopped,
            self.touch,
            self.sign,
            self.counts,
            status,
            B,
            n,
            len(plan["dh"]),
            len(plan["fingers"]),
            L,
            _KINDS[geom.kind],
            float(field.shapes.radius),
            float(tol),
            float(step),
            0 if sign is None else int(sign),
            int(SKIP),
            MAX_STEPS,
        )
        self.errors = {
            int(i): penetration_error(max_travel) for i in np.flatnonzero(status == _PENETRATES)
        }
        long = np.flatnonzero(status == _LONG)
        if len(long):  # handed to the lockstep
            run = Lockstep(
                field, drv, X0[long], d, lo[long], hi[long], tol, step, max_travel, centre[long]
            )
            run.start(long, sign)
            run.run(long)
            for k, i in enumerate(long.tolist()):
                if k in run.errors:
                    self.errors[i] = run.errors[k]
            for name in ("x", "x_open", "stopped", "touch", "sign", "counts"):
                getattr(self, name)[long] = getattr(run, name)
