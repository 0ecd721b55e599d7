"""Integrator isolation and DC-matching balanced reduction of the H-infinity controllers.

The synthesis sees the plant integrator shifted to s + eps and the low-frequency weight
(s + w_I)/(s + eps_I w_I); the optimal H_fb then carries a slow real pole lambda_0 ~ -eps_I w_I.
:func:`isolate_integrator` splits H_fb = r0/(s - lambda_0) + H_rest(s) (an exact similarity
transform, ordered Schur form plus a Sylvester decoupling) and replaces lambda_0 by 0: an exact
integral action and zero static error (the paper's "isolation"). Only H_rest is reduced, so the
truncation never touches the integrator.

Reduction is balanced truncation with DC matching (singular perturbation, ``control.balred``
``method="matchdc"``): plain truncation can leave slow unstable loop poles that a frequency grid
starting at 0.01 Hz hides. Both keep the bound ||H - H_r||_inf <= 2 sum(discarded Hankel singular
values).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from design.analysis.lti import balanced_ss, hinf_norm


@dataclass(frozen=True)
class IsolatedController:
    """H(s) = integral_gain / s + rest(s) after isolation; ``slow_pole`` is the replaced lambda_0."""

    integral_gain: float
    slow_pole: float
    rest: control.StateSpace

    def system(self) -> control.StateSpace:
        """The whole controller, state 0 the exact integrator (A[0, 0] = 0)."""
        r = self.rest
        A = sla.block_diag(np.zeros((1, 1)), r.A)
        B = np.vstack([[[1.0]], r.B])
        C = np.hstack([[[self.integral_gain]], r.C])
        return control.ss(A, B, C, r.D)


def isolate_integrator(H: control.StateSpace, target: float) -> IsolatedController:
    """Separate the real pole of the SISO continuous controller H nearest ``target`` and move it
    to s = 0.

    Parameters
    ----------
    H : control.StateSpace
        Controller from the synthesis.
    target : float
        Expected location of the integral-action pole, rad/s (< 0): -eps_I w_I, the pole of the
        low-frequency weight that the optimal controller copies. The chosen pole must be real,
        within a factor 10 of ``target`` and 1 % away from every other pole; otherwise
        ``ValueError`` (the weights gave no integral action).
    """
    H = balanced_ss(H)
    if not target < 0:
        raise ValueError(f"integrator target pole must be < 0 rad/s, got {target}")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (H.A, H.B, H.C, H.D))
    ev = np.linalg.eigvals(A)
    real = np.nonzero(np.abs(ev.imag) <= 1e-9 * np.maximum(1.0, np.abs(ev)))[0]
    if real.size == 0:
        raise ValueError("H_fb has no real pole to isolate")
    dist = np.abs(np.log(np.abs(ev[real].real) + 1e-300) - np.log(-target))
    k = int(real[np.argmin(dist)])
    lam = ev[k]
    others = np.delete(ev, k)
    if not (0.1 < lam.real / target < 10.0):
        raise ValueError(
            f"H_fb has no real pole near {target:.4g} rad/s to isolate (nearest {lam:.4g}); "
            "the low-frequency weight W_I gave no integral action"
        )
    if others.size and np.abs(others - lam).min() < 0.01 * abs(lam):
        raise ValueError(
            f"H_fb's pole {lam.real:.4g} rad/s is not separated from "
            f"{others[np.argmin(np.abs(others - lam))]:.4g}"
        )
    sep = 0.5 * (np.abs(others - lam).min() if others.size else abs(lam))
    lam = float(lam.real)
    # ordered real Schur form with lambda_0 first
    T, Z, _ = sla.schur(A, output="real", sort=lambda x, y: abs(complex(x, y) - lam) < sep)
    if abs(T[0, 0] - lam) > sep:
        raise ValueError("Schur reordering failed to isolate the slow pole")
    a12 = T[0:1, 1:]
    A22 = T[1:, 1:]
    # decouple: X solves lam X - X A22 = -a12 -> X (lam I - A22) = -a12
    X = np.linalg.solve((lam * np.eye(A22.shape[0]) - A22).T, -a12.T).T
    # new coordinates x = Z M xi with M = [[1, X], [0, I]] -> block diagonal
    n = A.shape[0]
    M = np.eye(n)
    M[0:1, 1:] = X
    Mi = np.eye(n)
    Mi[0:1, 1:] = -X
    At = Mi @ T @ M
    if np.abs(At[0, 1:]).max(initial=0) > 1e-8 * max(1.0, np.abs(At).max()):
        raise ValueError("integrator decoupling failed")
    Bt = Mi @ Z.T @ B
    Ct = C @ Z @ M
    gain = float(Ct[0, 0] * Bt[0, 0])
    rest = balanced_ss(control.ss(At[1:, 1:], Bt[1:], Ct[:, 1:], D))
    return IsolatedController(integral_gain=gain, slow_pole=lam, rest=rest)


@dataclass(frozen=True)
class Reduction:
    """A reduced system, its error bound 2 sum(discarded HSV) and the measured H-inf error."""

    system: control.StateSpace
    bound: float
    error: float
    hankel_singular_values: np.ndarray


def reduce_balanced(sys: control.StateSpace, order: int, method: str = "matchdc") -> Reduction:
    """Balanced reduction of a stable continuous system to ``order`` states, with its bound.

    Parameters
    ----------
    sys : control.StateSpace
        Stable, continuous.
    order : int
        Target order (>= 0); if >= the minimal order, the system is returned balanced.
    method : {"matchdc", "truncate"}
        Singular perturbation (DC gain kept exactly) or plain truncation.
    """
    sys = control.ss(sys)
    if order < 0:
        raise ValueError(f"reduction order must be >= 0, got {order}")
    ev = np.linalg.eigvals(sys.A) if sys.nstates else np.array([])
    if ev.size and ev.real.max() >= 0:
        raise ValueError(f"reduce_balanced needs a stable system (max Re pole {ev.real.max():.4g})")
    hsv = (
        np.sort(np.real(np.asarray(control.hankel_singular_values(sys))))[::-1]
        if sys.nstates
        else np.array([])
    )
    if order >= sys.nstates:
        red = balanced_ss(sys)
        return Reduction(red, 0.0, 0.0, hsv)
    if order == 0:
        red = control.ss([], [], [], sys.dcgain() if method == "matchdc" else sys.D)
    else:
        red = balanced_ss(control.balred(sys, order, method=method))
    bound = 2.0 * float(np.sum(hsv[order:]))
    err, _ = hinf_norm(control.ss(sys) - red, w_min=1e-6)
    return Reduction(red, bound, float(err), hsv)


def split_stable(sys: control.StateSpace) -> tuple[control.StateSpace, control.StateSpace]:
    """sys = stable + antistable (continuous): ordered real Schur form and a Sylvester decoupling.

    Returns (stable part with D, antistable part without D). An H-infinity controller may be
    unstable (the closed loop is what must be stable); only its stable part can be balanced and
    truncated, so the antistable part is kept whole.
    """
    s = control.ss(sys)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
    T, Z, k = sla.schur(A, output="real", sort="lhp")
    n = A.shape[0]
    if k == n:
        return s, control.ss(
            np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), np.zeros_like(D)
        )
    A11, A12, A22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # X solves A11 X - X A22 = -A12, then [[I, X], [0, I]] block-diagonalizes T
    X = sla.solve_sylvester(A11, -A22, -A12)
    M = np.eye(n)
    M[:k, k:] = X
    Mi = np.eye(n)
    Mi[:k, k:] = -X
    Bt = Mi @ Z.T @ B
    Ct = C @ Z @ M
    stable = control.ss(A11, Bt[:k], Ct[:, :k], D)
    unstable = control.ss(A22, Bt[k:], Ct[:, k:], np.zeros_like(D))
    return stable, unstable
