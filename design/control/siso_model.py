"""The continuous SISO approximation G~_0i(s) of a diagonal element of G_0 (Section IV-A).

G_0,ii has the structure of eq (6): near-zero rigid poles (two slow poles and a slow zero that,
together, act as one integrator above ~0.05 rad/s), the motor-friction pole, and one
resonance/antiresonance pair per elastic mode, some of them almost cancelled. G~_0i keeps

- one exact integrator in place of the slow cluster (poles and zeros with |.| < ``slow_limit``;
  their count must differ by exactly one),
- every other pole and zero, except pole-zero pairs closer than ``cancel_tolerance`` (relative),
  which are dropped in pairs (e.g. the second mode, invisible in G_0,11),

with the leading (high-frequency) coefficient of G_0,ii, rescaled so that the low-frequency gain
(0.05-2 Hz) matches G_0,ii in the least-squares log sense: the tracking error of the preview
design scales with the accuracy of that gain. The order is ``len(poles)`` (4 for joint 1 and 7
for joint 2 of the default arm).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.analysis.lti import freqresp, ss_from_zpk


@dataclass(frozen=True)
class SisoModel:
    """G~_0i(s) = gain prod(s - zeros) / (s prod(s - poles[1:])) with poles[0] = 0 (rad/s).

    Attributes
    ----------
    joint : int
    zeros, poles : ndarray
        Kept zeros and poles, rad/s; ``poles[0]`` is the exact integrator.
    gain : float
        Leading coefficient.
    dropped_pairs : list of (pole, zero)
        Cancelled pairs.
    max_relative_error : float
        max |G~ - G_ii| / |G_ii| over 0.05-50 Hz.
    """

    joint: int
    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    dropped_pairs: list
    max_relative_error: float

    @property
    def order(self) -> int:
        """Number of states of G~_0i."""
        return len(self.poles)

    def system(self, integrator_shift: float = 0.0) -> control.StateSpace:
        """G~_0i as a section-cascade state space; the integrator 1/s becomes 1/(s + shift)."""
        if integrator_shift < 0:
            raise ValueError(f"integrator_shift must be >= 0 rad/s, got {integrator_shift}")
        poles = np.array(self.poles, dtype=complex)
        poles[0] = -integrator_shift
        return ss_from_zpk(self.zeros, poles, self.gain)


def siso_approximation(
    G0,
    joint: int,
    slow_limit: float = 0.1,
    cancel_tolerance: float = 0.01,
) -> SisoModel:
    """Build G~_0i from the diagonal element ``joint`` of the continuous n x n ``G0``.

    Parameters
    ----------
    G0 : control.StateSpace
        Nominal continuous model (u in rad/s^2 to theta in rad).
    joint : int
        Index i of the diagonal element.
    slow_limit : float
        Poles/zeros with modulus below this (rad/s) form the rigid cluster replaced by 1/s.
    cancel_tolerance : float
        A pole and a zero with |p - z| < cancel_tolerance |p| are dropped together.

    Raises
    ------
    ValueError
        If the slow cluster is not one net integrator, or if G0 is not continuous/square.
    """
    G0 = control.ss(G0)
    if G0.isdtime(strict=True):
        raise ValueError("G0 must be continuous-time")
    n = G0.ninputs
    if G0.noutputs != n or not (0 <= joint < n):
        raise ValueError(f"joint must be in [0, {n}) of a square G0, got {joint}")
    g = control.ss(G0.A, G0.B[:, [joint]], G0.C[[joint], :], G0.D[[joint], :][:, [joint]])
    if np.any(g.D != 0):
        raise ValueError("G0 must be strictly proper (rad/s^2 to rad)")
    poles = np.linalg.eigvals(g.A)
    zeros = np.atleast_1d(control.zeros(g))
    zeros = zeros[np.isfinite(zeros)]
    # leading coefficient: first nonzero Markov parameter C A^(r-1) B
    rel = len(poles) - len(zeros)
    lead = float((g.C @ np.linalg.matrix_power(g.A, rel - 1) @ g.B)[0, 0])
    slow_p = poles[np.abs(poles) < slow_limit]
    slow_z = zeros[np.abs(zeros) < slow_limit]
    if len(slow_p) - len(slow_z) != 1:
        raise ValueError(
            f"joint {joint + 1}: {len(slow_p)} poles and {len(slow_z)} zeros below "
            f"slow_limit={slow_limit} rad/s; "
            "expected one net (rigid-body) integrator"
        )
    fast_p = list(poles[np.abs(poles) >= slow_limit])
    fast_z = list(zeros[np.abs(zeros) >= slow_limit])
    dropped = []
    for z in sorted(fast_z, key=abs):
        if not fast_p:
            break
        k = int(np.argmin([abs(p - z) for p in fast_p]))
        p = fast_p[k]
        if abs(p - z) < cancel_tolerance * abs(p) and (abs(z.imag) > 0) == (abs(p.imag) > 0):
            dropped.append((complex(p), complex(z)))
            fast_p.pop(k)
            fast_z.remove(z)
    kept_p = np.concatenate([[0.0], np.array(fast_p, dtype=complex)])
    kept_z = np.array(fast_z, dtype=complex)
    model = SisoModel(joint, kept_z, kept_p, lead, dropped, np.nan)
    f = np.logspace(np.log10(0.05), np.log10(2.0), 40)
    ratio = freqresp(model.system(), 2 * np.pi * f)[0, 0] / freqresp(g, 2 * np.pi * f)[0, 0]
    gain = lead / float(np.exp(np.mean(np.log(np.abs(ratio)))))
    model = SisoModel(joint, kept_z, kept_p, gain, dropped, np.nan)
    fb = np.logspace(np.log10(0.05), np.log10(50.0), 400)
    ref = freqresp(g, 2 * np.pi * fb)[0, 0]
    err = np.abs(freqresp(model.system(), 2 * np.pi * fb)[0, 0] - ref) / np.abs(ref)
    return SisoModel(joint, kept_z, kept_p, gain, dropped, float(err.max()))
