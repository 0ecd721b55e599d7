"""Figures of the experiments (Figs 7-9 and 12 of the paper), from the result dataclasses of
:mod:`diagrams.experiments`. Matplotlib with the Agg backend; each function returns the figure
and, given ``path``, saves it as PNG."""

from __future__ import annotations

from diagrams.experiments import CONTROLLER_LABELS as LABELS
from diagrams.plotting import plt, save_figure
from diagrams.scenario import Experiments


def plot_motor_references(result, path=None):
    """Fig. 7: the motor references theta_d of experiment 1 (j1 solid, j2 dashed)."""
    fig, ax = plt.subplots(figsize=(7, 3))
    log = result.log
    for i, style in enumerate(("-", "--")):
        ax.plot(log.times, log["theta_ref"][:, i], style, label=f"j{i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("theta_d (rad)")
    ax.legend()
    ax.set_title("Experiment 1: motor references")
    fig.tight_layout()
    return save_figure(fig, path)


def _joint_axes(n: int, figsize):
    """One row of axes per joint (``n`` >= 1), sharing the time axis."""
    fig, axes = plt.subplots(n, 1, figsize=figsize, sharex=True, squeeze=False)
    return fig, list(axes[:, 0])


def plot_tracking_errors(results, path=None, experiments: Experiments | None = None):
    """Fig. 8 / Fig. 11: motor tracking error e = theta_ref - theta per joint, one line per result
    (labelled by controller and payload), the parts of ``experiments`` (default ``Experiments()``)
    shaded."""
    experiments = Experiments() if experiments is None else experiments
    results = list(results)
    fig, axes = _joint_axes(results[0].log.motor_error().shape[1], (8, 5))
    for r in results:
        label = f"{LABELS.get(r.controller, r.controller)}, payload {r.payload:g} kg"
        e = r.log.motor_error()
        for i, ax in enumerate(axes):
            ax.plot(r.log.times, e[:, i] * 1e3, lw=0.8, label=label)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"e_{i + 1} (mrad)")
        for t0, t1 in experiments.tracking.parts.values():
            ax.axvspan(t0, t1, color="0.95", zorder=0)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    axes[0].set_title("Experiment 1: motor tracking error")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_load_drop(results, path=None, experiments: Experiments | None = None):
    """Fig. 9: normalized tip vertical displacement after the load release, the settling band of
    ``experiments`` (default ``Experiments()``) dotted."""
    band = (Experiments() if experiments is None else experiments).settling_band
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for r in results:
        ax.plot(r.times, r.normalized_displacement,
                label=f"{LABELS.get(r.controller, r.controller)}, payload {r.payload:g} kg "
                      f"(5 %: {r.settling_time:.3f} s)")
    for y in (1 - band, 1 + band):
        ax.axhline(y, color="k", lw=0.6, ls=":")
    ax.set_xlabel("t - t_release (s)")
    ax.set_ylabel("normalized displacement")
    ax.legend(fontsize=7)
    ax.set_title("Experiment 2: load drop")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_output_step(results, path=None):
    """Fig. 12: measured motor angles minus reference after the 0.1 rad output step on joint 2."""
    results = list(results)
    fig, axes = _joint_axes(results[0].deviation.shape[1], (7, 4.5))
    for r in results:
        label = (f"{LABELS.get(r.controller, r.controller)} (5 %: {r.settling_time:.3f} s, "
                 f"overshoot {r.overshoot_percent:.1f} %)")
        for i, ax in enumerate(axes):
            ax.plot(r.times, r.deviation[:, i], label=label)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"theta_{i + 1} - theta_d (rad)")
    axes[-1].set_xlabel("t - t_step (s)")
    axes[-1].legend(fontsize=7)
    axes[0].set_title("Section V-C: 0.1 rad output step on joint 2")
    fig.tight_layout()
    return save_figure(fig, path)
