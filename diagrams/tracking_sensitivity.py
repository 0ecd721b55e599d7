"""Each loop's sensitivity at experiment 1's frequencies: what sets the payload's tracking error.

A payload or a parameter set the controllers do not know is a model error only the feedback
sees: with a feedforward that inverts the nominal model, the error is e = S (G_0 - G_p) G_0^-1
theta_ref to first order (docs/design.md, "Payload tracking goal"), the same form for both
controllers of Section V. So the ratio of the two loops' errors with a payload follows the ratio
of their sensitivities at the reference's frequencies. This module measures those, per joint,
on the nominal MIMO loops at the nominal configuration q_0:

- preview H-infinity: S = (I + G_0 K)^-1, G_0 the ZOH of the nominal compensated arm (u in
  rad/s^2 to theta in rad), K = diag(H_fb,j) plus the cross feedback if any;
- inversion-based: S' = (I + G' R)^-1, G' the ZOH of the nominal arm alone (Sigma': motor torque
  in N m to theta in rad) linearized at q_0, R = diag(R_j) the PID of Section V-A
  (:mod:`diagrams.pid_tuning`).

Only |S_jj| is reported (the diagonal: joint j's own error from its own model error); the ratio
preview / inversion-based above 1 says the inversion-based loop has more loop gain there.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.analysis.lti import freqresp


@dataclass(frozen=True)
class TrackingSensitivity:
    """|S_jj| of both nominal loops at ``frequencies_hz``.

    Attributes
    ----------
    frequencies_hz : tuple of float
        The frequencies, Hz.
    preview, inversion : numpy.ndarray
        (len(frequencies_hz), n) |S_jj| of the preview loop's feedback and of the PID loop.
    """

    frequencies_hz: tuple
    preview: np.ndarray
    inversion: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """preview / inversion per frequency and joint (above 1: the PID's loop gain is higher)."""
        return self.preview / self.inversion


def _frequencies(values, name: str) -> tuple:
    """``values`` as a non-empty tuple of finite frequencies > 0 (Hz); ValueError naming ``name``."""
    f = np.atleast_1d(np.asarray(values, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or not np.all(f > 0):
        raise ValueError(f"{name} must be one or more finite frequencies > 0 Hz, got {values!r}")
    return tuple(float(x) for x in f)


def _diagonal_sensitivity(g: np.ndarray, k: np.ndarray) -> np.ndarray:
    """|diag((I + G K)^-1)| from responses (ny, nu, n_freq) of G and K: (n_freq, n)."""
    g, k = np.moveaxis(g, 2, 0), np.moveaxis(k, 2, 0)
    n = g.shape[1]
    s = np.linalg.inv(np.eye(n)[None] + g @ k)
    return np.abs(np.diagonal(s, axis1=1, axis2=2))


def tracking_sensitivity(law, g0: control.StateSpace, pid, estimate, frequencies_hz,
                         q0=None) -> TrackingSensitivity:
    """|S_jj| of the preview loop and of the inversion-based loop (module docstring).

    Parameters
    ----------
    law : design.control.law.PreviewLaw
        The preview controller (its feedback and cross feedback are used).
    g0 : control.StateSpace
        Continuous n x n nominal G_0(s) of the compensated arm (the identified model's ``G0``).
    pid : diagrams.pid_tuning.PidDesign
        The inversion-based controller's R, at the same sample time as ``law``.
    estimate : systems.arm_parameters.ArmParameters
        The nominal arm G' is linearized from.
    frequencies_hz : float or sequence of float
        Where to evaluate, Hz (below the Nyquist frequency).
    q0 : sequence of float, optional
        The configuration of G', rad; default the law's nominal configuration, else zeros.
    """
    from design.control.discretize import zoh
    from diagrams.pid_tuning import torque_to_motor_angle

    f = _frequencies(frequencies_hz, "frequencies_hz")
    ts = law.sample_time
    if abs(pid.sample_time - ts) > 1e-12 * ts:
        raise ValueError(f"pid.sample_time {pid.sample_time} s differs from the law's {ts} s")
    if max(f) >= 0.5 / ts:
        raise ValueError(f"frequencies_hz must be below the Nyquist frequency {0.5 / ts:g} Hz, "
                         f"got {max(f):g}")
    n = len(law.feedback)
    if g0.ninputs != n or g0.noutputs != n or g0.isdtime(strict=True):
        raise ValueError(f"g0 must be a continuous {n}x{n} system, got {g0.noutputs}x{g0.ninputs}, "
                         f"dt={g0.dt}")
    if q0 is None:
        q0 = law.nominal_configuration or (0.0,) * n
    w = 2 * np.pi * np.asarray(f)
    k = freqresp(control.append(*law.feedback), w)
    if law.cross_feedback is not None:
        k = k + freqresp(law.cross_feedback, w)
    r = np.zeros((n, n, w.size), dtype=complex)
    for j, gains in enumerate(pid.gains):
        r[j, j] = gains.frequency_response(w, ts)
    g_prime = control.c2d(torque_to_motor_angle(estimate, q0), ts, method="zoh")
    preview = _diagonal_sensitivity(freqresp(zoh(control.ss(g0), ts), w), k)
    inversion = _diagonal_sensitivity(freqresp(g_prime, w), r)
    return TrackingSensitivity(f, preview, inversion)
