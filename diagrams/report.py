"""The reproduction report: Markdown + PNG figures + CSV tables, ours beside the paper's numbers.

Every number in ``report.md`` is computed in the run that writes it (:mod:`diagrams.reproduce`);
the paper's values are quoted constants with their table or section.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import platform
from pathlib import Path

import numpy as np

from design import paper
from design.analysis.margins import PAPER_TABLE_I, TARGETS, meets_targets
from diagrams.experiment_plots import (
    plot_load_drop,
    plot_motor_references,
    plot_output_step,
    plot_tracking_errors,
)
from diagrams.experiments import CONTROLLER_LABELS as LABEL
from diagrams.experiments import build_tracking_loop, payload_targets, versus_inversion
from diagrams.graphviz import write_diagram_graphviz
from diagrams.identification.plots import fig2_data, fig2_plot, uncertainty_data, uncertainty_plot
from diagrams.load_drop_tradeoff import plot_tradeoff
from diagrams.load_drop_tradeoff import summary as tradeoff_summary
from diagrams.model_report import model_response, plot_model_bode, write_resonance_table
from diagrams.monte_carlo.plots import plot_fig11, plot_fig12, plot_sensitivity_envelopes
from diagrams.monte_carlo.studies import BAND_HZ, METHODS, PAPER_TABLE_II
from diagrams.plotting import plt, save_figure

PAPER_ELASTIC, PAPER_GAMMA_DISCRETE, PAPER_ORDERS = paper.ELASTIC, paper.GAMMA_DISCRETE, paper.ORDERS


def _fmt(x, digits=3):
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, (float, np.floating)):
        return (
            f"{x:.{digits}g}" if abs(x) < 1e-2 or abs(x) >= 1e4 else f"{x:.{digits}f}".rstrip("0").rstrip(".")
        )
    return str(x)


def _cell(v) -> str:
    return _fmt(v).replace("|", "\\|")  # a literal pipe would split the Markdown cell


def _table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(v) for v in r) + " |" for r in rows]
    return lines + [""]


MARGIN_FIELDS = ("phase_margin_deg", "crossover_hz", "gain_margin_db", "delay_margin_samples",
                 "max_sensitivity_db", "max_complementary_db")
"""Table I's columns, in order."""


def _margin_row(label: str, margins) -> list:
    """``margins``: a Margins, or a mapping of the same fields (Verification.worst)."""
    get = margins.get if isinstance(margins, dict) else lambda f: getattr(margins, f)
    return [label] + [get(f) for f in MARGIN_FIELDS]


def _csv(path, header, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)



def _tradeoff_section(points, figs, tabs) -> list[str]:
    """The load drop against the margins (:mod:`diagrams.load_drop_tradeoff`), or how to run it."""
    if not points:
        return ["", "The load drop against the margins (one design per bound on the MIMO poles' decay rate) "
                "is not part of this run: `elastic-hinf reproduce --tradeoff`, or `elastic-hinf tradeoff "
                "model.json --out DIR` on any identified model.", ""]
    rows = [p.row() for p in points]
    header = list(rows[0])
    plot_tradeoff(points, figs / "fig9_tradeoff.png")
    out = ["", "The load drop against the margins: the structured search with the spec's decay bound on "
           "the MIMO poles raised, every other goal as in the spec, each design verified at every "
           "configuration and its load drop simulated on the nonlinear arm (docs/design.md, 'Load drop "
           "against the margins'):", "", "![Fig. 9 trade-off](figures/fig9_tradeoff.png)", ""]
    out += _table(header, [[r[k] for k in header] for r in rows])
    _csv(tabs / "fig9_tradeoff.csv", header, [[r[k] for k in header] for r in rows])
    return out + [""] + [f"- {line}." for line in tradeoff_summary(points)] + [""]


