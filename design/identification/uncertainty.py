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

That FRF-based bound is kept as a diagnostic. The W_Delta the design uses (one route for every
design, written by the identification) bounds two envelopes:

* the *parametric spread* Delta_par(omega) = max_i |G_i(j omega) - G_0(j omega)| of the grey-box
  models fitted per configuration (eqs (15)-(16)), on a dense grid beyond the excited band, fitted
  by :func:`fit_bound` (the spread floored at ``SPREAD_FLOOR`` |G_0|);
* the *noise-subtracted FRF deviation* of eq (14)'s statistics,
  Delta_FRF(omega_k) = max_i max(0, |G_0(omega_k) - G_hat_i(omega_k)| - c sigma_i(omega_k)),
  referred to the continuous plant by the zero-order hold's gain; where it exceeds the parametric
  bound, :func:`raise_bound` multiplies that bound by a stable, minimum-phase factor >= 1.

The coverage c (:func:`coverage_factor`) follows from the distribution of |G_hat - G|^2 / sigma^2
over N_e realizations, F(2, 2 (N_e - 1)): P(> c^2) = (1 + c^2 / (N_e - 1))^-(N_e - 1) is set to
``FALSE_ALARM`` per line (c = 3.07 for N_e = 6, 5.13 for N_e = 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import least_squares

from design.analysis.lti import ss_from_zpk

SPREAD_FLOOR = 1e-3  # the parametric spread is floored at this x |G_0| before fit_bound
FALSE_ALARM = 5e-3  # P(noise alone leaves Delta_FRF > 0) per configuration and line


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
    return control.tf(math.exp(x[0]) * num, den, 0)  # dt = 0: order 0, a static gain, is continuous too


def _log_mag(x, order: int, w: np.ndarray) -> np.ndarray:
    """log |W(j w)| of the parameters ``x`` of an order-``order`` bound (:func:`_tf_from_params`)."""
    return _LogMag(order, w)(x)


class _LogMag:
    """log |W(j w)| on one grid, remembering each section's term by its parameters.

    A finite-difference Jacobian moves one parameter at a time, so every other section's term is
    the one already computed at the base point: it is taken from the memo, and the sum is formed
    in the same order from the same terms, so the values are those of the plain evaluation, bit
    for bit.

    Parameters
    ----------
    order : int
        Order of the bound.
    w : ndarray
        Frequencies, rad/s.
    """

    _MEMO_SIZE = 64

    def __init__(self, order: int, w: np.ndarray):
        self.n2, self.n1 = _sections(order)
        self.shape = w.shape
        self.s = 1j * w
        self.s2 = self.s**2
        self._memo: dict = {}

    def __call__(self, x) -> np.ndarray:
        """log |W(j w)| at the parameters ``x``."""
        out = np.full(self.shape, x[0])
        i = 1
        for _ in range(self.n2):
            out += self._term(x[i:i + 4])
            i += 4
        if self.n1:
            out += self._term(x[i:i + 2])
        return out

    def _term(self, p) -> np.ndarray:
        """One section's log |numerator| - log |denominator|, memoized by its parameters."""
        key = p.tobytes()
        term = self._memo.get(key)
        if term is None:
            if len(self._memo) >= self._MEMO_SIZE:
                self._memo.clear()
            term = self._memo[key] = self._second(p) if len(p) == 4 else self._first(p)
        return term

    def _second(self, p) -> np.ndarray:
        s, s2 = self.s, self.s2
        wz, zz, wp, zp = np.exp(p)
        return np.log(np.abs(s2 + 2 * zz * wz * s + wz**2)) - np.log(np.abs(s2 + 2 * zp * wp * s + wp**2))

    def _first(self, p) -> np.ndarray:
        az, ap = np.exp(p)
        return np.log(np.abs(self.s + az)) - np.log(np.abs(self.s + ap))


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
        log_mag = _LogMag(order, w)

        def resid(x, log_mag=log_mag):
            e = log_mag(x) - log_d
            return np.where(e < 0, undershoot_weight * e, e)

        lo, hi = _bounds(order, w)
        for x0 in _initial_guesses(order, w, log_d):
            x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
            sol = least_squares(resid, x0, bounds=(lo, hi), method="trf", max_nfev=400)
            x = sol.x.copy()
            e = log_mag(x) - log_d
            x[0] += max(0.0, -float(np.min(e))) + math.log1p(margin)
            e = log_mag(x) - log_d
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


def fit_bound(f_hz, envelope, n_peaks: int | None = None) -> control.TransferFunction:
    """Stable, minimum-phase, biproper W(s) with |W(j 2 pi f)| >= envelope on the grid.

    Structure k (s + z0)/(s + p0) prod_r [(s^2 + 2 zz_r w_r s + w_r^2)/(s^2 + 2 zp_r w_r s + w_r^2)]
    (s + z2)/(s + p2): a low-frequency step, one resonant peak per local maximum of the envelope,
    a high-frequency step; fitted in log magnitude (undershoot weighted x3), then scaled up to
    bound every grid point (0.01 % margin). This is the bound of the parametric spread.

    Parameters
    ----------
    f_hz : array_like, shape (n_grid,)
        Increasing grid, Hz.
    envelope : array_like, shape (n_grid,)
        Magnitude to bound (same unit as W, here rad per rad/s^2); floored at 1e-30.
    n_peaks : int, optional
        Number of resonant sections (default 2: the most prominent local maxima above 1 Hz).

    Returns
    -------
    control.TransferFunction
        Continuous W(s).
    """
    f = np.asarray(f_hz, dtype=float)
    env = np.maximum(np.asarray(envelope, dtype=float), 1e-30)
    w = 2 * np.pi * f
    le = np.log(env)
    # local maxima (peaks) above 1 Hz, by prominence
    idx = [k for k in range(1, len(f) - 1) if le[k] >= le[k - 1] and le[k] >= le[k + 1] and f[k] > 1.0]
    idx = sorted(idx, key=lambda k: -(le[k] - np.min(le[max(0, k - 40) : k + 1])))
    idx = sorted(idx[: (2 if n_peaks is None else n_peaks)])
    wr0 = w[idx]

    def model(p):
        k, z0, p0, z2, p2 = np.exp(p[:5])
        s = 1j * w
        h = k * (s + z0) / (s + p0) * (s + z2) / (s + p2)
        for r in range(len(idx)):
            wr, zz, zp = np.exp(p[5 + 3 * r : 8 + 3 * r])
            h = h * (s**2 + 2 * zz * wr * s + wr**2) / (s**2 + 2 * zp * wr * s + wr**2)
        return h

    def resid(p):
        r = np.log(np.abs(model(p))) - le
        return np.where(r < 0, 3.0 * r, r)

    p0 = [np.log(env[-1]), np.log(w[0] * 10), np.log(w[0]), np.log(w[-1] / 3), np.log(w[len(w) // 2])]
    for wr in wr0:
        p0 += [np.log(wr), np.log(0.3), np.log(0.03)]
    lw, hw = np.log(w[0] / 10), np.log(w[-1] * 10)
    lb = [-np.inf, lw, lw, lw, lw] + [lw, np.log(1e-3), np.log(1e-3)] * len(idx)
    ub = [np.inf, hw, hw, hw, hw] + [hw, np.log(2.0), np.log(2.0)] * len(idx)
    p0 = np.clip(p0, np.array(lb) + 1e-9, np.array(ub) - 1e-9)
    sol = least_squares(resid, p0, bounds=(lb, ub), method="trf")
    p = sol.x
    scale = float(np.max(env / np.abs(model(p))))
    k, z0, p0_, z2, p2 = np.exp(p[:5])
    zeros = [-z0, -z2]
    poles = [-p0_, -p2]
    for r in range(len(idx)):
        wr, zz, zp = np.exp(p[5 + 3 * r : 8 + 3 * r])
        zeros += list(np.roots([1, 2 * zz * wr, wr**2]))
        poles += list(np.roots([1, 2 * zp * wr, wr**2]))
    return control.tf(ss_from_zpk(zeros, poles, k * scale * 1.0001))


def spread_bound(frequencies_hz, nominal, responses, floor: float = SPREAD_FLOOR):
    """Parametric spread Delta_par = max_i |G_i - G_0| and its bound W_Delta per element.

    Parameters
    ----------
    frequencies_hz : array_like, shape (n_grid,)
        Increasing grid, Hz.
    nominal : complex array_like, shape (n_grid, n, n)
        G_0(j omega) of the nominal parametric model, rad per rad/s^2.
    responses : complex array_like, shape (n_config, n_grid, n, n)
        G_i(j omega) of the per-configuration parametric models (the nominal one may be included).
    floor : float
        W bounds max(Delta_par, floor |G_0|) (keeps the fit finite where models coincide).

    Returns
    -------
    delta : ndarray, shape (n_grid, n, n)
        Delta_par (unfloored).
    w_delta : list of list of control.TransferFunction
        n x n bounds from :func:`fit_bound`.
    """
    r0 = np.asarray(nominal, dtype=complex)
    delta = additive_uncertainty(r0, responses)
    n = r0.shape[1]
    env = np.maximum(delta, floor * np.abs(r0))
    return delta, [[fit_bound(frequencies_hz, env[:, a, b]) for b in range(n)] for a in range(n)]


def coverage_factor(n_realizations: int, false_alarm: float = FALSE_ALARM) -> float:
    """c with P(|G_hat - G| > c sigma_hat) = ``false_alarm`` for noise alone, eqs (13)-(14).

    With N_e realizations of circular complex Gaussian noise, |G_hat - G|^2 / sigma_hat^2 is
    F(2, 2 (N_e - 1)) distributed, P(> c^2) = (1 + c^2 / (N_e - 1))^-(N_e - 1), hence
    c = sqrt((N_e - 1) (false_alarm^(-1 / (N_e - 1)) - 1)).

    Parameters
    ----------
    n_realizations : int
        N_e >= 2.
    false_alarm : float
        Probability per line and configuration, in (0, 1).
    """
    if isinstance(n_realizations, bool) or not isinstance(n_realizations, (int, np.integer)) \
            or n_realizations < 2:
        raise ValueError(f"n_realizations must be an integer >= 2, got {n_realizations!r}")
    if not 0 < false_alarm < 1:
        raise ValueError(f"false_alarm must be in (0, 1), got {false_alarm!r}")
    d = n_realizations - 1
    return math.sqrt(d * (false_alarm ** (-1.0 / d) - 1.0))


def noise_subtracted_deviation(G0, frfs, sigma, coverage) -> np.ndarray:
    """Delta_FRF(omega_k) = max_i max(0, |G_0(omega_k) - G_hat_i(omega_k)| - c_i sigma_i(omega_k)).

    Parameters
    ----------
    G0 : complex array_like, shape (n_freq, n, n)
        Nominal parametric model at the excited lines, discretized like the data.
    frfs : complex array_like, shape (n_config, n_freq, n, n)
        G_hat_i of eq (13), rad per rad/s^2.
    sigma : array_like, same shape as ``frfs``
        Standard deviation of the mean, eq (14).
    coverage : float or array_like, shape (n_config,)
        c (or one c per configuration, e.g. from :func:`coverage_factor`).
    """
    G0 = np.asarray(G0, dtype=complex)
    frfs = np.asarray(frfs, dtype=complex)
    sigma = np.asarray(sigma, dtype=float)
    if frfs.ndim != 4 or frfs.shape[1:] != G0.shape or sigma.shape != frfs.shape:
        raise ValueError(f"frfs and sigma must have shape (n_config, *{G0.shape}), got {frfs.shape}, "
                         f"{sigma.shape}")
    c = np.broadcast_to(np.asarray(coverage, dtype=float), (frfs.shape[0],))
    if np.any(c < 0) or not np.all(np.isfinite(c)):
        raise ValueError(f"coverage must be finite and >= 0, got {coverage!r}")
    excess = np.abs(frfs - G0[None]) - c[:, None, None, None] * sigma
    return np.max(np.maximum(excess, 0.0), axis=0)


def hold_gain(frequencies_hz, sample_time: float) -> np.ndarray:
    """|sin(omega Ts / 2) / (omega Ts / 2)|: the zero-order hold's gain at omega = 2 pi f.

    A deviation measured on the sampled plant (the FRF) is divided by it to compare it with a
    bound of the continuous plant (the aliases of a low-pass plant are neglected).
    """
    return np.abs(np.sinc(np.asarray(frequencies_hz, dtype=float) * float(sample_time)))


def raise_bound(w, grid_hz, lines_hz, delta_lines, max_order: int = 4):
    """W' >= |w| on ``grid_hz`` and >= ``delta_lines`` at ``lines_hz``; w itself if it already is.

    With r_k = delta_k / |w(j omega_k)|, max r_k <= 1 returns ``w`` unchanged. Otherwise
    W' = w M with M = :func:`fit_w_delta` of max(1, r_k) at the lines and of 1 at the grid
    points (so |M| >= 1 at every point of both, verified there): M is stable, minimum phase and
    biproper, so is W', and it exceeds |w| only where the lines need it.

    Parameters
    ----------
    w : control.TransferFunction
        Continuous bound (e.g. of the parametric spread on ``grid_hz``).
    grid_hz, lines_hz : array_like
        The bound's grid and the lines of ``delta_lines``, Hz.
    delta_lines : array_like, shape (n_lines,)
        Magnitudes to cover, >= 0 (same unit as w).
    max_order : int
        Largest order of M.

    Returns
    -------
    tf : control.TransferFunction
        W'.
    excess : float
        max_k r_k (<= 1: unchanged).
    """
    lines = np.asarray(lines_hz, dtype=float)
    d = np.asarray(delta_lines, dtype=float)
    r = d / np.abs(np.asarray(w(2j * np.pi * lines)).reshape(-1))
    excess = float(np.max(r))
    if excess <= 1.0:
        return w, excess
    union = np.unique(np.concatenate([np.asarray(grid_hz, dtype=float), lines]))
    env = np.ones(union.size)
    idx = np.searchsorted(union, lines)
    env[idx] = np.maximum(env[idx], r)
    factor = fit_w_delta(union, env, max_order=max_order)
    raised = control.tf(w * factor.tf)
    if np.any(overbound_ratio(raised, lines, np.maximum(d, 1e-300)) < 1.0 - 1e-9):
        raise ValueError("raised W_Delta fails to cover the lines")
    return raised, excess


def band_maxima(frequencies_hz, values, edges_hz=(0.0, 10.0, 30.0, math.inf)):
    """Maximum of ``values`` over the lines of each band [edge_j, edge_j+1).

    Parameters
    ----------
    frequencies_hz : array_like, shape (n_freq,)
        Lines, Hz.
    values : array_like, shape (n_freq, ...)
        E.g. a ratio per element.
    edges_hz : sequence of float
        Band edges, Hz; bands without lines are left out.

    Returns
    -------
    bands : list of (float, float)
        (first, last) line of each band, Hz.
    maxima : ndarray, shape (n_bands, ...)
    """
    f = np.asarray(frequencies_hz, dtype=float)
    v = np.asarray(values, dtype=float)
    bands, maxima = [], []
    for lo, hi in zip(edges_hz[:-1], edges_hz[1:], strict=True):
        k = (f >= lo) & (f < hi)
        if np.any(k):
            bands.append((float(f[k][0]), float(f[k][-1])))
            maxima.append(np.max(v[k], axis=0))
    return bands, np.array(maxima)
