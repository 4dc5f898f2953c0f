"""The ``synergrasp`` command line: the top layer; one module per sub-command."""

from .app import main

__all__ = ["main"]
