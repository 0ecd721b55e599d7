"""The report's Section IV-B: experiments 1-3 on the nonlinear arm (Figs 7-9, the output step)."""

from __future__ import annotations

from pathlib import Path

from diagrams.experiment_plots import (
    plot_load_drop,
    plot_motor_references,
    plot_output_step,
    plot_tracking_errors,
)
from diagrams.experiments import CONTROLLER_LABELS as LABEL
from diagrams.experiments import payload_targets, versus_inversion
from diagrams.monte_carlo.studies import METHODS
from diagrams.plotting import plt
from diagrams.report.tables import report_table
from diagrams.report.tradeoff import tradeoff_section


def experiments_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section IV-B: experiments 1-3 on the nonlinear arm (Figs 7-9, the output step)."""
    return (_experiment_1(r, figs, tabs) + _versus_inversion(r, tabs) + _load_drop(r, figs, tabs)
            + tradeoff_section(r.tradeoff, figs, tabs) + _output_step(r, figs, tabs))


def _angles(q) -> str:
    """``(0, 0)``: a configuration, rad, in the report's prose."""
    return "(" + ", ".join(f"{x:g}" for x in q) + ")"


def _segments(segments) -> str:
    """Experiment 1's sinusoids in the report's prose."""
    return ", then ".join(f"{tuple(s.amplitudes)} rad at {s.frequency_hz:g} Hz on [{s.start:g}, {s.end:g}] s"
                          for s in segments)


def _experiment_1(r, figs: Path, tabs: Path) -> list[str]:
    """The section's heading, Figs 7-8 and experiment 1's errors (``experiment1_metrics.csv``)."""
    tr, ex = r.tracking, r.scenario.experiments
    p1 = ex.payload
    plot_motor_references(tr[("preview_hinf", 0.0)], figs / "fig7_references.png")
    plot_tracking_errors([tr[("preview_hinf", 0.0)], tr[("preview_hinf", p1)]], figs / "fig8_tracking.png",
                         experiments=ex)
    plot_tracking_errors([tr[(c, p)] for c in METHODS for p in (0.0, p1)], figs / "fig8_both.png",
                         experiments=ex)
    plt.close("all")
    ex_rows = []
    for (c, p), res in tr.items():
        for part in ex.tracking.parts:
            for i, jm in enumerate(res.metrics[part]):
                ex_rows.append([LABEL[c], p, part, i + 1, jm.max_abs_error, jm.rms_error, jm.max_abs_torque])
    header = [
        "controller",
        "payload (kg)",
        "part",
        "joint",
        "max |e| (rad)",
        "RMS e (rad)",
        "max |tau| (N m)",
    ]
    targets = payload_targets(
        tr[("preview_hinf", 0.0)], tr[("preview_hinf", p1)], tr[("inversion_based", p1)]
    )
    L = [
        "## Section IV-B: experiments on the nonlinear arm",
        "",
        f"Experiment 1 (Figs 7-8): desired link motion q_d = {_segments(ex.tracking.segments)}; theta_d "
        f"from eq (1). The {p1:g} kg payload is unknown to the controllers and the compensator.",
        "",
        "![Fig. 7: motor references](figures/fig7_references.png)",
        "",
        f"![Fig. 8: preview H-inf tracking error, without and with {p1:g} kg](figures/fig8_tracking.png)",
        "",
        "![Fig. 8 with the inversion-based controller](figures/fig8_both.png)",
        "",
    ]
    L += report_table(tabs / "experiment1_metrics.csv", header, ex_rows)
    return L + [f"Targets: {targets.summary()}", ""]


def _versus_inversion(r, tabs: Path) -> list[str]:
    """Experiment 1's preview errors relative to the inversion-based loop's
    (``experiment1_versus_inversion.csv``)."""
    tr = r.tracking
    vs_rows = [[LABEL[c], *row[:5], f"<= {row[5]:g}", "yes" if row[6] else "NO"]
               for c in ("preview_hinf", "preview_decentralized") if (c, 0.0) in tr
               for row in versus_inversion(tr, c, experiments=r.scenario.experiments)]
    header = ["controller", "case", "payload (kg)", "part", "joint", "max |e| / inversion-based", "target",
              "met"]
    L = [
        f"Preview against the inversion-based loop with the same payload (design structure "
        f"`{r.design.structure}`; the paper reports similar low-frequency errors and smaller "
        "high-frequency ones, Figs 8 and 11):",
        "",
    ]
    L += report_table(tabs / "experiment1_versus_inversion.csv", header, vs_rows)
    return L


def _load_drop(r, figs: Path, tabs: Path) -> list[str]:
    """Experiment 2, the load drop (Fig. 9, ``experiment2_load_drop.csv``)."""
    ld = r.load_drop
    plot_load_drop([ld[k] for k in ld], figs / "fig9_load_drop.png", experiments=r.scenario.experiments)
    plt.close("all")
    ld_rows = [[LABEL[c], p, res.final_displacement, res.settling_time] for (c, p), res in ld.items()]
    header = ["controller", "payload kept on (kg)", "final tip displacement (m)", "5 % settling time (s)"]
    ex = r.scenario.experiments
    L = [
        f"Experiment 2 (Fig. 9): {ex.load_drop.mass:g} kg released from the tip at rest at "
        f"{_angles(ex.configuration)}; paper: vibrations damped within 1 s, with and without payload.",
        "",
        "![Fig. 9](figures/fig9_load_drop.png)",
        "",
    ]
    L += report_table(tabs / "experiment2_load_drop.csv", header, ld_rows)
    return L


def _output_step(r, figs: Path, tabs: Path) -> list[str]:
    """The Section V-C output step on the nominal arm (``output_step_nominal.csv``)."""
    os_ = r.output_step
    plot_output_step([os_[c] for c in METHODS], figs / "output_step_nominal.png")
    plt.close("all")
    st_rows = [
        [LABEL[c], res.settling_time, res.overshoot_percent, res.peak_other_joint] for c, res in os_.items()
    ]
    header = ["controller", "5 % settling (s)", "overshoot (%)", "peak |theta_1 - ref| (rad)"]
    step = r.scenario.experiments.output_step
    return [
        f"Section V-C output step ({step.amplitude:g} rad on joint {step.joint + 1}, nominal arm):",
        "",
        "![output step, nominal](figures/output_step_nominal.png)",
        "",
    ] + report_table(tabs / "output_step_nominal.csv", header, st_rows)
