"""The structured search's optimizer: the largest of many signed goals driven to <= 0.

:func:`search` runs SLSQP on the epigraph form of min_x max_i g_i(x) (:func:`minimax`) and, while
the goals are not met, Nelder-Mead on a hinge score from the best point and SLSQP again, as MATLAB
``systune`` minimizes its largest normalized goal. Every stage stops at the first candidate whose
largest goal is <= 0 (every goal met with the search's slack).

SLSQP's Jacobian is a forward difference with an absolute step :data:`FINITE_DIFFERENCE_STEP`,
one goal evaluation per variable. Its evaluations are independent: when the goals are a
:class:`PrefetchedGoals`, they are computed ahead in chunks through a ``parallel_map``
(:mod:`design.mapping`) and then served, in SLSQP's own order, to the same bookkeeping as
one after the other. The search's path, result and count of candidates are therefore those of
the serial run, bit for bit (the chunks compute the same deterministic function of the same x).
"""

from __future__ import annotations

import numpy as np
import scipy.optimize as so

# SLSQP's own finite differences (scipy.optimize._slsqp_py): the pooled Jacobian must be its
# Jacobian to the bit, and only this private function takes a map of its evaluations (``workers``).
# tests/design/test_minimax.py and the design command's 1-against-2-workers test catch a change.
from scipy.optimize._numdiff import approx_derivative

from design.mapping import mapper

FINITE_DIFFERENCE_STEP = 1e-4
"""SLSQP's ``eps``: the absolute step of its forward-difference Jacobian, in the search variables
(natural logarithms of frequencies and ratios)."""

JACOBIAN_CHUNKS = 2
"""How many pieces a Jacobian's evaluations are split into for a ``parallel_map``: one runs in
this process, the others on workers (2: the 2-core machine of the benchmarks)."""


def score(v) -> float:
    """The hinge score of Nelder-Mead: largest violation plus a tenth of their sum."""
    a = np.asarray(v, dtype=float)
    if not a.size:
        return 0.0
    return float(a.max() + 0.1 * a.sum())


class _Met(Exception):
    def __init__(self, x):
        super().__init__("met")
        self.x = x


class PrefetchedGoals:
    """Goals whose values at many points can be computed ahead, in parallel.

    ``goals(x)`` counts one candidate (``count()``) and returns ``values(x)``, or the value that
    :meth:`prefetch` computed for that x (re-raising the ValueError or LinAlgError it raised).

    Parameters
    ----------
    values : callable
        ``values(x) -> ndarray``, a deterministic function of x.
    chunk_values : callable
        Module-level ``chunk_values((context, xs)) -> list``: ``values`` of every x of ``xs``, in
        order, a ValueError or LinAlgError in place of the value it raised; ``context`` pickles.
    context : object
        What ``chunk_values`` needs besides the points.
    parallel_map : callable
        ``parallel_map(fn, items)`` of :mod:`design.mapping`.
    count : callable
        Called once per candidate served.
    chunks : int
        How many pieces a Jacobian's points are split into (default :data:`JACOBIAN_CHUNKS`; 1
        with no ``parallel_map``: one ``chunk_values`` call here, which may evaluate its points
        together).
    """

    def __init__(self, values, chunk_values, context, parallel_map, count, chunks: int = JACOBIAN_CHUNKS):
        self.values, self.chunk_values, self.context = values, chunk_values, context
        self.map, self.count = mapper(parallel_map), count
        self.chunks = int(chunks)
        if self.chunks < 1:
            raise ValueError(f"chunks must be an integer >= 1, got {chunks!r}")
        self._ahead: dict = {}

    def __call__(self, x):
        self.count()
        v = self._ahead.get(np.asarray(x, dtype=float).tobytes())
        if v is None:
            return self.values(x)
        if isinstance(v, Exception):
            raise v
        return v

    def prefetch(self, xs, known=None) -> None:
        """Compute the values at ``xs`` (1-D arrays) in :attr:`chunks` pieces; ``known`` maps
        ``x.tobytes()`` to values already at hand."""
        self._ahead = dict(known or {})
        todo = [x for x in xs if x.tobytes() not in self._ahead]
        parts = [p for p in np.array_split(np.arange(len(todo)), self.chunks) if p.size]
        done = self.map(self.chunk_values, [(self.context, [todo[i] for i in p]) for p in parts])
        for x, v in zip(todo, [v for chunk in done for v in chunk], strict=True):
            self._ahead[x.tobytes()] = v

    def forget(self) -> None:
        """Drop the values computed ahead."""
        self._ahead = {}


