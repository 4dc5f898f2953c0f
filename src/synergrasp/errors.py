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
