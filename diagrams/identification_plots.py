"""Fig. 2 of the paper (MIMO FRF in all configurations, sigma_hat, fitted G_0) and Delta_G with
W_Delta (Section III-D), from an :class:`~design.identified_model.IdentifiedModel`.

Data functions (``*_data``) are separate from plotting functions (``*_plot``), as in
python-control; the plots use matplotlib's Agg backend and return the Figure.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from design.identified_model import IdentifiedModel  # noqa: E402
from diagrams.identification_model import zoh_frequency_response  # noqa: E402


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
            ax.set_title(f"$G_{{{a + 1}{b + 1}}}$: $u_{b + 1}$ to $\\theta_{a + 1}$")
            ax.grid(True, which="both", alpha=0.3)
            if b == 0:
                ax.set_ylabel("magnitude, dB")
            if a == n - 1:
                ax.set_xlabel("frequency, Hz")
    axes[0][0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class UncertaintyData:
    """Delta_G at the lines and |W_Delta| on a dense grid, dB."""

    frequencies: np.ndarray
    delta_db: np.ndarray
    model_frequencies: np.ndarray
    w_delta_db: np.ndarray


def uncertainty_data(model: IdentifiedModel, n_grid: int = 600) -> UncertaintyData:
    """Delta_G(omega_k) and |W_Delta(j omega)| per element."""
    f = model.frequencies
    grid = np.geomspace(f[0], f[-1], n_grid)
    n = model.n
    w = np.empty((n_grid, n, n))
    for a in range(n):
        for b in range(n):
            w[:, a, b] = _db(np.asarray(model.w_delta[a][b](2j * np.pi * grid)).reshape(-1))
    return UncertaintyData(f, _db(model.delta_g), grid, w)


def uncertainty_plot(data: UncertaintyData):
    """n x n grid of Delta_G (dots) and the fitted W_Delta (line)."""
    n = data.delta_db.shape[1]
    fig, axes = plt.subplots(n, n, figsize=(4.5 * n, 3.0 * n), sharex=True, squeeze=False)
    for a in range(n):
        for b in range(n):
            ax = axes[a][b]
            ax.semilogx(data.frequencies, data.delta_db[:, a, b], ".", ms=2, color="tab:red",
                        label="$\\Delta_G$")
            ax.semilogx(data.model_frequencies, data.w_delta_db[:, a, b], "-", color="k", label="$W_\\Delta$")
            ax.set_title(f"element {a + 1}{b + 1}")
            ax.grid(True, which="both", alpha=0.3)
            if a == n - 1:
                ax.set_xlabel("frequency, Hz")
            if b == 0:
                ax.set_ylabel("magnitude, dB")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    return fig
