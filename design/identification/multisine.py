"""Odd random-phase multisines, eqs (7)-(8), and the closed-loop reference spectrum, eqs (9)-(10).

A period of N_p samples at Ts carries the lines omega_k = 2 pi l_k / (N_p Ts) with odd l_k only,
inside a band [f_min, f_max] (Section III-A-1). Amplitudes follow a target power spectrum through
A_k = 2 sqrt(Phi(omega_k) / N_p) (eq (8)); phases are uniform on [0, 2 pi) from a seeded
generator. The DFT of one period, X[l] = sum_t x_t exp(-j 2 pi l t / N_p), then has
|X[l_k]| = N_p A_k / 2 = sqrt(N_p Phi(omega_k)) at the excited lines and 0 elsewhere.

In the identification loop of this package the reference r is a motor-angle offset and the PD acts
on the error, u = F_ident (r - theta), so the transfer from r to u is S_G F_ident with
S_G = (1 + F_ident G)^-1. Eq (10) (the paper's r enters at the input, u = -F_ident y + r) becomes
Phi_r = Phi_u / |S_G F_ident|^2 for a position reference; both placements are offered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _positive(name, value):
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def odd_lines(period_samples: int, sample_time: float, f_min: float, f_max: float) -> np.ndarray:
    """Odd DFT line indices l with f_min <= l / (N_p Ts) <= f_max, below Nyquist (eq (7)).

    Parameters
    ----------
    period_samples : int
        N_p, even, >= 4.
    sample_time : float
        Ts, s.
    f_min, f_max : float
        Band edges, Hz, 0 < f_min < f_max < 1 / (2 Ts).

    Returns
    -------
    ndarray of int
        The excited lines l_k (frequencies l_k / (N_p Ts) Hz).
    """
    if not isinstance(period_samples, (int, np.integer)) or period_samples < 4 or period_samples % 2:
        raise ValueError(f"period_samples must be an even integer >= 4, got {period_samples!r}")
    ts = _positive("sample_time", sample_time)
    f_min = _positive("f_min", f_min)
    f_max = _positive("f_max", f_max)
    nyquist = 0.5 / ts
    if not f_min < f_max < nyquist:
        raise ValueError(f"need 0 < f_min < f_max < Nyquist = {nyquist} Hz, got f_min={f_min}, f_max={f_max}")
    df = 1.0 / (period_samples * ts)
    lo = math.ceil(f_min / df - 1e-9)
    hi = min(math.floor(f_max / df + 1e-9), period_samples // 2 - 1)
    lines = np.arange(lo, hi + 1)
    lines = lines[lines % 2 == 1]
    if lines.size == 0:
        raise ValueError(f"no odd line in [{f_min}, {f_max}] Hz with resolution {df} Hz")
    return lines


def amplitudes_from_spectrum(phi, period_samples: int) -> np.ndarray:
    """Eq (8): A_k = 2 sqrt(Phi(omega_k) / N_p) (Phi >= 0, in signal units^2 per line)."""
    phi = np.asarray(phi, dtype=float)
    if np.any(~np.isfinite(phi)) or np.any(phi < 0):
        raise ValueError("power spectrum phi must be finite and >= 0 at every line")
    return 2.0 * np.sqrt(phi / period_samples)


def random_phases(n_lines: int, seed) -> np.ndarray:
    """Phases phi_k uniform on [0, 2 pi) from ``numpy.random.default_rng(seed)``."""
    return np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, size=int(n_lines))


def crest_factor(x) -> float:
    """max |x| / rms(x) of a signal (per column the largest is returned for a 2-D array)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        raise ValueError("crest_factor of an empty signal")
    x = x.reshape(x.shape[0], -1)
    rms = np.sqrt(np.mean(x**2, axis=0))
    if np.any(rms == 0):
        raise ValueError("crest_factor of a zero signal is undefined")
    return float(np.max(np.max(np.abs(x), axis=0) / rms))


@dataclass(frozen=True)
class Multisine:
    """One realization of a random-phase multisine, eq (7).

    Attributes
    ----------
    period_samples : int
        N_p.
    sample_time : float
        Ts, s.
    lines : ndarray of int
        Excited DFT lines l_k.
    amplitudes : ndarray
        A_k (signal units).
    phases : ndarray
        phi_k, rad.
    """

    period_samples: int
    sample_time: float
    lines: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray

    def __post_init__(self):
        lines = np.asarray(self.lines, dtype=int)
        a = np.asarray(self.amplitudes, dtype=float)
        ph = np.asarray(self.phases, dtype=float)
        if not (lines.shape == a.shape == ph.shape) or lines.ndim != 1:
            raise ValueError(f"lines, amplitudes, phases must be equal-length vectors, got "
                             f"{lines.shape}, {a.shape}, {ph.shape}")
        if np.any(lines <= 0) or np.any(lines >= self.period_samples // 2):
            raise ValueError(f"lines must lie in 1..{self.period_samples // 2 - 1}")
        object.__setattr__(self, "lines", lines)
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "phases", ph)

    @property
    def frequencies(self) -> np.ndarray:
        """Excited frequencies f_k = l_k / (N_p Ts), Hz."""
        return self.lines / (self.period_samples * self.sample_time)

    def period(self) -> np.ndarray:
        """One period x_t = sum_k A_k cos(omega_k t Ts + phi_k), t = 0 .. N_p - 1 (eq (7))."""
        X = np.zeros(self.period_samples, dtype=complex)
        X[self.lines] = self.period_samples * self.amplitudes * np.exp(1j * self.phases)
        return np.fft.ifft(X).real

    def signal(self, n_periods: int) -> np.ndarray:
        """``n_periods`` periods back to back."""
        if not isinstance(n_periods, (int, np.integer)) or n_periods < 1:
            raise ValueError(f"n_periods must be an integer >= 1, got {n_periods!r}")
        return np.tile(self.period(), int(n_periods))