def _arm_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section II / III-C: the arm and G(s) at the identification configurations."""
    s = r.settings
    L: list[str] = []
    m = model_response(r.truth, s.configurations)
    plot_model_bode(m, figs / "model_bode.png")
    rows = write_resonance_table(m, tabs / "resonances.csv")
    first = m.resonances_hz[:, 0]
    L += [
        "## Section II: the arm and its compensated model G(s)",
        "",
        "The simulated truth is `assist_arm()` (the paper's identified K, F_v, F_vm; rigid parameters "
        "chosen as documented in `systems/arm_parameters.py`). G(s) is Drake's `Linearize` of plant + "
        "rigid compensator (eq (4)) at each identification configuration.",
        "",
        "![G(s) at the identification configurations](figures/model_bode.png)",
        "",
    ]
    L += _table(list(rows[0]), [list(x.values()) for x in rows])
    L += [
        f"First resonance {first[0]:.2f} Hz at (0, 0), spread {np.ptp(first):.2f} Hz over the configurations "
        "(paper: centred around 6 Hz, ca. 1 Hz dispersion); second resonance "
        f"{m.resonances_hz[:, 1].min():.1f}-{m.resonances_hz[:, 1].max():.1f} Hz (paper: 13-30 Hz).",
        "",
    ]
    return L


def _identification_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section III: identification (Fig. 2, the grey-box fit, W_Delta)."""
    s = r.settings
    L: list[str] = []
    model = r.model
    fig2 = fig2_plot(fig2_data(model))
    save_figure(fig2, figs / "fig2_frf.png")
    save_figure(uncertainty_plot(uncertainty_data(model)), figs / "w_delta.png")
    L += [
        "## Section III: frequency-domain identification",
        "",
        f"{len(model.configurations)} configurations x {s.realizations} realizations x {r.truth.n} joints "
        f"({s.periods} periods each, the first discarded as transient) "
        "of odd random-phase multisines (N_p = 4096, Ts = 4 ms, 0.5-50 Hz) in closed loop under the PD "
        "F_ident, written to `data/` in the documented file format and read back from the files.",
        "",
        "![Fig. 2: FRF, sigma and fitted G_0](figures/fig2_frf.png)",
        "",
        "![Delta_G and W_Delta](figures/w_delta.png)",
        "",
    ]
    ident_rows = []
    for field_name, label in (
        ("stiffness", "K (N m/rad)"),
        ("link_friction", "F_v (N m s/rad)"),
        ("motor_friction", "F_vm (N m s/rad)"),
    ):
        est = np.asarray(getattr(model, field_name))
        se = np.asarray(getattr(model, field_name + "_se"))
        true = np.asarray(getattr(r.truth, field_name))
        for i in range(r.truth.n):
            ident_rows.append(
                [
                    f"{label}, joint {i + 1}",
                    PAPER_ELASTIC[field_name][i],
                    true[i],
                    est[i],
                    se[i],
                    100 * (est[i] - true[i]) / true[i],
                ]
            )
    header = ["parameter", "paper (identified)", "our truth", "our estimate", "std. error", "error (%)"]
    L += ["Grey-box fit at the nominal configuration (eqs (15)-(16)):", ""] + _table(header, ident_rows)
    _csv(tabs / "identified_parameters.csv", header, ident_rows)
    return L


