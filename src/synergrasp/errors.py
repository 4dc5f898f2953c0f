"""The synergrasp exception family.

Every error raised at the public boundary derives from :class:`SynergraspError`, so a caller can
catch one type. Messages say what was expected, what came and how to fix it.

- :class:`InputError` (also a :class:`ValueError`): an argument has the wrong shape, is not
  finite, is out of range, or names something that does not exist.
- :class:`GraspFileError`: a grasp or sweep file cannot be read or does not validate; the
  message names the file and the field.
- :class:`ModelError`: the input is valid but the model cannot be built from it (for example a
  contact normal that is undefined because the object centre lies on the limb).
"""

from __future__ import annotations


class SynergraspError(Exception):
    """Base class of every error synergrasp raises on purpose."""


class InputError(SynergraspError, ValueError):
    """An argument is malformed: wrong shape, not finite, out of range or an unknown name."""


class GraspFileError(InputError):
    """A grasp or sweep file is malformed; the message names the file and the field."""


class ModelError(SynergraspError):
    """Valid input from which the requested model quantity cannot be built."""


class SynergraspWarning(UserWarning):
    """Base class of the sanity-check warnings: input that is valid but looks mistaken.

    Silence one kind with ``warnings.simplefilter("ignore", UnitsWarning)`` (or the CLI's
    ``--ignore-warning UnitsWarning``); see the errors reference for each check.
    """


class UnitsWarning(SynergraspWarning):
    """A value whose size suggests the wrong unit (mm for m, degrees for rad, N/mm for N/m)."""


class PlausibilityWarning(SynergraspWarning):
    """A value in its right unit but outside the physically plausible range (e.g. mu > 5)."""


class ContactGeometryWarning(SynergraspWarning):
    """Contact geometry that contradicts the object, e.g. a normal pointing away from its centre."""


class SynergyWarning(SynergraspWarning):
    """A synergy matrix is usable but not what the model assumes (e.g. not orthonormal)."""
