"""The ``parallel_map`` protocol of the design's independent pieces.

A design function that has independent pieces (the structured search's per-joint stage, the
per-joint designs, the coupled H_ff's order candidates) takes an optional ``parallel_map``:
``parallel_map(fn, items)`` returns ``[fn(item) for item in items]``, in item order, and may run
the calls in worker processes (``fn`` is then a module-level function and every item pickles).
Every piece is a deterministic function of its item, so the result does not depend on where it
ran. ``design`` imports no process pool: the caller passes one in
(:func:`diagrams.parallel.local_first_map`); without one, :func:`serial_map` runs the pieces one
after the other, here.
"""

from __future__ import annotations


def serial_map(fn, items) -> list:
    """``[fn(item) for item in items]``: the default ``parallel_map``."""
    return [fn(item) for item in items]


def mapper(parallel_map=None):
    """``parallel_map``, or :func:`serial_map` when it is None."""
    return serial_map if parallel_map is None else parallel_map