def nelder_mead(fun, x0, max_evaluations: int) -> tuple[np.ndarray, float]:
    """Nelder-Mead on ``fun`` until it reaches 0 (every goal met with slack) or the budget ends."""

    def wrapped(x):
        c = fun(x)
        if c <= 0.0:
            raise _Met(np.array(x))
        return c

    try:
        opts = {"maxfev": int(max_evaluations), "xatol": 1e-4, "fatol": 1e-6, "adaptive": True}
        r = so.minimize(wrapped, x0, method="Nelder-Mead", options=opts)
        return np.asarray(r.x), float(r.fun)
    except _Met as met:
        return met.x, 0.0


def search(goals, hinge, x0, nm_evaluations: int, restarts: int, slsqp_iterations: int) -> np.ndarray:
    """SLSQP on the signed ``goals``; while not met, Nelder-Mead on the ``hinge`` score from the
    best point and SLSQP again (``restarts`` times). Returns the candidate with the smallest
    largest goal. A step far out (a frequency of exp(800)) overflows to inf, which the goals score
    as unmet: numpy's warnings about it are silenced here, where that is the expected outcome."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _search_unwarned(goals, hinge, x0, nm_evaluations, restarts, slsqp_iterations)


def _search_unwarned(goals, hinge, x0, nm_evaluations: int, restarts: int, slsqp_iterations: int):
    def worst(x):
        try:
            v = np.asarray(goals(x), dtype=float)
        except (ValueError, np.linalg.LinAlgError):
            return np.inf
        return float(v.max()) if np.all(np.isfinite(v)) else np.inf

    x, c = minimax(goals, x0, slsqp_iterations)
    best = min((worst(np.asarray(x0, dtype=float)), 0, np.asarray(x0, dtype=float)), (worst(x), 1, x),
               key=lambda e: e[0])
    for k in range(max(0, int(restarts))):
        if best[0] <= 0.0:
            break
        xn, _ = nelder_mead(hinge, best[2], nm_evaluations)
        xs, _ = minimax(goals, xn, slsqp_iterations)
        best = min(best, (worst(xn), 2 + 2 * k, xn), (worst(xs), 3 + 2 * k, xs), key=lambda e: e[0])
    return best[2]


def minimax(goals, x0, max_iterations: int) -> tuple[np.ndarray, float]:
    """min over x of max_i goals(x)_i by SLSQP on the epigraph (x, t): min t, goals(x) <= t.

    Returns the best x seen and its max goal; stops early once max goal <= 0. With a
    :class:`PrefetchedGoals`, each Jacobian's evaluations are computed ahead (module docstring)."""
    best = [np.asarray(x0, dtype=float), np.inf]
    cache = {}  # the latest point's goals (the constraint and its Jacobian ask at the same x)

    def g(x):
        key = x.tobytes()
        if key not in cache:
            try:
                v = np.asarray(goals(x), dtype=float)
            except (ValueError, np.linalg.LinAlgError):
                v = None
            if v is None or not np.all(np.isfinite(v)):
                v = np.full(cache_size[0] or 1, 1e3)
            cache_size[0] = v.size
            cache.clear()
            cache[key] = v
            m = float(v.max())
            if m < best[1]:
                best[0], best[1] = np.array(x), m
            if m <= 0.0:
                raise _Met(np.array(x))
        return cache[key]

    def ahead_map(fun, zs):
        # the points that g would evaluate, in SLSQP's order, as the serial run's cache decides;
        # the point at hand (the Jacobian's base) is known already
        zs = [np.asarray(z) for z in zs]
        (base, value), = cache.items()
        current, wanted = base, []
        for z in zs:
            key = z[:-1].tobytes()
            if key != current:
                wanted.append(z[:-1])
            current = key
        goals.prefetch(wanted, {base: value})
        try:
            return [fun(z) for z in zs]
        finally:
            goals.forget()

    cache_size = [0]
    try:
        g0 = g(np.asarray(x0, dtype=float))
    except _Met as met:
        return met.x, 0.0
    z0 = np.concatenate([x0, [float(g0.max())]])
    cons = {"type": "ineq", "fun": lambda z: z[-1] - g(z[:-1])}
    if isinstance(goals, PrefetchedGoals):
        # SLSQP's own Jacobian of a constraint without one (scipy.optimize._slsqp_py), its
        # evaluations through ahead_map
        cons["jac"] = lambda z: approx_derivative(cons["fun"], z, method="2-point",
                                                  abs_step=FINITE_DIFFERENCE_STEP,
                                                  bounds=(-np.inf, np.inf), workers=ahead_map)
    try:
        so.minimize(lambda z: z[-1], z0, method="SLSQP", constraints=[cons],
                    jac=lambda z: np.r_[np.zeros(z.size - 1), 1.0],
                    options={"maxiter": int(max_iterations), "ftol": 1e-6, "eps": FINITE_DIFFERENCE_STEP})
    except _Met as met:
        return met.x, 0.0
    return best[0], max(0.0, best[1])
