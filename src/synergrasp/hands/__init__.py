"""Hands: built-in hands and (with the ``hands`` extra) loaders of robot model files.

Layer 2 (imports :mod:`synergrasp.model` and below). :func:`paradigmatic_hand` builds
SynGrasp's paradigmatic hand with the paper's 15 coordinates; :func:`load_hand` reads an MJCF
or URDF model file (:mod:`.model_file`; ``mujoco`` is imported only when it is called);
:func:`shadow_santello_synergies` maps Santello's synergies onto the Shadow hand (:mod:`.shadow`).
"""

from .model_file import load_hand
from .paradigmatic import paradigmatic_hand
from .shadow import shadow_santello_synergies

__all__ = ["load_hand", "paradigmatic_hand", "shadow_santello_synergies"]
