"""Discrete SISO state-space blocks stacked into one block-diagonal realization.

Both discrete controllers (Figs 4 and 10) run a set of SISO filters per joint,
x[k+1] = A x[k] + B w[k], y[k] = C x[k] + D w[k]. This module validates the (A, B, C, D) data and
stacks them so a controller's Drake callbacks do one matrix product per sample instead of a
Python loop over blocks. Each block is first balanced by a diagonal similarity
(``scipy.linalg.matrix_balance``), which leaves its transfer function unchanged and reduces
round-off in badly scaled Tustin realizations (docs/design.md).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import scipy.linalg


def _parse(name: str, system):
    """(A, B, C, D) as 2-D float arrays from a state-space system, a tuple or a dict."""
    if isinstance(system, dict):
        try:
            mats = [system[k] for k in "ABCD"]
        except KeyError as err:
            raise ValueError(f"{name} must have keys A, B, C, D, got {sorted(system)}") from err
    elif isinstance(system, tuple | list) and len(system) == 4:
        mats = list(system)
    elif all(hasattr(system, k) for k in "ABCD"):
        mats = [system.A, system.B, system.C, system.D]
    else:
        raise TypeError(
            f"{name} must be a state-space system or an (A, B, C, D) tuple, got {type(system).__name__}"
        )
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in mats)
    return A, B, C, D


def _check_finite(name: str, mats) -> None:
    for label, m in zip("ABCD", mats, strict=True):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"{name}.{label} has non-finite entries")


def siso_matrices(name: str, system):
    """(A, B, C, D) as float arrays of a SISO discrete system; raises naming ``name``.

    ``system`` is a ``control.StateSpace`` (or anything with A, B, C, D attributes) or a
    ``(A, B, C, D)`` tuple / dict with those keys.
    """
    A, B, C, D = _parse(name, system)
    nx = A.shape[0] if A.size else 0
    if A.size == 0:
        A, B, C = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    if A.shape != (nx, nx) or B.shape != (nx, 1) or C.shape != (1, nx) or D.shape != (1, 1):
        raise ValueError(
            f"{name} must be SISO with A {nx}x{nx}, B {nx}x1, C 1x{nx}, D 1x1; got A {A.shape}, "
            f"B {B.shape}, C {C.shape}, D {D.shape}"
        )
    _check_finite(name, (A, B, C, D))
    return A, B, C, D


def mimo_matrices(name: str, system, n: int):
    """(A, B, C, D) as float arrays of an n-input, n-output discrete system; raises naming ``name``.

    Accepts the same forms as :func:`siso_matrices`.
    """
    A, B, C, D = _parse(name, system)
    nx = A.shape[0] if A.size else 0
    if A.size == 0:
        A, B, C = np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0))
    if A.shape != (nx, nx) or B.shape != (nx, n) or C.shape != (n, nx) or D.shape != (n, n):
        raise ValueError(
            f"{name} must be {n} x {n} with A {nx}x{nx}, B {nx}x{n}, C {n}x{nx}, D {n}x{n}; got A "
            f"{A.shape}, B {B.shape}, C {C.shape}, D {D.shape}"
        )
    _check_finite(name, (A, B, C, D))
    return A, B, C, D


def check_period(name: str, value) -> float:
    """``value`` as a sample period in s: a real number, finite and > 0.

    The one sample-time validator of systems/ (every Drake system and :class:`systems.pid.PidGains`
    takes its ``sample_time`` through it). ``TypeError`` ``"NAME must be a number, got VALUE"`` for
    a bool (``True`` is not a sample time) or a non-number (a string such as ``"0.004"`` too);
    ``ValueError`` ``"NAME must be finite and > 0 s, got VALUE"`` for NaN, an infinity or a value
    <= 0. An int is accepted.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r}")
    ts = float(value)
    if not math.isfinite(ts) or ts <= 0.0:
        raise ValueError(f"{name} must be finite and > 0 s, got {value!r}")
    return ts


def check_sample_time(name: str, system, sample_time: float) -> None:
    """Raise if ``system`` (when it carries a ``dt``) is not discrete with period ``sample_time``."""
    dt = getattr(system, "dt", None)
    if dt is None or isinstance(system, tuple | list | dict):
        return
    if dt is True or dt == 0 or not math.isclose(float(dt), sample_time, rel_tol=1e-9):
        raise ValueError(f"{name} must be discrete with dt = {sample_time} s, got dt = {dt!r}")


def balance(A, B, C):
    """Diagonal similarity T^-1 A T, T^-1 B, C T that balances A's rows and columns."""
    if A.shape[0] == 0:
        return A, B, C
    _, (scale, perm) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / scale)[:, None] * scale[None, :]
    return Ab, B / scale[:, None], C * scale[None, :]


def stack_siso(blocks):
    """Block-diagonal realization of SISO blocks ``[(A, B, C, D), ...]``.

    Block j reads input j and writes output j. Returns (A, B, C, D) with shapes (N, N), (N, m),
    (m, N), (m, m), N the total order, m the number of blocks.
    """
    m = len(blocks)
    sizes = [b[0].shape[0] for b in blocks]
    N = sum(sizes)
    A = np.zeros((N, N))
    B = np.zeros((N, m))
    C = np.zeros((m, N))
    D = np.zeros((m, m))
    o = 0
    for j, (a, b, c, d) in enumerate(blocks):
        a, b, c = balance(a, b, c)
        k = a.shape[0]
        A[o:o + k, o:o + k] = a
        B[o:o + k, j] = b[:, 0]
        C[j, o:o + k] = c[0, :]
        D[j, j] = d[0, 0]
        o += k
    return A, B, C, D
