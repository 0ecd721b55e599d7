"""G(s) of the compensated arm at the identification configurations: data, table and Bode plot.

The data function (:func:`model_response`) is separate from the plotting function
(:func:`plot_model_bode`), as in python-control's ``*_response`` / ``*_plot``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from design.analysis.modal import MAX_DAMPING, antiresonances_hz, resonances_hz
from diagrams.loops.compensated_arm import linearize_compensated_arm
from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters


@dataclass(frozen=True)
class ModelResponse:
    """Frequency responses and modal frequencies of G(s) at several configurations.

    Attributes
    ----------
    configurations : ndarray (n_config, n)
        q_0 in rad.
    frequencies_hz : ndarray (n_freq,)
    response : ndarray (n_config, n_freq, n, n), complex
        G(j 2 pi f), rad per rad/s^2.
    resonances_hz, resonance_damping : ndarray (n_config, n_modes)
    antiresonances_hz : ndarray (n_config, n, n_modes)
        Complex zero pairs of each diagonal element G_ii.
    """

    configurations: np.ndarray
    frequencies_hz: np.ndarray
    response: np.ndarray
    resonances_hz: np.ndarray
    resonance_damping: np.ndarray
    antiresonances_hz: np.ndarray


def model_response(params: ArmParameters, configurations=None, frequencies_hz=None) -> ModelResponse:
    """Linearize Sigma (Drake ``Linearize``) at each configuration and evaluate G(j omega)."""
    if configurations is None:
        configurations = Scenario().configuration_array
    configurations = np.asarray(configurations, float)
    if frequencies_hz is None:
        frequencies_hz = np.logspace(np.log10(0.5), np.log10(50.0), 600)
    f = np.asarray(frequencies_hz, dtype=float)
    resp, res, damp, anti = [], [], [], []
    for q0 in configurations:
        G = linearize_compensated_arm(params, q0)
        resp.append(np.moveaxis(G(2j * np.pi * f), -1, 0))
        r, z = resonances_hz(G)
        if res and r.size != res[0].size:
            raise ValueError(f"the arm has {res[0].size} resonances at q0 = {configurations[0].tolist()} rad "
                             f"but {r.size} at q0 = {np.asarray(q0).tolist()} rad (damping below "
                             f"{MAX_DAMPING}): an elastic mode is lost; check the stiffness "
                             f"{params.stiffness} N m/rad and the frictions")
        res.append(r)
        damp.append(z)
        zeros = [antiresonances_hz(G[i, i])[0] for i in range(params.n)]
        for i, z in enumerate(zeros):
            if z.size < r.size:  # the table needs one antiresonance per resonance of each G_ii
                raise ValueError(f"G_{i + 1}{i + 1} has {z.size} lightly damped antiresonances at q0 = "
                                 f"{np.asarray(q0).tolist()} rad but the arm {r.size} resonances (damping "
                                 f"below {MAX_DAMPING}): an elastic mode is lost; check the inertias "
                                 f"{params.inertias} kg m^2, rotor_inertias {params.rotor_inertias} kg m^2 "
                                 "and the frictions")
        anti.append([z[: r.size] for z in zeros])
    return ModelResponse(configurations, f, np.array(resp), np.array(res), np.array(damp), np.array(anti))


def write_resonance_table(m: ModelResponse, path) -> list[dict]:
    """CSV of resonance and antiresonance frequencies (Hz) per configuration; returns the rows."""
    rows = []
    n = m.configurations.shape[1]
    for k, q0 in enumerate(m.configurations):
        row = {f"q{i + 1}_rad": round(float(q0[i]), 6) for i in range(n)}
        for j, (f, z) in enumerate(zip(m.resonances_hz[k], m.resonance_damping[k], strict=True)):
            row[f"resonance_{j + 1}_hz"] = round(float(f), 3)
            row[f"damping_{j + 1}"] = round(float(z), 4)
        for i in range(n):
            for j, f in enumerate(m.antiresonances_hz[k, i]):
                row[f"antiresonance_G{i + 1}{i + 1}_{j + 1}_hz"] = round(float(f), 3)
        rows.append(row)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows


def plot_model_bode(m: ModelResponse, path=None):
    """2 x 2 grid of |G_ij| in dB against Hz, one line per configuration (cf. the paper's Fig. 2)."""
    from diagrams.plotting import label_grid, plt, save_figure

    n = m.configurations.shape[1]
    fig, axes = plt.subplots(n, n, figsize=(10, 7), sharex=True, squeeze=False)
    for k, q0 in enumerate(m.configurations):
        label = "q0 = (" + ", ".join(f"{v:+.2f}" for v in q0) + ") rad"
        for i in range(n):
            for j in range(n):
                axes[i, j].semilogx(m.frequencies_hz, 20 * np.log10(np.abs(m.response[k, :, i, j])),
                                    lw=1.6 if k == 0 else 0.9, color="k" if k == 0 else None, label=label)
    label_grid(axes, lambda i, j: f"G{i + 1}{j + 1}", "frequency (Hz)", "magnitude (dB, rad per rad/s^2)")
    axes[0, 0].legend(fontsize=6)
    fig.tight_layout()
    return save_figure(fig, path)


def write_model_report(params: ArmParameters, out_dir) -> Path:
    """Bode plot PNG, resonance CSV and a Markdown summary of G(s) at the seven configurations."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = model_response(params)
    plot_model_bode(m, out / "model_bode.png")
    rows = write_resonance_table(m, out / "resonances.csv")
    first = m.resonances_hz[:, 0]
    lines = [
        "# G(s) of the compensated arm at the seven identification configurations",
        "",
        "Drake `Linearize` of plant + rigid compensator (eq (4)) about theta_0 = q_0 + K^-1 tau_G(q_0).",
        "",
        "![Bode magnitude](model_bode.png)",
        "",
        "| " + " | ".join(rows[0]) + " |",
        "|" + "---|" * len(rows[0]),
    ]
    lines += ["| " + " | ".join(str(v) for v in r.values()) + " |" for r in rows]
    lines += [
        "",
        f"First resonance: {first[0]:.2f} Hz at the nominal configuration, "
        f"{first.min():.2f}-{first.max():.2f} Hz "
        f"over the configurations (spread {np.ptp(first):.2f} Hz; paper: around 6 Hz, ca. 1 Hz dispersion).",
        f"Second resonance: {m.resonances_hz[:, 1].min():.2f}-{m.resonances_hz[:, 1].max():.2f} Hz "
        "(paper: 13-30 Hz).",
    ]
    (out / "model.md").write_text("\n".join(lines) + "\n")
    return out / "model.md"
