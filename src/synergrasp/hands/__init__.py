"""Hands: built-in hands and (with the ``hands`` extra) loaders of robot model files.

Layer 2 (imports :mod:`synergrasp.model` and below). :func:`paradigmatic_hand` builds
SynGrasp's paradigmatic hand with the paper's 15 coordinates.
"""

from .paradigmatic import paradigmatic_hand

__all__ = ["paradigmatic_hand"]
