"""Nonparametric MIMO FRF, eq (13), and its sample variance, eq (14) (Section III-A-2).

For every excited line omega_k and realization m, the n_u experiments of that realization (one
per excited joint, column b of the block = the experiment exciting joint b) give the square
blocks U^[m](omega_k) (n_u x n_u) and Y^[m](omega_k) (n_y x n_u); their spectra are the DFTs of
the kept periods averaged over those periods. Then G^[m] = Y^[m] (U^[m])^-1, the estimate is the
mean over the N_e realizations (eq (13)) and

    sigma^2 = 1 / (N_e (N_e - 1)) sum_m |G^[m] - G_hat|^2                        (14)

is the variance of that mean, element by element.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SINGULAR_CONDITION = 1e10  # a U block with a larger 2-norm condition number is treated as singular
EXCITED_RELATIVE = 1e-8  # a reference line is excited if |R_l| > this x max |R|


@dataclass(frozen=True)
class FRFEstimate:
    """Eq (13)-(14) at the excited lines.

    Attributes
    ----------
    lines : ndarray of int
        DFT lines l_k.
    frequencies : ndarray
        f_k = l_k / (N_p Ts), Hz.
    G : complex ndarray, shape (n_freq, n_y, n_u)
        G_hat(omega_k), eq (13).
    sigma : ndarray, shape (n_freq, n_y, n_u)
        Standard deviation of the mean, square root of eq (14).
    blocks : complex ndarray, shape (N_e, n_freq, n_y, n_u)
        The per-realization G^[m].
    """

    lines: np.ndarray
    frequencies: np.ndarray
    G: np.ndarray
    sigma: np.ndarray
    blocks: np.ndarray


def line_spectra(x, period_samples: int, lines, discard_periods: int = 0) -> np.ndarray:
    """DFT X[l] = sum_t x_t exp(-j 2 pi l t / N_p) at ``lines``, averaged over the kept periods.

    Parameters
    ----------
    x : array_like, shape (N, channels) or (N,)
        Samples, N a multiple of ``period_samples``.
    discard_periods : int
        Leading (transient) periods left out.

    Returns
    -------
    complex ndarray, shape (len(lines), channels)
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    N = x.shape[0]
    if N % period_samples:
        raise ValueError(f"signal length {N} is not a whole number of periods of {period_samples}")
    periods = N // period_samples
    if not 0 <= discard_periods < periods:
        raise ValueError(f"discard_periods must be in 0..{periods - 1}, got {discard_periods}")
    blocks = x[discard_periods * period_samples:].reshape(periods - discard_periods, period_samples, -1)
    X = np.fft.rfft(blocks, axis=1)[:, np.asarray(lines, dtype=int), :]
    return X.mean(axis=0)


def excited_lines(r, period_samples: int) -> np.ndarray:
    """Lines carrying energy in one period of the reference ``r`` (shape (N,) or (N, 1))."""
    R = np.abs(np.fft.rfft(np.asarray(r, dtype=float).reshape(-1)[:period_samples]))
    R[0] = 0.0
    peak = R.max()
    if peak == 0:
        raise ValueError("the reference carries no energy: no excited line")
    return np.flatnonzero(R > EXCITED_RELATIVE * peak)


def estimate_frf(U, Y, lines, frequencies) -> FRFEstimate:
    """Eqs (13)-(14) from the block spectra.

    Parameters
    ----------
    U : complex array_like, shape (N_e, n_freq, n_u, n_u)
        Input spectra; U[m, k, :, b] is the input of the experiment exciting joint b.
    Y : complex array_like, shape (N_e, n_freq, n_y, n_u)
        Output spectra, same layout.
    lines, frequencies : array_like, shape (n_freq,)
        Line indices and their frequencies (Hz), used in error messages and the result.

    Raises
    ------
    ValueError
        If a U block is singular (condition number > ``SINGULAR_CONDITION``) at a line, naming the
        line, its frequency and the realization; if fewer than two realizations are given.
    """
    U = np.asarray(U, dtype=complex)
    Y = np.asarray(Y, dtype=complex)
    lines = np.asarray(lines, dtype=int)
    frequencies = np.asarray(frequencies, dtype=float)
    if U.ndim != 4 or U.shape[2] != U.shape[3]:
        raise ValueError(f"U must have shape (N_e, n_freq, n_u, n_u), got {U.shape}")
    n_e, nf, n_u, _ = U.shape
    if Y.ndim != 4 or Y.shape[:2] != (n_e, nf) or Y.shape[3] != n_u:
        raise ValueError(f"Y must have shape ({n_e}, {nf}, n_y, {n_u}), got {Y.shape}")
    if lines.shape != (nf,) or frequencies.shape != (nf,):
        raise ValueError(f"lines and frequencies must have {nf} entries")
    if n_e < 2:
        raise ValueError(f"eq (14) needs at least 2 realizations, got N_e = {n_e}")
    cond = np.linalg.cond(U)
    bad = ~np.isfinite(cond) | (cond > SINGULAR_CONDITION)
    if np.any(bad):
        m, k = np.argwhere(bad)[0]
        raise ValueError(
            f"U block singular at line l = {lines[k]} ({frequencies[k]:.6g} Hz), realization {m}: "
            f"condition number {cond[m, k]:.3g} > {SINGULAR_CONDITION:g}; the experiments of that "
            f"realization do not excite all {n_u} inputs independently there"
        )
    # G U = Y  <=>  U^T G^T = Y^T
    G_m = np.swapaxes(np.linalg.solve(np.swapaxes(U, -1, -2), np.swapaxes(Y, -1, -2)), -1, -2)
    G = G_m.mean(axis=0)
    var = np.sum(np.abs(G_m - G) ** 2, axis=0) / (n_e * (n_e - 1))
    return FRFEstimate(lines, frequencies, G, np.sqrt(var), G_m)


def frf_from_experiments(experiments, period_samples: int, sample_time: float, n: int) -> FRFEstimate:
    """Eq (13)-(14) for one configuration from its experiments (:class:`Experiment` objects).

    Each complete realization must hold one experiment per joint. The lines are those excited
    by every experiment's reference on its excited joint.
    """
    by_real = {}
    for e in experiments:
        by_real.setdefault(e.info.realization, {})[e.info.excited_joint] = e
    reals = sorted(by_real)
    for m in reals:
        if set(by_real[m]) != set(range(n)):
            raise ValueError(f"realization {m} has experiments for joints {sorted(by_real[m])}, "
                             f"need one for each of 0..{n - 1}")
    lines = None
    for e in experiments:
        ex = excited_lines(e.r[:, e.info.excited_joint], period_samples)
        lines = ex if lines is None else np.intersect1d(lines, ex)
    if lines is None or lines.size == 0:
        raise ValueError("no line is excited in every experiment")
    nf = lines.size
    U = np.empty((len(reals), nf, n, n), dtype=complex)
    Y = np.empty((len(reals), nf, n, n), dtype=complex)
    for i, m in enumerate(reals):
        for b in range(n):
            e = by_real[m][b]
            U[i, :, :, b] = line_spectra(e.u, period_samples, lines, e.info.discard_periods)
            Y[i, :, :, b] = line_spectra(e.theta, period_samples, lines, e.info.discard_periods)
    return estimate_frf(U, Y, lines, lines / (period_samples * sample_time))
