"""Additive uncertainty Delta_G and its bound W_Delta(s) (Section III-D, Fig. 3).

Delta_G(omega_k) = max_i |G_0(omega_k) - G_hat_i(omega_k)| element by element over the
identification configurations i (the nominal one included). W_Delta,ab(s) is a continuous,
stable, minimum-phase, biproper transfer function of low order (<= 4 by default),

    W(s) = k prod_sections (s^2 + 2 zeta_z w_z s + w_z^2) / (s^2 + 2 zeta_p w_p s + w_p^2)
             [x (s + a_z) / (s + a_p) for an odd order],

with every w, zeta, a > 0 (so all poles and zeros lie in the open left half plane), fitted to
log Delta_G by an asymmetric least-squares (undershoot costs ``undershoot_weight`` times more)
and then scaled so that |W(j omega_k)| >= Delta_G(omega_k) at *every* excited line (checked).
Corner frequencies stay within [w_min / 100, 100 w_max] and dampings within [1e-3, 10].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import least_squares


def additive_uncertainty(G0, frfs) -> np.ndarray:
    """Delta_G(omega_k) = max_i |G_0(omega_k) - G_hat_i(omega_k)| per element.

    Parameters
    ----------
    G0 : complex array_like, shape (n_freq, n, n)
        Nominal model at the excited lines (the same discretization as the data).
    frfs : complex array_like, shape (n_config, n_freq, n, n)
        FRF estimates per configuration.
    """
    G0 = np.asarray(G0, dtype=complex)
    frfs = np.asarray(frfs, dtype=complex)
    if frfs.ndim != 4 or frfs.shape[1:] != G0.shape:
        raise ValueError(f"frfs must have shape (n_config, *{G0.shape}), got {frfs.shape}")
    return np.max(np.abs(frfs - G0[None]), axis=0)


def _sections(order: int):
    return order // 2, order % 2


def _tf_from_params(x, order: int) -> control.TransferFunction:
    n2, n1 = _sections(order)
    num, den = np.array([1.0]), np.array([1.0])
    i = 1
    for _ in range(n2):
        wz, zz, wp, zp = np.exp(x[i:i + 4])
        num = np.polymul(num, [1.0, 2 * zz * wz, wz**2])
        den = np.polymul(den, [1.0, 2 * zp * wp, wp**2])
        i += 4
    if n1:
        az, ap = np.exp(x[i:i + 2])
        num = np.polymul(num, [1.0, az])
        den = np.polymul(den, [1.0, ap])
    return control.tf(math.exp(x[0]) * num, den)


def _log_mag(x, order: int, w: np.ndarray) -> np.ndarray:
    n2, n1 = _sections(order)
    s = 1j * w
    out = np.full(w.shape, x[0])
    i = 1
    for _ in range(n2):
        wz, zz, wp, zp = np.exp(x[i:i + 4])
        out += np.log(np.abs(s**2 + 2 * zz * wz * s + wz**2)) - np.log(np.abs(s**2 + 2 * zp * wp * s + wp**2))
        i += 4
    if n1:
        az, ap = np.exp(x[i:i + 2])
        out += np.log(np.abs(s + az)) - np.log(np.abs(s + ap))
    return out


@dataclass(frozen=True)
class WDeltaFit:
    """A fitted bound.

    Attributes
    ----------
    tf : control.TransferFunction
        W_Delta(s), continuous.
    order : int
        Its order.
    min_ratio : float
        min_k |W(j omega_k)| / Delta_G(omega_k) (>= 1: it overbounds).
    mean_log_excess : float
        mean_k log(|W| / Delta_G), natural log (conservatism).
    """

    tf: control.TransferFunction
    order: int
    min_ratio: float
    mean_log_excess: float


def overbound_ratio(tf: control.TransferFunction, frequencies_hz, delta) -> np.ndarray:
    """|W(j omega_k)| / Delta_G(omega_k) at every line."""
    w = 2 * np.pi * np.asarray(frequencies_hz, dtype=float)
    mag = np.abs(np.asarray(tf(1j * w)).reshape(-1))
    return mag / np.asarray(delta, dtype=float)


def _initial_guesses(order: int, w: np.ndarray, log_d: np.ndarray):
    n2, n1 = _sections(order)
    lo, hi = np.log(w[0]), np.log(w[-1])
    guesses = []
    for shift in (0.0, 0.33, 0.66):
        x = [float(np.max(log_d))]
        n_freq = 2 * n2 + n1
        centers = np.exp(lo + (hi - lo) * (np.arange(n_freq) + 0.5 + shift - 0.33) / n_freq)
        c = iter(centers)
        for _ in range(n2):
            wc = next(c)
            wc2 = next(c)
            x += [math.log(wc), math.log(0.7), math.log(wc2), math.log(0.7)]
        if n1:
            wc = next(c)
            x += [math.log(wc), math.log(wc * 1.5)]
        guesses.append(np.array(x))
        if order == 0:
            break
    return guesses


def _bounds(order: int, w: np.ndarray):
    """Corner frequencies within [w_min / 100, 100 w_max] rad/s, damping within [1e-3, 10]."""
    n2, n1 = _sections(order)
    lw = (math.log(w[0] / 100.0), math.log(w[-1] * 100.0))
    lz = (math.log(1e-3), math.log(10.0))
    pairs = [(-np.inf, np.inf)] + [lw, lz, lw, lz] * n2 + [lw, lw] * n1
    lo, hi = zip(*pairs, strict=True)
    return np.array(lo), np.array(hi)


def fit_w_delta(frequencies_hz, delta, max_order: int = 4, undershoot_weight: float = 10.0,
                margin: float = 1e-3) -> WDeltaFit:
    """Fit W_Delta(s) to one element's Delta_G and scale it to overbound at every line.

    Parameters
    ----------
    frequencies_hz : array_like, shape (n_freq,)
        Excited lines, Hz.
    delta : array_like, shape (n_freq,)
        Delta_G of one element, > 0.
    max_order : int
        Largest order tried (0..max_order; the least conservative is kept).
    undershoot_weight : float
        Weight of log-residuals where |W| < Delta_G during the fit (>= 1).
    margin : float
        Relative margin of the final scaling, min |W| / Delta_G = 1 + margin.

    Raises
    ------
    ValueError
        On non-positive or non-finite Delta_G, or if the fitted bound fails the check.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    d = np.asarray(delta, dtype=float)
    if f.ndim != 1 or d.shape != f.shape or f.size < 2:
        raise ValueError(f"frequencies_hz and delta must be equal-length vectors (>= 2), "
                         f"got {f.shape}, {d.shape}")
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise ValueError("delta must be finite and > 0 at every line")
    if not isinstance(max_order, (int, np.integer)) or not 0 <= max_order <= 8:
        raise ValueError(f"max_order must be an integer in 0..8, got {max_order!r}")
    if undershoot_weight < 1:
        raise ValueError(f"undershoot_weight must be >= 1, got {undershoot_weight!r}")
    w = 2 * np.pi * f
    log_d = np.log(d)
    best = None
    for order in range(max_order + 1):
        def resid(x, order=order):
            e = _log_mag(x, order, w) - log_d
            return np.where(e < 0, undershoot_weight * e, e)

        lo, hi = _bounds(order, w)
        for x0 in _initial_guesses(order, w, log_d):
            x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
            sol = least_squares(resid, x0, bounds=(lo, hi), method="trf", max_nfev=400)
            x = sol.x.copy()
            e = _log_mag(x, order, w) - log_d
            x[0] += max(0.0, -float(np.min(e))) + math.log1p(margin)
            e = _log_mag(x, order, w) - log_d
            if not np.all(np.isfinite(e)):
                continue
            excess = float(np.mean(e))
            if best is None or excess < best[0] - 1e-9:
                best = (excess, order, x)
    excess, order, x = best
    tf = _tf_from_params(x, order)
    ratio = overbound_ratio(tf, f, d)
    if not np.all(ratio >= 1.0):
        raise ValueError(f"fitted W_Delta (order {order}) fails to overbound: min ratio {ratio.min()}")
    poles, zeros = tf.poles(), tf.zeros()
    if np.any(poles.real >= 0) or np.any(zeros.real >= 0):
        raise ValueError(f"fitted W_Delta (order {order}) is not stable and minimum phase")
    return WDeltaFit(tf, order, float(ratio.min()), excess)


def resonance_frequencies(sys: control.StateSpace, count: int, min_frequency_hz: float = 0.1) -> np.ndarray:
    """The ``count`` lowest natural frequencies (Hz) of complex pole pairs of ``sys`` above
    ``min_frequency_hz`` (the elastic modes of G(s))."""
    p = np.asarray(sys.poles())
    p = p[(p.imag > 0) & (np.abs(p) / (2 * np.pi) > min_frequency_hz)]
    wn = np.sort(np.abs(p)) / (2 * np.pi)
    if wn.size < count:
        raise ValueError(f"{sys.nstates}-state model has {wn.size} resonances above {min_frequency_hz} Hz, "
                         f"expected {count}")
    return wn[:count]