def _design_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section IV-A: the design, Table I, the spec verification, tracking."""
    L: list[str] = []
    d = r.design
    t1_rows = []
    for i, j in enumerate(d.joints):
        t1_rows.append(_margin_row(f"H_fb joint {i + 1} (ours, structured)", j.margins))
        t1_rows.append(_margin_row(f"H_fb joint {i + 1} (ours, worst over configurations)",
                                   r.verification.worst(i)))
        t1_rows.append(_margin_row(f"H_fb joint {i + 1} (paper)", PAPER_TABLE_I[i]))
    t1_rows += [_margin_row(f"H_fb joint {i + 1} (ours, four-block)", j.margins)
                for i, j in enumerate(r.design_four_block.joints)]
    t1_rows += [_margin_row(f"H_fb joint {i + 1} (ours, four-block, FRF-based W_Delta)", j.margins)
                for i, j in enumerate(r.design_frf.joints)]
    t1_rows += [_margin_row(f"PID R joint {i + 1} (ours, on G')", mg) for i, mg in enumerate(r.pid_margins)]
    header = [
        "controller",
        "PM (deg)",
        "crossover (Hz)",
        "GM (dB)",
        "delay margin (samples)",
        "max |S_y| (dB)",
        "max |T_y| (dB)",
    ]
    L += [
        "## Section IV-A: H-infinity design (Table I)",
        "",
        "Discrete controllers on the nominal identified model (ZOH G~_0i with the Tustin H_fb). "
        "'structured' is the default of `elastic-hinf design`: a fixed-structure H_fb tuned against "
        "the default spec on the identified configurations (docs/design.md, 'Structured H_fb'); "
        "its worst row is the worst value over those configurations. 'four-block' is the paper's "
        "synthesis with the hand-tuned weights, on the model's W_Delta (the bound of the "
        "per-configuration grey-box models' spread); the rows 'FRF-based W_Delta' are the same weights "
        "designed with the Section III-D bound from the measured FRFs (shown above), whose "
        "noise-inflated high-frequency part degrades the loops. The PID rows are the inversion-based "
        "controller's R(z) on the nominal arm G' (Section V-A: gains chosen to approach H_fb's "
        "robustness and bandwidth).",
        "",
    ] + _table(header, t1_rows)
    v = r.verification
    L += ["", f"Spec verification of the structured H_fb (default spec, {len(v.margins)} identified "
          "configurations): "
          + ("every target met." if v.met else f"{len(v.misses)} target(s) missed:"), ""]
    L += [f"- {m.describe(r.model.configurations)}" for m in v.misses]
    L += ["", "MIMO loop: slowest decay above 1 Hz " + ", ".join(f"{x:.3g}" for x in v.min_decay_rate)
          + " 1/s; step input-disturbance settling " + ", ".join(f"{t:.3g}" for t in v.settling_time_s)
          + " s.", ""]
    _csv(tabs / "table1_margins.csv", header, t1_rows)
    g_rows = []
    for i, j in enumerate(d.joints):
        g_rows.append(
            [
                f"joint {i + 1}",
                j.gamma.get("feedback_continuous"),
                j.gamma.get("feedback_discrete"),
                PAPER_GAMMA_DISCRETE[i],
                j.feedback_design.isolated.rest.nstates + 1,
                j.feedback.nstates,
                j.feedforward_design.full.nstates,
                j.feedforward.nstates,
            ]
        )
    header = [
        "joint",
        "gamma (continuous)",
        "gamma (discrete)",
        "paper gamma (discrete)",
        "H_fb synthesis order",
        "H_fb order",
        "H_ff synthesis order",
        "H_ff order",
    ]
    L += [
        f"Orders and gamma (paper: H_fb {PAPER_ORDERS['feedback'][0]} -> {PAPER_ORDERS['feedback'][1]}, "
        f"H_ff {PAPER_ORDERS['feedforward'][0]} -> {PAPER_ORDERS['feedforward'][1]}; "
        "gamma itself is no target: "
        "scaling the weights scales it):",
        "",
    ] + _table(header, g_rows)
    _csv(tabs / "design_orders_gamma.csv", header, g_rows)
    if d.coupled is not None:
        L += [f"Coupled H_ff (one {len(d.joints)} x {len(d.joints)} system on the full G_0, "
              f"docs/design.md 'Coupled preview H_ff'): synthesis order {d.coupled.full.nstates}, "
              f"reduced to {d.coupled.discrete.nstates} (the per-joint orders' sum), gamma "
              f"{d.coupled.synthesis.gamma_verified:.3g}.", ""]
    tr_rows = []
    for i, j in enumerate(d.joints):
        for k, comp in enumerate(j.tracking.components):
            tr_rows.append(
                [
                    f"joint {i + 1}",
                    f"{comp[0]:g} rad at {comp[1]:g} Hz",
                    j.tracking.preview[k],
                    j.tracking.feedback_only[k],
                    j.tracking.zoh_inverse[k],
                ]
            )
    header = [
        "joint",
        "reference",
        f"preview Na={d.anticipation_samples} (rad)",
        "feedback only (rad)",
        "ZOH inverse-model feedforward (rad)",
    ]
    L += ["Nominal linear steady-state error amplitudes (discrete loop):", ""] + _table(header, tr_rows)
    _csv(tabs / "nominal_tracking.csv", header, tr_rows)
    return L


def _experiments_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section IV-B: experiments 1-3 on the nonlinear arm (Figs 7-9, the output step)."""
    L: list[str] = []
    tr = r.tracking
    plot_motor_references(tr[("preview_hinf", 0.0)], figs / "fig7_references.png")
    plot_tracking_errors([tr[("preview_hinf", 0.0)], tr[("preview_hinf", 1.0)]], figs / "fig8_tracking.png")
    plot_tracking_errors([tr[(c, p)] for c in METHODS for p in (0.0, 1.0)], figs / "fig8_both.png")
    plt.close("all")
    ex_rows = []
    for (c, p), res in tr.items():
        for part in ("low", "high"):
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
        tr[("preview_hinf", 0.0)], tr[("preview_hinf", 1.0)], tr[("inversion_based", 1.0)]
    )
    L += [
        "## Section IV-B: experiments on the nonlinear arm",
        "",
        "Experiment 1 (Figs 7-8): desired link motion q_d = (1.0, 0.5) rad at 0.2 Hz on [1, 11] s, then "
        "(0.05, 0.05) rad at 2 Hz on [11.5, 14.5] s; theta_d from eq (1). The 1 kg payload is unknown to "
        "the controllers and the compensator.",
        "",
        "![Fig. 7: motor references](figures/fig7_references.png)",
        "",
        "![Fig. 8: preview H-inf tracking error, without and with 1 kg](figures/fig8_tracking.png)",
        "",
        "![Fig. 8 with the inversion-based controller](figures/fig8_both.png)",
        "",
    ]
    L += _table(header, ex_rows)
    _csv(tabs / "experiment1_metrics.csv", header, ex_rows)
    L += [f"Targets: {targets.summary()}", ""]
    vs_rows = [[LABEL[c], *row[:5], f"<= {row[5]:g}", "yes" if row[6] else "NO"]
               for c in ("preview_hinf", "preview_decentralized") if (c, 0.0) in tr
               for row in versus_inversion(tr, c)]
    header = ["controller", "case", "payload (kg)", "part", "joint", "max |e| / inversion-based", "target",
              "met"]
    L += [
        f"Preview against the inversion-based loop with the same payload (design structure "
        f"`{r.design.structure}`; the paper reports similar low-frequency errors and smaller "
        "high-frequency ones, Figs 8 and 11):",
        "",
    ]
    L += _table(header, vs_rows)
    _csv(tabs / "experiment1_versus_inversion.csv", header, vs_rows)
    ld = r.load_drop
    plot_load_drop([ld[k] for k in ld], figs / "fig9_load_drop.png")
    plt.close("all")
    ld_rows = [[LABEL[c], p, res.final_displacement, res.settling_time] for (c, p), res in ld.items()]
    header = ["controller", "payload kept on (kg)", "final tip displacement (m)", "5 % settling time (s)"]
    L += [
        "Experiment 2 (Fig. 9): 1 kg released from the tip at rest at (0, 0); paper: vibrations damped "
        "within 1 s, with and without payload.",
        "",
        "![Fig. 9](figures/fig9_load_drop.png)",
        "",
    ]
    L += _table(header, ld_rows)
    _csv(tabs / "experiment2_load_drop.csv", header, ld_rows)
    L += _tradeoff_section(r.tradeoff, figs, tabs)
    os_ = r.output_step
    plot_output_step([os_[c] for c in METHODS], figs / "output_step_nominal.png")
    plt.close("all")
    st_rows = [
        [LABEL[c], res.settling_time, res.overshoot_percent, res.peak_other_joint] for c, res in os_.items()
    ]
    header = ["controller", "5 % settling (s)", "overshoot (%)", "peak |theta_1 - ref| (rad)"]
    L += [
        "Section V-C output step (0.1 rad on joint 2, nominal arm):",
        "",
        "![output step, nominal](figures/output_step_nominal.png)",
        "",
    ] + _table(header, st_rows)
    _csv(tabs / "output_step_nominal.csv", header, st_rows)
    return L


