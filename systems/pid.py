"""The PID R(s) of the inversion-based controller (Fig. 10, Section V-A), discretized by Tustin.

    R(s) = k_p + k_i / s + k_d s / (t_f s + 1)

(the classical PD plus the integral action Section V-A adds "to allow fair comparisons with
H_fb"; the derivative is filtered with time constant t_f so that R is proper). Input: motor error
theta_d - theta (rad); output: torque (N m), as Fig. 10's R drives the arm directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from systems.discrete_lti import check_period


@dataclass(frozen=True)
class PidGains:
    """Gains of one joint's R(s).

    Parameters
    ----------
    kp : float
        Proportional gain, N m/rad (> 0).
    ki : float
        Integral gain, N m/(rad s) (>= 0).
    kd : float
        Derivative gain, N m s/rad (>= 0).
    tf : float
        Derivative filter time constant, s (> 0).
    """

    kp: float
    ki: float
    kd: float
    tf: float

    def __post_init__(self):
        for name, low, strict in (("kp", 0.0, True), ("ki", 0.0, False), ("kd", 0.0, False),
                                  ("tf", 0.0, True)):
            v = getattr(self, name)
            try:
                v = float(v)
            except (TypeError, ValueError) as err:
                raise TypeError(f"PidGains.{name} must be a number, got {v!r}") from err
            if not math.isfinite(v) or (v <= low if strict else v < low):
                op = ">" if strict else ">="
                raise ValueError(f"PidGains.{name} must be finite and {op} {low}, got {v}")
            object.__setattr__(self, name, v)

    def continuous(self):
        """(A, B, C, D) of R(s): states [integral of e, derivative filter]."""
        kp, ki, kd, tf = self.kp, self.ki, self.kd, self.tf
        A = np.array([[0.0, 0.0], [0.0, -1.0 / tf]])
        B = np.array([[1.0], [1.0 / tf]])
        C = np.array([[ki, -kd / tf]])
        D = np.array([[kp + kd / tf]])
        return A, B, C, D

    def discrete(self, sample_time: float):
        """(A, B, C, D) of R(z), the bilinear (Tustin) transform of R(s) at ``sample_time`` s."""
        check_period("sample_time", sample_time)
        A, B, C, D, _ = scipy.signal.cont2discrete(self.continuous(), sample_time, method="bilinear")
        return A, B, C, D

    def frequency_response(self, omega, sample_time: float):
        """R(e^{j omega Ts}) on the angular frequencies ``omega`` (rad/s): R(s) at the Tustin
        image s = (2 / Ts) (z - 1) / (z + 1), which is exactly the response of :meth:`discrete`."""
        z = np.exp(1j * np.asarray(omega, dtype=float) * sample_time)
        s = (2.0 / sample_time) * (z - 1.0) / (z + 1.0)
        return self.kp + self.ki / s + self.kd * s / (self.tf * s + 1.0)
