"""Sub-commands of the ``synergrasp`` command line, one module each."""
