"""Sub-commands of ``elastic-hinf``, one module each, discovered by :mod:`diagrams.cli`."""