def odd_random_phase_multisine(period_samples: int, sample_time: float, f_min: float, f_max: float,
                               spectrum, seed) -> Multisine:
    """Design one realization: odd lines in the band, amplitudes from ``spectrum`` (eq (8)).

    Parameters
    ----------
    spectrum : callable or float
        Phi(f) at the excited frequencies f (Hz), signal units^2; a float means a flat spectrum.
    seed : int or numpy SeedSequence
        Seed of the phase generator.
    """
    lines = odd_lines(period_samples, sample_time, f_min, f_max)
    f = lines / (period_samples * sample_time)
    phi = np.full(f.shape, float(spectrum)) if np.isscalar(spectrum) else np.asarray(spectrum(f), dtype=float)
    if phi.shape != f.shape:
        raise ValueError(f"spectrum must return one value per line ({f.size}), got shape {phi.shape}")
    return Multisine(period_samples, float(sample_time), lines,
                     amplitudes_from_spectrum(phi, period_samples), random_phases(lines.size, seed))


# ----- reference spectrum design, eqs (9)-(10) ----------------------------------------------------

@dataclass(frozen=True)
class TwoMassModel:
    """G_ident(s) of Section III-C-2, rad per rad/s^2:

        G_ident(s) = w_r^2 / w_a^2 (s^2 + 2 xi w_a s + w_a^2) / (s^2 (s^2 + 2 xi w_r s + w_r^2))

    Parameters: antiresonance ``f_a`` and resonance ``f_r`` (Hz, f_a < f_r), damping ``xi`` (> 0).
    """

    f_a: float
    f_r: float
    xi: float = 0.05

    def __post_init__(self):
        for name in ("f_a", "f_r", "xi"):
            _positive(name, getattr(self, name))
        if not self.f_a < self.f_r:
            raise ValueError(f"need f_a < f_r, got f_a={self.f_a}, f_r={self.f_r} Hz")

    def __call__(self, s):
        """Evaluate at complex s (rad/s)."""
        s = np.asarray(s, dtype=complex)
        wa, wr, xi = 2 * math.pi * self.f_a, 2 * math.pi * self.f_r, self.xi
        return wr**2 / wa**2 * (s**2 + 2 * xi * wa * s + wa**2) / (s**2 * (s**2 + 2 * xi * wr * s + wr**2))


def pd_response(kp: float, kd: float, s):
    """F_ident(s) = K_p + K_d s."""
    return kp + kd * np.asarray(s, dtype=complex)


def reference_spectrum(phi_u, frequencies, g_ident, kp: float, kd: float,
                       reference_at: str = "position") -> np.ndarray:
    """Reference spectrum Phi_r giving the input spectrum Phi_u in closed loop, eqs (9)-(10).

    Parameters
    ----------
    phi_u : array_like
        Target input spectrum at ``frequencies`` (rad/s^2)^2.
    frequencies : array_like
        Hz.
    g_ident : callable
        Prior model G_ident(s) (e.g. :class:`TwoMassModel`).
    kp, kd : float
        PD gains of F_ident(s) = K_p + K_d s (1/s^2, 1/s).
    reference_at : {"position", "input"}
        "input": the paper's u = -F y + r, Phi_r = Phi_u / |S_G|^2 (eq (10)). "position": the
        reference is a motor-angle offset, u = F (r - y), Phi_r = Phi_u / |S_G F|^2.

    Returns
    -------
    ndarray
        Phi_r (rad^2 for "position", (rad/s^2)^2 for "input").
    """
    if reference_at not in ("position", "input"):
        raise ValueError(f"reference_at must be 'position' or 'input', got {reference_at!r}")
    s = 2j * math.pi * np.asarray(frequencies, dtype=float)
    F = pd_response(kp, kd, s)
    S = 1.0 / (1.0 + F * g_ident(s))
    gain = S * F if reference_at == "position" else S
    return np.asarray(phi_u, dtype=float) / np.abs(gain) ** 2