def _monte_carlo_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section V: the Monte Carlo comparison (Table II, Figs 11-12)."""
    L: list[str] = []
    t2 = r.table2
    plot_sensitivity_envelopes(r.sensitivity_results, figs / "table2_envelopes.png")
    rows2 = []
    for c in METHODS:
        row = t2.rows[c]
        rows2.append(
            [
                LABEL[c],
                row["S_max_db"]["worst"],
                PAPER_TABLE_II[c]["S_max_db"],
                row["S_max_db"]["median"],
                row["S_max_db"]["spread"],
                row["T_max_db"]["worst"],
                PAPER_TABLE_II[c]["T_max_db"],
                row["T_max_db"]["median"],
                row["T_max_db"]["spread"],
                row["S_band_db"]["worst"],
                row["T_band_db"]["worst"],
            ]
        )
    header = [
        "method",
        "worst |S|max (dB)",
        "paper",
        "median",
        "spread",
        "worst |T|max (dB)",
        "paper",
        "median",
        "spread",
        f"worst |S|max below {BAND_HZ:g} Hz",
        f"worst |T|max below {BAND_HZ:g} Hz",
    ]
    adv = t2.advantage_db
    inv_row, pre_row = t2.rows["inversion_based"], t2.rows["preview_hinf"]
    band_adv = {k: inv_row[f"{k}_band_db"]["worst"] - pre_row[f"{k}_band_db"]["worst"] for k in ("S", "T")}
    inv_p, pre_p = PAPER_TABLE_II["inversion_based"], PAPER_TABLE_II["preview_hinf"]
    paper_adv = {k: inv_p[f"{k}_max_db"] - pre_p[f"{k}_max_db"] for k in ("S", "T")}
    L += [
        "## Section V: Monte Carlo comparison",
        "",
        "Uncertain sets: rigid-body parameters +/-10 %, K, F_v, F_vm +/-30 %, tip payload 0-3 kg, "
        "around the "
        "controllers' (identified) arm; the controllers and the compensator keep the nominal parameters. "
        f"Frequency domain: {t2.sets} sets ({t2.failed} failed); time domain: "
        f"{len([o for o in r.time_outcomes if o is not None])} sets ({len(r.time_failures)} failed).",
        "",
        "### Table II (eqs (28)-(31), linearized at (0, 0), MIMO sigma_max)",
        "",
    ] + _table(header, rows2)
    _csv(tabs / "table2.csv", header, rows2)
    L += [
        f"Preview H-inf advantage in worst |S|max: {adv['S']:.2f} dB (paper {paper_adv['S']:.2f} dB, target "
        f">= 5.3 dB: {'met' if adv['S'] >= 5.3 else 'NOT met'}); in worst |T|max: {adv['T']:.2f} dB (paper "
        f"{paper_adv['T']:.2f} dB, target >= 11.6 dB: {'met' if adv['T'] >= 11.6 else 'NOT met'}).",
        "",
        f"Below {BAND_HZ:g} Hz the advantage is {band_adv['S']:.2f} dB in |S| "
        f"and {band_adv['T']:.2f} dB in |T|."
        + (
            " The preview's full-grid peaks lie above the band (see the envelopes): where H_ff's "
            "high-frequency gain meets the ZOH plant near Nyquist; no reference of the experiments has "
            "content there, but Table II over the whole grid counts them."
            if pre_row["S_max_db"]["worst"] > pre_row["S_band_db"]["worst"] + 1.0
            else ""
        ),
        "",
        "![sigma_max envelopes](figures/table2_envelopes.png)",
        "",
    ]
    outcomes = [o for o in r.time_outcomes if o is not None]
    if outcomes:
        plot_fig11(outcomes, figs / "fig11_tracking_mc.png")
        plot_fig12(outcomes, figs / "fig12_output_step_mc.png")
        L += [
            "### Figs 11-12 (nonlinear simulations over the time-domain sets)",
            "",
            "![Fig. 11](figures/fig11_tracking_mc.png)",
            "",
            "![Fig. 12](figures/fig12_output_step_mc.png)",
            "",
        ]
        td_rows = []
        for c in METHODS:
            for part, v in r.time_summary[c]["tracking"].items():
                for i in range(r.truth.n):
                    td_rows.append(
                        [
                            LABEL[c],
                            part,
                            i + 1,
                            v["max_abs_error_median"][i],
                            v["max_abs_error_worst"][i],
                            v["rms_error_median"][i],
                            v["rms_error_worst"][i],
                        ]
                    )
        header = [
            "method",
            "part",
            "joint",
            "max |e| median (rad)",
            "max |e| worst (rad)",
            "RMS e median (rad)",
            "RMS e worst (rad)",
        ]
        L += _table(header, td_rows)
        _csv(tabs / "time_domain_tracking.csv", header, td_rows)
        st_rows = [
            [
                LABEL[c],
                r.time_summary[c]["step_settling_s"]["median"],
                r.time_summary[c]["step_settling_s"]["worst"],
                "{within_1s} / {sets}".format(**r.time_summary[c]["step_settling_s"]),
                r.time_summary[c]["step_overshoot_percent"]["median"],
            ]
            for c in METHODS
        ]
        header = [
            "method",
            "5 % settling median (s)",
            "worst (s)",
            "sets settled within 1 s",
            "overshoot median (%)",
        ]
        L += _table(header, st_rows)
        _csv(tabs / "time_domain_output_step.csv", header, st_rows)
        ok = r.time_summary["preview_hinf"]["step_settling_s"]
        L += [
            "Target: the disturbance settles (5 %) within 1 s for every set with the preview H-inf "
            "controller: "
            f"{ok['within_1s']} of {ok['sets']} ({'met' if ok['within_1s'] == ok['sets'] else 'NOT met'}).",
            "",
        ]
    if r.frequency_failures or r.time_failures:
        L += ["Failed sets (parameters and error):", ""]
        for f in list(r.frequency_failures) + list(r.time_failures):
            L += [f"- set {f.index}: {f.error} — `{f.item[:300]}`"]
        L += [""]
    return L


def _differences_section(r, figs: Path, tabs: Path) -> list[str]:
    """Where we differ from the paper, and why: one bullet per measured difference."""
    t2, tr = r.table2, r.tracking
    targets = payload_targets(tr[("preview_hinf", 0.0)], tr[("preview_hinf", 1.0)],
                              tr[("inversion_based", 1.0)])
    L: list[str] = []
    L += ["## Where we differ from the paper, and why", ""]
    for i, j in enumerate(r.design.joints):
        missed = [
            f"{k} = {_fmt(getattr(j.margins, k))} (target {TARGETS[k][0]} {TARGETS[k][1]})"
            for k, ok in meets_targets(j.margins).items()
            if not ok
        ]
        L += [
            f"- Table I, joint {i + 1}: "
            + (
                "every margin target met."
                if not missed
                else "missed " + "; ".join(missed) + ": the structured search ends at the frontier of "
                "the default spec, whose link-mode decay, |T_y| and settling goals pull against each other "
                "at a 20 Hz crossover (docs/design.md, 'Structured H_fb')."
            )
        ]
    ld_p = r.load_drop[("preview_hinf", 0.0)].settling_time
    ld_p1 = r.load_drop[("preview_hinf", 1.0)].settling_time
    inv_s = t2.rows["inversion_based"]["S_max_db"]["worst"]
    if max(ld_p, ld_p1) > 1.0:
        L += [
            f"- Fig. 9: the load drop settles (5 %) in {ld_p:.2f} s (nominal) and {ld_p1:.2f} s "
            "(1 kg kept on), not within 1 s, although the motor-side step rejection of the nominal "
            "loop settles in " + ", ".join(f"{t:.2f}" for t in r.verification.settling_time_s) + " s: the "
            "tip's link mode, the transmission zero of the 2x2 G that a stiff motor loop pins the "
            "pole to, decays at about 1.25 1/s nominal and 0.57 1/s with 1 kg (docs/design.md). The "
            "search stops at the first design meeting the spec's decay bound of the MIMO poles; a higher "
            "bound makes the load drop faster at a price in margins: "
            + ("; ".join(tradeoff_summary(r.tradeoff)) + " (the trade-off table above)." if r.tradeoff else
               "`elastic-hinf reproduce --tradeoff` measures it.")
        ]
    if max(targets.payload_ratio) > 1.3:
        ratios = " and ".join(f"{x:.1f}x (joint {i + 1})" for i, x in enumerate(targets.payload_ratio))
        why = ("The error is dominated by the coupling between the joints, which the per-joint SISO designs "
               "do not model (the uncompensated friction of eq (4) leaves G coupled below 2 Hz; "
               "docs/closed_loops.md)." if r.design.coupled is None else
               "The coupled H_ff removes the coupling error of the nominal arm (the ratio is large because "
               "the nominal error is small); the payload's model error reaches e through S_y of the "
               "feedback, which no feedforward changes, and it is as large with the per-joint H_ff "
               "(docs/design.md, 'Coupled preview H_ff').")
        L += [f"- Fig. 8: the 1 kg payload raises the preview controller's max |e| by {ratios}, where the "
              f"paper reports a very limited impact. {why}"]
    missed = [row for row in versus_inversion(tr) if not row[6]] if ("inversion_based", 0.0) in tr else []
    if missed:
        L += ["- Experiment 1 against the inversion-based loop (table above): "
              + "; ".join(f"{case}, {part} part, joint {j}: {x:.2f}x (target <= {b:g}x)"
                          for case, _, part, j, x, b, _ in missed)
              + ". A payload is a model error only the feedback sees: the inversion-based PID rejects "
              "torque disturbances better at 0.2-2 Hz, at the price of its Table II peaks; a nominal "
              "miss on the low part is a linear error of the design (the second-order one is removed "
              "by the remainder feedforward; docs/design.md, 'Nonlinear remainder feedforward')."]
    pre = t2.rows["preview_hinf"]
    pre_s, pre_t = pre["S_max_db"]["worst"], pre["T_max_db"]["worst"]
    pp = PAPER_TABLE_II["preview_hinf"]
    pairs = [(res, m) for res, m in zip(r.sensitivity_results, r.frequency_payloads, strict=False)
             if res is not None]
    if (pre_s > pp["S_max_db"] or pre_t > pp["T_max_db"]) and pairs:
        worst = max(pairs, key=lambda e: e[0].s2_peak_db)
        light = [res for res, m in pairs if m <= 1.0]
        tail = "" if not light else (
            f"; over the {len(light)} sets with at most 1 kg the worst is "
            f"{max(x.s2_peak_db for x in light):.1f} / {max(x.t2_peak_db for x in light):.1f} dB")
        L += [f"- Table II: the preview loop's worst |S|max / |T|max ({pre_s:.1f} / {pre_t:.1f} dB) exceed "
              f"the paper's {pp['S_max_db']} / {pp['T_max_db']} dB. The worst set carries {worst[1]:.2f} kg"
              f"{tail}. The design's W_Delta (spread over the identified configurations of the nominal "
              "arm) does not cover the Section V-A payloads of up to 3 kg."]
    step = r.time_summary.get("preview_hinf", {}).get("step_settling_s")
    if step and step["within_1s"] < step["sets"]:
        done = [o for o in r.time_outcomes if o is not None]
        slow = sorted(o.payload for o in done if o.step_settling_s["preview_hinf"] > 1.0)
        fast = [o.payload for o in done if o.step_settling_s["preview_hinf"] <= 1.0]
        L += [f"- Fig. 12: {step['within_1s']} of {step['sets']} uncertain sets settle within 1 s after the "
              f"output step (table above); the slower sets carry payloads of {slow[0]:.2f}-{slow[-1]:.2f} "
              f"kg, the others at most {max(fast, default=0.0):.2f} kg. The spec the H_fb is tuned and "
              "verified against covers the identified configurations of the nominal arm, not the Section "
              "V-A payload spread (0-3 kg); a spec over payload variants is the next step (docs/design.md)."]
    L += [
        "- Identification: the default weights were tuned on noise-free models; designed with the "
        "FRF-based W_Delta of Section III-D they lose joint 2's phase margin (Table I rows above), so "
        "the design uses the spread of the per-configuration grey-box models (docs/design.md).",
    ]
    if inv_s > PAPER_TABLE_II["inversion_based"]["S_max_db"] + 1.0:
        L += [
            f"- Table II: our inversion-based worst |S|max ({inv_s:.1f} dB) exceeds the paper's "
            f"{PAPER_TABLE_II['inversion_based']['S_max_db']} dB: "
            "its feedforward inverts the nominal model exactly, so payloads up to 3 kg, which move the "
            "first resonance well below the nominal one, leave a large I - G' G'_0^-1 near the resonances."
        ]
    L += [""]
    return L


def _diagrams_section(r, figs: Path, tabs: Path) -> list[str]:
    """The Drake diagrams (Graphviz) and the artifacts of the run."""
    L: list[str] = []
    L += [
        "## The Drake diagrams",
        "",
        "Pictures drawn by Graphviz from each diagram's own `GetGraphvizString()`.",
        "",
    ]
    for name, ctl in (("preview_loop", r.design), ("inversion_loop", r.pid)):
        loop = build_tracking_loop(ctl, r.truth, r.estimate)
        files = write_diagram_graphviz(loop.diagram, figs / f"{name}.dot")
        if files.get("png") is not None:
            L += [f"![{name}](figures/{Path(files['png']).name})", ""]
        L += [f"Graphviz source: [figures/{name}.dot](figures/{name}.dot)", ""]

    L += [
        "## Artifacts",
        "",
        "- `model.json`: the identified model (format `elastic-hinf/identified-model`).",
        "- `design.json`: the discrete controllers (format `elastic-hinf/controller`).",
        "- `data/`: the identification data folder (manifest.json + one CSV per experiment).",
        "- `tables/*.csv`: every table above.",
        "",
    ]
    return L


def write_report(out_dir, r, wall_time_s: float) -> Path:
    """Write ``report.md``, ``figures/`` and ``tables/`` for the results ``r`` of ``run_all``."""
    out = Path(out_dir)
    figs = out / "figures"
    tabs = out / "tables"
    figs.mkdir(parents=True, exist_ok=True)
    tabs.mkdir(parents=True, exist_ok=True)
    s = r.settings
    L: list[str] = []
    L += ["# elastic-hinf: reproduction of Makarov et al. (2016) on the built-in ASSIST-like arm", ""]
    if s.quick:
        L += [
            "> **Quick run** (`--quick`): 3 identification configurations, 3 realizations, "
            f"{s.frequency_sets} frequency-domain and {s.time_sets} time-domain Monte Carlo sets. "
            "Numbers are indicative; run without `--quick` for the full study.",
            "",
        ]
    L += [
        f"Generated {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')} by "
        f"`elastic-hinf reproduce{' --quick' if s.quick else ''} --seed {s.seed}`; Python "
        f"{platform.python_version()}; total wall time {wall_time_s:.1f} s.",
        "",
    ]
    L += [
        "Seeds: measurement noise, multisine phases and Monte Carlo sets all use seed "
        f"**{s.seed}** (set k of a campaign is drawn from `default_rng([{s.seed}, k])`).",
        "",
    ]
    L += ["## Run time per stage", ""]
    L += _table(["stage", "wall time (s)"], [[k, v] for k, v in r.timer.stages.items()])
    _csv(tabs / "stage_times.csv", ["stage", "wall_time_s"], list(r.timer.stages.items()))
    for section in (_arm_section, _identification_section, _design_section, _experiments_section,
                    _monte_carlo_section, _differences_section, _diagrams_section):
        L += section(r, figs, tabs)
    (out / "settings.json").write_text(
        json.dumps(
            {"quick": s.quick, "seed": s.seed, "anticipation": s.anticipation, "structure": s.structure,
             "stages_s": r.timer.stages},
            indent=2,
        )
    )
    path = out / "report.md"
    path.write_text("\n".join(L) + "\n")
    return path
