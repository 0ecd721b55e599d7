"""Figures of the Section V Monte Carlo comparison: sigma_max envelopes (Table II), Figs 11 and 12.

Data come from :mod:`diagrams.monte_carlo.studies`; these functions only draw (matplotlib, Agg backend).
Colours follow the paper: preview H-infinity blue, inversion-based green.
"""

from __future__ import annotations

import numpy as np

from diagrams.experiments import CONTROLLER_LABELS as LABELS
from diagrams.plotting import plt, save_figure

COLOURS = {"preview_hinf": "tab:blue", "inversion_based": "tab:green"}



def plot_sensitivity_envelopes(results, path=None):
    """sigma_max(S) and sigma_max(T) over frequency: min-max envelope over sets per method."""
    results = [r for r in results if r is not None]
    f = results[0].omega / (2 * np.pi)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    for ax, (name, attrs) in zip(axes, (("S", ("sigma_s1", "sigma_s2")), ("T", ("sigma_t1", "sigma_t2"))),
                                 strict=True):
        for method, attr in zip(("inversion_based", "preview_hinf"), attrs, strict=True):
            db = 20 * np.log10(np.array([getattr(r, attr) for r in results]) + 1e-300)
            ax.fill_between(f, db.min(axis=0), db.max(axis=0), color=COLOURS[method], alpha=0.3)
            ax.semilogx(f, db.max(axis=0), color=COLOURS[method], lw=1, label=f"{LABELS[method]} (worst)")
        ax.set_title(f"sigma_max({name}) over {len(results)} uncertain sets")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("dB")
        ax.set_ylim(-60, 30)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def _overlay(outcomes, times, series, ylabel, title, xlabel, path, width):
    """All sets overlaid, one colour per method, one axis per joint."""
    outcomes = [o for o in outcomes if o is not None]
    n = series(outcomes[0], "preview_hinf").shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(width, 2.6 * n), sharex=True, squeeze=False)
    for o in outcomes:
        for method in ("inversion_based", "preview_hinf"):
            y = series(o, method)
            for i in range(n):
                axes[i, 0].plot(times(o), y[:, i], color=COLOURS[method], lw=0.6, alpha=0.6)
    for i in range(n):
        axes[i, 0].set_ylabel(ylabel.format(i + 1))
        axes[i, 0].grid(True, alpha=0.3)
    for method in ("inversion_based", "preview_hinf"):
        axes[0, 0].plot([], [], color=COLOURS[method], label=LABELS[method])
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title(title.format(len(outcomes)))
    axes[-1, 0].set_xlabel(xlabel)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_fig11(outcomes, path=None):
    """Fig. 11: motor tracking errors of experiment 1, all sets overlaid, one colour per method."""
    return _overlay(outcomes, lambda o: o.tracking_times, lambda o, m: o.tracking_error[m], "e_{} (rad)",
                    "Experiment 1, motor tracking error, {} uncertain sets", "time (s)", path, 10)


def plot_fig12(outcomes, path=None):
    """Fig. 12: measured motor positions after the 0.1 rad output step on joint 2, all sets."""
    return _overlay(outcomes, lambda o: o.step_times, lambda o, m: o.step_motor_deviation[m],
                    "theta_{} - ref (rad)", "Output step of 0.1 rad on joint 2, {} uncertain sets",
                    "time after the step (s)", path, 8)
