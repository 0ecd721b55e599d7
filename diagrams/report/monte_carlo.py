"""The report's Section V: the Monte Carlo comparison (Table II, Figs 11-12)."""

from __future__ import annotations

from pathlib import Path

from diagrams.experiments import CONTROLLER_LABELS as LABEL
from diagrams.monte_carlo.plots import plot_fig11, plot_fig12, plot_sensitivity_envelopes
from diagrams.monte_carlo.studies import BAND_HZ, METHODS, PAPER_TABLE_II
from diagrams.report.tables import report_table


def monte_carlo_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section V: the Monte Carlo comparison (Table II, Figs 11-12)."""
    return _table_ii(r, figs, tabs) + _advantage(r.table2) + _time_domain(r, figs, tabs) + _failures(r)


PAPER_ROUTE_LABEL = "preview H-inf, the paper's route (four-block H_fb, per-joint H_ff)"
"""Table II's row of the paper's own design (``--feedback four-block --structure decentralized``)."""


def _table_ii_rows(t2, paper_route=None) -> list[list]:
    """Table II rows: per method, our worst / median / spread of the peaks beside the paper's; with
    ``paper_route`` (a Table II of the paper's design on the same sets), its preview row too."""
    rows2 = []
    methods = [(LABEL[c], c, t2.rows[c]) for c in METHODS]
    if paper_route is not None:
        row = paper_route.rows["preview_hinf"]
        unstable = row["S_max_db"]["unstable_sets"]
        tail = f", unstable in {unstable} of {paper_route.sets} sets" if unstable else ""
        label = PAPER_ROUTE_LABEL + tail
        methods.append((label, "preview_hinf", row))
    for label, c, row in methods:
        rows2.append(
            [
                label,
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
    return rows2


def _table_ii(r, figs: Path, tabs: Path) -> list[str]:
    """The section's heading, the uncertain sets and Table II (``table2.csv``)."""
    t2 = r.table2
    plot_sensitivity_envelopes(r.sensitivity_results, figs / "table2_envelopes.png")
    rows2 = _table_ii_rows(t2, r.table2_paper_route)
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
    L = [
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
    ] + report_table(tabs / "table2.csv", header, rows2)
    return L


def _advantage(t2) -> list[str]:
    """The preview H-inf advantage over the inversion-based loop in Table II, beside the paper's."""
    adv = t2.advantage_db
    inv_row, pre_row = t2.rows["inversion_based"], t2.rows["preview_hinf"]
    band_adv = {k: inv_row[f"{k}_band_db"]["worst"] - pre_row[f"{k}_band_db"]["worst"] for k in ("S", "T")}
    inv_p, pre_p = PAPER_TABLE_II["inversion_based"], PAPER_TABLE_II["preview_hinf"]
    paper_adv = {k: inv_p[f"{k}_max_db"] - pre_p[f"{k}_max_db"] for k in ("S", "T")}
    return [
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


def _time_domain(r, figs: Path, tabs: Path) -> list[str]:
    """Figs 11-12 and their tables over the time-domain sets (nothing if no set succeeded)."""
    outcomes = [o for o in r.time_outcomes if o is not None]
    if not outcomes:
        return []
    plot_fig11(outcomes, figs / "fig11_tracking_mc.png")
    plot_fig12(outcomes, figs / "fig12_output_step_mc.png")
    L = [
        "### Figs 11-12 (nonlinear simulations over the time-domain sets)",
        "",
        "![Fig. 11](figures/fig11_tracking_mc.png)",
        "",
        "![Fig. 12](figures/fig12_output_step_mc.png)",
        "",
    ]
    return L + _time_domain_tracking(r, tabs) + _time_domain_output_step(r, tabs)


def _time_domain_tracking(r, tabs: Path) -> list[str]:
    """Median and worst tracking errors over the sets (``time_domain_tracking.csv``)."""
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
    return report_table(tabs / "time_domain_tracking.csv", header, td_rows)


def _time_domain_output_step(r, tabs: Path) -> list[str]:
    """Settling and overshoot after the output step over the sets, and the 1 s target
    (``time_domain_output_step.csv``)."""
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
    L = report_table(tabs / "time_domain_output_step.csv", header, st_rows)
    ok = r.time_summary["preview_hinf"]["step_settling_s"]
    return L + [
        "Target: the disturbance settles (5 %) within 1 s for every set with the preview H-inf "
        "controller: "
        f"{ok['within_1s']} of {ok['sets']} ({'met' if ok['within_1s'] == ok['sets'] else 'NOT met'}).",
        "",
    ]


def _failures(r) -> list[str]:
    """The Monte Carlo sets that failed, with their parameters and error."""
    if not (r.frequency_failures or r.time_failures):
        return []
    L = ["Failed sets (parameters and error):", ""]
    for f in list(r.frequency_failures) + list(r.time_failures):
        L += [f"- set {f.index}: {f.error} — `{f.item[:300]}`"]
    return L + [""]
