"""Bilinear (Tustin) discretization, ZOH discretization of the plant, and the preview delay D(s).

Tustin, s = (2/Ts)(z - 1)/(z + 1), in state space with M = (I - A Ts/2)^-1:
Ad = M (I + A Ts/2), Bd = Ts M B, Cd = C M, Dd = D + (Ts/2) C M B. A block-diagonal A stays block
diagonal, so an isolated integrator (A = 0) maps to a pole at exactly z = 1, and
(1 - s Ts/2)/(1 + s Ts/2) maps to exactly z^-1. Discrete controllers are returned balanced
(an unbalanced Tustin realization of a high-order controller amplifies round-off).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg as sla

from design.analysis.lti import balanced_ss
from design.control.law import check_anticipation
from design.sample_time import check_period


def tustin(sys, ts: float) -> control.StateSpace:
    """Tustin discretization of a continuous state space (no prewarping), dt = ``ts``."""
    ts = check_period("ts", ts)
    s = control.ss(sys)
    if s.isdtime(strict=True):
        raise ValueError("tustin expects a continuous-time system")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
    n = A.shape[0]
    if n == 0:
        return control.ss([], [], [], D, ts)
    M = np.linalg.inv(np.eye(n) - A * ts / 2)
    Ad = M @ (np.eye(n) + A * ts / 2)
    return control.ss(Ad, ts * M @ B, C @ M, D + ts / 2 * C @ M @ B, ts)


def zoh(sys, ts: float) -> control.StateSpace:
    """Zero-order-hold discretization (exact for piecewise-constant inputs), dt = ``ts``."""
    ts = check_period("ts", ts)
    s = control.ss(sys)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
    n, m = B.shape
    E = sla.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * ts)
    return control.ss(E[:n, :n], E[:n, n:], C, D, ts)


def delay_allpass(na: int, ts: float) -> control.StateSpace:
    """D(s) = ((1 - s Ts/2)/(1 + s Ts/2))^Na as a cascade of first-order all-pass sections.

    Each section (1 - s Ts/2)/(1 + s Ts/2) = -1 + (4/Ts)/(s + 2/Ts) is realized as
    a = -2/Ts, b = c = 2/sqrt(Ts), d = -1 (balanced); section k feeds section k+1. Na = 0 gives
    the static gain 1.
    """
    ts = check_period("ts", ts)
    na = check_anticipation(na, "anticipation Na")
    if na == 0:
        return control.ss([], [], [], [[1.0]])
    a, b, c, d = -2.0 / ts, 2.0 / np.sqrt(ts), 2.0 / np.sqrt(ts), -1.0
    A = np.zeros((na, na))
    B = np.zeros((na, 1))
    C = np.zeros((1, na))
    # x_k' = a x_k + b y_{k-1}, y_k = c x_k + d y_{k-1}, y_0 = input
    # y_k = sum_{j <= k} c d^(k-j) x_j + d^(k+1) u, so x_k' = a x_k + b y_{k-1} expands to:
    for k in range(na):
        A[k, k] = a
        for j in range(k):
            A[k, j] = b * c * d ** (k - 1 - j)
        B[k, 0] = b * d**k
    for j in range(na):
        C[0, j] = c * d ** (na - 1 - j)
    return control.ss(A, B, C, [[d**na]])


def discrete_delay(na: int, ts: float) -> control.StateSpace:
    """z^-Na as a shift register, dt = ``ts``."""
    ts = check_period("ts", ts)
    if na == 0:
        return control.ss([], [], [], [[1.0]], ts)
    A = np.eye(na, k=-1)
    B = np.zeros((na, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, na))
    C[0, -1] = 1.0
    return control.ss(A, B, C, [[0.0]], ts)


def discretize_controller(sys, ts: float) -> control.StateSpace:
    """Tustin then a balanced realization; an exact integrator (a zero row and column of A, as
    produced by :meth:`design.control.reduction.IsolatedController.system`) is kept as its own state with
    pole exactly 1."""
    s = control.ss(sys)
    A = np.asarray(s.A, dtype=float)
    if A.shape[0] and np.all(A[0, :] == 0) and np.all(A[:, 0] == 0):
        rest = control.ss(A[1:, 1:], s.B[1:], s.C[:, 1:], s.D)
        rd = balanced_ss(tustin(rest, ts))
        # integrator: Tustin of b c / s -> (Ad, Bd, Cd, Dd) = (1, Ts b, c, Ts/2 c b); scale b = c
        gain = float(s.C[0, 0] * s.B[0, 0])
        root = np.sqrt(abs(gain) * ts)
        Ad = sla.block_diag(np.ones((1, 1)), rd.A)
        Bd = np.vstack([[[root]], rd.B])
        Cd = np.hstack([[[np.sign(gain) * root]], rd.C])
        Dd = rd.D + ts / 2 * gain
        return control.ss(Ad, Bd, Cd, Dd, ts)
    return balanced_ss(tustin(s, ts))
