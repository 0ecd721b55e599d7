"""Single-threaded BLAS for the small dense problems of the synthesis.

The Riccati solvers of SLICOT (slycot's bundled OpenBLAS) work on 20-80 state matrices; OpenBLAS
threading on them costs more than it gains (measured: sb10ad on a 35-state plant takes 0.23 s with
2 threads and 0.014 s with 1). :func:`single_threaded_blas` sets every loaded OpenBLAS (numpy's,
scipy's, slycot's) to one thread inside the block and restores the previous count after; without
an OpenBLAS it does nothing. The thread count changes results in the last bits (a balanced
reduction of a 77-state H_ff differed), so work handed to another process runs with the caller's
count (:func:`blas_threads`, :func:`blas_threads_set`; :func:`design.mapping.mapper`).
"""

from __future__ import annotations

import ctypes
import re
from contextlib import contextmanager

_NAMES = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads")
_GET = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads", "openblas_get_num_threads")


def _libraries() -> list:
    """Every OpenBLAS this process has loaded (numpy's, scipy's, slycot's), as ctypes libraries."""
    try:
        with open("/proc/self/maps") as fh:
            paths = set(re.findall(r"(/\S*openblas\S*\.so\S*)", fh.read()))
    except OSError:
        return []
    out = []
    for p in sorted(paths):
        try:
            out.append(ctypes.CDLL(p))
        except OSError:
            continue
    return out


def _handles():
    out = []
    for lib in _libraries():
        for s, g in zip(_NAMES, _GET, strict=True):
            if hasattr(lib, s) and hasattr(lib, g):
                out.append((getattr(lib, s), getattr(lib, g)))
                break
    return out


_CORE = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename")


def blas_core() -> str | None:
    """The kernel family the first loaded OpenBLAS picked for this CPU (e.g. ``Haswell``,
    ``SkylakeX``; its DYNAMIC_ARCH builds choose at load time, and the kernels round differently),
    or None without one."""
    for lib in _libraries():
        for name in _CORE:
            if hasattr(lib, name):
                fn = getattr(lib, name)
                fn.restype = ctypes.c_char_p
                return fn().decode()
    return None


def blas_threads() -> int | None:
    """The thread count of the first loaded OpenBLAS, or None without one."""
    handles = _handles()
    return int(handles[0][1]()) if handles else None


@contextmanager
def blas_threads_set(threads: int | None):
    """Context manager: every loaded OpenBLAS at ``threads`` threads inside the block (None:
    unchanged), the previous counts restored after."""
    handles = [] if threads is None else _handles()
    previous = []
    for set_n, get_n in handles:
        previous.append(int(get_n()))
        set_n(int(threads))
    try:
        yield
    finally:
        for (set_n, _), n in zip(handles, previous, strict=True):
            set_n(n)


def single_threaded_blas():
    """Context manager: OpenBLAS limited to one thread inside the block."""
    return blas_threads_set(1)
