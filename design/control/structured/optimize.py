"""Minimize the largest of nonsmooth goals from their pieces' values and gradients.

The objective is F(x) = max_i f_i(x) over every piece of every goal
(:class:`~design.control.structured.goals.Pieces`). Each iteration solves the linear program of
the first-order model inside a box trust region (Madsen's minimax method; the linear
counterpart of Apkarian and Noll's step over the active subgradients),

    min_{d, t} t   subject to   f_i + g_i . d <= t for every piece i,   |d|_inf <= Delta,

with scipy's HiGHS, accepts the step when the actual decrease is at least a tenth of the predicted
one, and grows or shrinks Delta by the ratio of the two. It does not stop at feasibility: it runs
until the predicted decrease falls below ``tolerance`` (a stationary point of F, where no
direction lowers every active piece) or the iteration budget is spent, so the result sits where
the worst goal is as far inside its bound as the structure allows, a point defined by the problem
and not by the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from design.control.structured.goals import Pieces


@dataclass(frozen=True)
class MinimaxResult:
    """Result of :func:`minimize_max`.

    Attributes
    ----------
    x : numpy.ndarray
        The final point.
    worst : float
        F(x), the largest piece.
    iterations, evaluations : int
        Iterations taken and evaluations of the pieces (one per trial point).
    converged : bool
        The predicted decrease fell below the tolerance (else the budget ran out).
    history : tuple of float
        F at each accepted point, the start first.
    """

    x: np.ndarray
    worst: float
    iterations: int
    evaluations: int
    converged: bool
    history: tuple


def _step(p: Pieces, delta: float, lower: np.ndarray, upper: np.ndarray, x: np.ndarray):
    """The LP step d and its predicted max of the model, within the box and the bounds."""
    m, n = p.gradients.shape
    c = np.zeros(n + 1)
    c[-1] = 1.0
    a = np.hstack([p.gradients, -np.ones((m, 1))])
    bounds = [(max(-delta, lo - xi), min(delta, hi - xi)) for xi, lo, hi in zip(x, lower, upper, strict=True)]
    res = linprog(c, A_ub=a, b_ub=-p.values, bounds=bounds + [(None, None)], method="highs")
    if res.status != 0:
        return np.zeros(n), p.worst
    return res.x[:n], float(res.x[-1])


def minimize_max(pieces, x0, *, iterations: int = 100, tolerance: float = 1e-4, delta: float = 0.2,
                 lower=None, upper=None) -> MinimaxResult:
    """Minimize max_i f_i(x) (module docstring).

    Parameters
    ----------
    pieces : callable
        ``pieces(x) -> Pieces``; may raise ValueError or numpy.linalg.LinAlgError for a point
        outside the problem's domain (treated as a rejected step).
    x0 : array_like
        Start.
    iterations : int
        Budget of LP steps.
    tolerance : float
        Stop when the predicted decrease of F is below this.
    delta : float
        Initial trust-region half-width, in the units of x.
    lower, upper : array_like, optional
        Bounds on x (default unbounded).
    """
    x = np.asarray(x0, dtype=float).copy()
    lower = np.full(x.size, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    upper = np.full(x.size, np.inf) if upper is None else np.asarray(upper, dtype=float)
    p = pieces(x)
    evaluations, f = 1, p.worst
    history = [f]
    converged = False
    it = 0
    for it in range(1, iterations + 1):  # noqa: B007 (the count is returned)
        d, model = _step(p, delta, lower, upper, x)
        predicted = f - model
        if predicted < tolerance:
            converged = True
            break
        trial = x + d
        evaluations += 1
        try:
            pt = pieces(trial)
            ft = pt.worst
        except (ValueError, np.linalg.LinAlgError):
            pt, ft = None, np.inf
        ratio = (f - ft) / predicted if np.isfinite(ft) else -np.inf
        if ratio >= 0.1:
            x, p, f = trial, pt, ft
            history.append(f)
            if ratio > 0.75 and np.max(np.abs(d)) > 0.99 * delta:
                delta *= 2.0
        else:
            delta *= 0.25 if ratio < 0 else 0.5
    return MinimaxResult(x, float(f), it, evaluations, converged, tuple(history))
