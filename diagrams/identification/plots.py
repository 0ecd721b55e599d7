"""Fig. 2 of the paper (MIMO FRF in all configurations, sigma_hat, fitted G_0) and the Delta_G
envelopes with their bounds (Section III-D; the design's W_Delta and the FRF-based diagnostic),
from an :class:`~design.identification.model.IdentifiedModel`.

Data functions (``*_data``) are separate from plotting functions (``*_plot``), as in
python-control; the plots use matplotlib's Agg backend and return the Figure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.identification.model import IdentifiedModel
from diagrams.identification.model import zoh_frequency_response
from diagrams.plotting import label_grid, plt


def _db(x):
    return 20.0 * np.log10(np.abs(x))


@dataclass(frozen=True)
class Fig2Data:
    """Magnitudes in dB (rad per rad/s^2) against Hz.

    Attributes
    ----------
    frequencies : ndarray (n_freq,)
        Excited lines, Hz.
    frf_db : ndarray (n_config, n_freq, n, n)
        |G_hat_i|, dB.
    sigma_db : ndarray (n_freq, n, n)
        sigma_hat of the nominal configuration, dB.
    model_frequencies : ndarray (n_grid,)
        Dense grid, Hz.
    model_db : ndarray (n_grid, n, n)
        |G_0| (ZOH-discretized at Ts like the data), dB.
    """

    frequencies: np.ndarray
    frf_db: np.ndarray
    sigma_db: np.ndarray
    model_frequencies: np.ndarray
    model_db: np.ndarray


def fig2_data(model: IdentifiedModel, n_grid: int = 600) -> Fig2Data:
    """Data of Fig. 2."""
    f = model.frequencies
    grid = np.geomspace(f[0], f[-1], n_grid)
    G0 = zoh_frequency_response(model.G0, grid, model.sample_time)
    with np.errstate(divide="ignore"):
        sigma_db = _db(np.maximum(model.sigma[0], 1e-300))
    return Fig2Data(f, _db(model.frf), sigma_db, grid, _db(G0))


def fig2_plot(data: Fig2Data):
    """2 x 2 (n x n) grid: dots for every configuration, dashed sigma_hat_0, solid G_0."""
    n = data.model_db.shape[1]
    fig, axes = plt.subplots(n, n, figsize=(4.5 * n, 3.4 * n), sharex=True, squeeze=False)
    n_config = data.frf_db.shape[0]
    colors = plt.cm.viridis(np.linspace(0, 0.9, n_config))
    for a in range(n):
        for b in range(n):
            ax = axes[a][b]
            for i in range(n_config):
                ax.semilogx(data.frequencies, data.frf_db[i, :, a, b], ".", ms=2, color=colors[i],
                            label=f"$\\hat G_{i}$" if (a, b) == (0, 0) else None)
            ax.semilogx(data.frequencies, data.sigma_db[:, a, b], "--", color="0.55", lw=1,
                        label="$\\hat\\sigma_{\\hat G_0}$" if (a, b) == (0, 0) else None)
            ax.semilogx(data.model_frequencies, data.model_db[:, a, b], "-", color="k", lw=1.2,
                        label="$G_0$" if (a, b) == (0, 0) else None)
    label_grid(axes, lambda a, b: f"$G_{{{a + 1}{b + 1}}}$: $u_{b + 1}$ to $\\theta_{a + 1}$",
               "frequency, Hz", "magnitude, dB")
    axes[0][0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class UncertaintyData:
    """The Delta_G envelopes and the bounds per element, dB (rad per rad/s^2) against Hz.

    Attributes
    ----------
    frequencies : ndarray (n_freq,)
        Excited lines.
    delta_frf_db : ndarray (n_freq, n, n)
        FRF-based Delta_G of Section III-D.
    delta_net_db : ndarray (n_freq, n, n) or None
        Noise-subtracted FRF deviation (NaN where it is 0); None for a version-1 model file.
    spread_frequencies, spread_db : ndarray or None
        Grid and parametric spread of the per-configuration grey-box models.
    model_frequencies : ndarray (n_grid,)
        Grid of the bounds.
    w_delta_db, w_delta_frf_db : ndarray (n_grid, n, n)
        |W_Delta| (the design's) and |W_Delta,FRF| (the Section III-D diagnostic).
    """

    frequencies: np.ndarray
    delta_frf_db: np.ndarray
    delta_net_db: np.ndarray | None
    spread_frequencies: np.ndarray | None
    spread_db: np.ndarray | None
    model_frequencies: np.ndarray
    w_delta_db: np.ndarray
    w_delta_frf_db: np.ndarray


def uncertainty_data(model: IdentifiedModel, n_grid: int = 600) -> UncertaintyData:
    """Delta_G (FRF, noise-subtracted, parametric spread), |W_Delta| and |W_Delta,FRF| per element."""
    f = model.frequencies
    lo, hi = f[0], f[-1]
    if model.spread_frequencies is not None:
        lo, hi = min(lo, model.spread_frequencies[0]), max(hi, model.spread_frequencies[-1])
    grid = np.geomspace(lo, hi, n_grid)
    n = model.n

    def mags(ws):
        out = np.empty((n_grid, n, n))
        for a in range(n):
            for b in range(n):
                out[:, a, b] = _db(np.asarray(ws[a][b](2j * np.pi * grid)).reshape(-1))
        return out

    net = model.delta_g_frf_noise_subtracted
    net_db = None if net is None else _db(np.where(net > 0, net, np.nan))
    spread_db = None if model.delta_g_spread is None else _db(model.delta_g_spread)
    return UncertaintyData(f, _db(model.delta_g_frf), net_db, model.spread_frequencies, spread_db, grid,
                           mags(model.w_delta), mags(model.w_delta_frf))


def uncertainty_plot(data: UncertaintyData):
    """n x n grid: the Delta_G envelopes (dots, thin line) and the bounds (lines)."""
    n = data.delta_frf_db.shape[1]
    fig, axes = plt.subplots(n, n, figsize=(4.5 * n, 3.0 * n), sharex=True, squeeze=False)
    for a in range(n):
        for b in range(n):
            ax = axes[a][b]
            ax.semilogx(data.frequencies, data.delta_frf_db[:, a, b], ".", ms=2, color="0.7",
                        label="$\\Delta_G$ FRF (III-D)")
            if data.delta_net_db is not None:
                ax.semilogx(data.frequencies, data.delta_net_db[:, a, b], ".", ms=2, color="tab:red",
                            label="FRF, noise subtracted")
            if data.spread_db is not None:
                ax.semilogx(data.spread_frequencies, data.spread_db[:, a, b], "-", lw=1, color="tab:blue",
                            label="parametric spread")
            ax.semilogx(data.model_frequencies, data.w_delta_frf_db[:, a, b], "--", lw=1, color="0.5",
                        label="$W_{\\Delta,FRF}$")
            ax.semilogx(data.model_frequencies, data.w_delta_db[:, a, b], "-", color="k", label="$W_\\Delta$")
    label_grid(axes, lambda a, b: f"element {a + 1}{b + 1}", "frequency, Hz", "magnitude, dB")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return fig
