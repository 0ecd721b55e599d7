"""The parametric model of the grey-box fit: Sigma linearized and discretized with ZOH (Section III-B).

``model(p_flex, q0)`` returns the frequency response at the excited lines of the compensated arm's
transfer matrix G(s) (Drake ``Linearize`` of Sigma, eq (5)) at configuration q0, discretized with
a zero-order hold at Ts (the paper's "discretized parametric model"): G_d(z) = C (zI - A_d)^-1 B_d
+ D with z = exp(j omega_k Ts). p_flex = [K (n), F_v (n), F_vm (n)] replaces the elastic
parameters of the fixed rigid model; the compensator uses the rigid model as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from diagrams.loops.compensated_arm import linearize_compensated_arm
from systems.arm_parameters import ArmParameters


def elastic_vector(p: ArmParameters) -> np.ndarray:
    """[K, F_v, F_vm] of an ArmParameters (length 3n; N m/rad, N m s/rad): the parameter vector of
    the grey-box fit (:class:`design.identification.greybox.GreyBoxFit`), inverse of :func:`with_flexible`."""
    return np.concatenate([p.stiffness, p.link_friction, p.motor_friction])


def with_flexible(rigid: ArmParameters, p_flex) -> ArmParameters:
    """``rigid`` with K, F_v, F_vm replaced by p_flex = [K, F_v, F_vm] (N m/rad, N m s/rad), flat
    (3n,) or stacked (3, n)."""
    n = rigid.n
    p = np.asarray(p_flex, dtype=float).reshape(-1)
    if p.shape != (3 * n,) or not np.all(np.isfinite(p)):
        raise ValueError(f"p_flex must be 3n = {3 * n} finite values [K, F_v, F_vm], got {p_flex!r}")
    return rigid.replace(stiffness=tuple(p[:n]), link_friction=tuple(p[n:2 * n]),
                         motor_friction=tuple(p[2 * n:]))


def zoh_frequency_response(sys: control.StateSpace, frequencies_hz, sample_time: float) -> np.ndarray:
    """ZOH discretization of a continuous state-space model evaluated at e^{j omega Ts}.

    Returns
    -------
    complex ndarray, shape (n_freq, n_y, n_u)
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx], M[:nx, nx:] = A, B
    E = scipy.linalg.expm(M * sample_time)
    Ad, Bd = E[:nx, :nx], E[:nx, nx:]
    z = np.exp(2j * np.pi * np.asarray(frequencies_hz, dtype=float) * sample_time)
    X = np.linalg.solve(z[:, None, None] * np.eye(nx) - Ad, np.broadcast_to(Bd, (z.size, nx, nu)))
    return C @ X + D


@dataclass(frozen=True)
class CompensatedArmModel:
    """Model callable ``model(p_flex, q0) -> (n_freq, n, n)`` for
    :func:`design.identification.greybox.fit_flexible`.

    Parameters
    ----------
    rigid : ArmParameters
        The arm whose rigid part is held fixed (its K, F_v, F_vm are only the starting point).
    frequencies_hz : array_like
        Excited lines, Hz.
    sample_time : float
        Ts of the zero-order hold, s.
    estimate : ArmParameters, optional
        The compensator's rigid model (defaults to the rigid model with p_flex).
    """

    rigid: ArmParameters
    frequencies_hz: np.ndarray
    sample_time: float
    estimate: ArmParameters | None = None

    def continuous(self, p_flex, q0) -> control.StateSpace:
        """G(s) of eq (5) at q0 with the elastic parameters p_flex (continuous, not discretized)."""
        return linearize_compensated_arm(with_flexible(self.rigid, p_flex), q0, self.estimate)

    def __call__(self, p_flex, q0) -> np.ndarray:
        return zoh_frequency_response(self.continuous(p_flex, q0), self.frequencies_hz, self.sample_time)
