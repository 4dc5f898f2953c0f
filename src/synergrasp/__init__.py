"""synergrasp."""
