"""Nominal linear tracking errors of the sampled loop, and the Na trade-off.

Sinusoidal steady state at the sampling instants is exact from frequency responses at
z = e^{j w Ts}: for the preview law u = H_fb (z^-Na theta_ahead - theta) + H_ff theta_ahead, the
error e = z^-Na theta_ahead - theta has amplitude |S_y (z^-Na - G_d H_ff)| A (eq (29) sampled),
where G_d is the ZOH-discretized G~_0i. Comparisons:

- feedback alone: H_ff = 0 and theta_ref = theta_d, amplitude |S_y| A;
- plain ZOH inverse-model feedforward: u_ff[k] = (G~_0i^-1 theta_d)(k Ts) held over the sample
  (the continuous inverse model sampled, no preview), amplitude |S_y (1 - G_d(e^{jwTs})/G~(jw))| A.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.analysis.lti import freqresp

EXPERIMENT_1 = ((1.0, 0.2), (0.05, 2.0))
"""Experiment-1 reference components (amplitude rad, frequency Hz) used for the nominal tracking targets:
a high-amplitude low-frequency and a low-amplitude higher-frequency motor sinusoid."""

TARGET_ERRORS = (1e-4, 5e-5)
"""Targets of the steady-state error amplitude (rad) for the two components, Na = 7."""


@dataclass(frozen=True)
class TrackingErrors:
    """Steady-state error amplitudes (rad) per reference component: preview, feedback, ZOH inverse."""

    components: tuple
    preview: tuple
    feedback_only: tuple
    zoh_inverse: tuple

    def to_dict(self) -> dict:
        return {
            "components": [list(c) for c in self.components],
            "preview": list(self.preview),
            "feedback_only": list(self.feedback_only),
            "zoh_inverse": list(self.zoh_inverse),
        }


def _at(sys, f_hz):
    return complex(freqresp(sys, [2 * np.pi * f_hz])[0, 0, 0])


def preview_error(Gd, h_fb, h_ff, anticipation: int, f_hz: float, amplitude: float = 1.0) -> float:
    """|S_y (z^-Na - G_d H_ff)| A at f (rad); ``h_ff`` may be None (feedback alone, no delay)."""
    ts = float(Gd.dt)
    z = np.exp(2j * np.pi * f_hz * ts)
    g = _at(Gd, f_hz)
    s = 1 / (1 + g * _at(h_fb, f_hz))
    if h_ff is None:
        return float(abs(s) * amplitude)
    return float(abs(s * (z ** (-anticipation) - g * _at(h_ff, f_hz))) * amplitude)


def zoh_inverse_error(Gd, h_fb, G_cont, f_hz: float, amplitude: float = 1.0) -> float:
    """Error amplitude with the sampled continuous inverse model as feedforward (rad)."""
    g = _at(Gd, f_hz)
    s = 1 / (1 + g * _at(h_fb, f_hz))
    return float(abs(s * (1 - g / _at(G_cont, f_hz))) * amplitude)


def tracking_errors(Gd, h_fb, h_ff, anticipation: int, G_cont, components=EXPERIMENT_1) -> TrackingErrors:
    """All three error amplitudes for each (amplitude, frequency) component."""
    pv = tuple(preview_error(Gd, h_fb, h_ff, anticipation, f, a) for a, f in components)
    fb = tuple(preview_error(Gd, h_fb, None, 0, f, a) for a, f in components)
    zi = tuple(zoh_inverse_error(Gd, h_fb, G_cont, f, a) for a, f in components)
    return TrackingErrors(tuple(tuple(c) for c in components), pv, fb, zi)


def coupled_errors(Gd, law, components=EXPERIMENT_1) -> tuple:
    """Per component (A, f), the steady-state error amplitude of every joint (rad) when every
    joint's theta_ahead is A sin(2 pi f t) at once, on the n x n sampled plant ``Gd``:
    |S_y (z^-Na I - G_d H_ff) A 1| (eq (29) sampled) with S_y = (I + G_d H_fb)^-1 and H_fb, H_ff
    of ``law`` (a :class:`design.control.law.PreviewLaw`; H_ff diagonal or n x n).

    The per-joint :func:`tracking_errors` use G~_0i alone; these include the coupling of G.
    """
    ts, n = law.sample_time, law.n
    hfb, hff = law.feedback_system(), law.feedforward_system()
    out = []
    for a, f in components:
        w = [2 * np.pi * f]
        z = np.exp(1j * w[0] * ts)
        g = freqresp(Gd, w)[:, :, 0]
        S = np.linalg.inv(np.eye(n) + g @ freqresp(hfb, w)[:, :, 0])
        e = S @ (z ** (-law.anticipation_samples) * np.eye(n) - g @ freqresp(hff, w)[:, :, 0]) @ np.full(n, a)
        out.append(tuple(float(v) for v in np.abs(e)))
    return tuple(out)
