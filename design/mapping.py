"""The ``parallel_map`` protocol of the design's independent pieces.

A design function that has independent pieces (the structured search's per-joint stage, the
per-joint designs, the coupled H_ff's order candidates) takes an optional ``parallel_map``:
``parallel_map(fn, items)`` returns ``[fn(item) for item in items]``, in item order, and may run
the calls in worker processes (``fn`` is then a module-level function and every item pickles).
Every piece is a deterministic function of its item, run at the caller's BLAS thread count
(:func:`mapper`), so the result does not depend on where it ran. ``design`` imports no process
pool: the caller passes one in (:func:`diagrams.parallel.local_first_map`); without one,
:func:`serial_map` runs the pieces one after the other, here.
"""

from __future__ import annotations

from functools import partial


def serial_map(fn, items) -> list:
    """``[fn(item) for item in items]``: the default ``parallel_map``."""
    return [fn(item) for item in items]


def mapper(parallel_map=None):
    """:func:`serial_map` when ``parallel_map`` is None; else ``parallel_map`` with every call of
    ``fn`` made at this process's BLAS thread count (the count changes results in the last bits:
    :mod:`design.blas`)."""
    if parallel_map is None:
        return serial_map

    def run(fn, items) -> list:
        from design.blas import blas_threads

        return parallel_map(partial(_with_blas_threads, fn, blas_threads()), items)

    return run


def _with_blas_threads(fn, threads, item):
    from design.blas import blas_threads_set

    with blas_threads_set(threads):
        return fn(item)
