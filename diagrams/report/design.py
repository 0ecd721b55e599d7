"""The report's Section IV-A: the design, Table I, the spec verification, nominal tracking."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from design import paper
from design.analysis.margins import PAPER_TABLE_I
from design.analysis.spec import DesignSpec
from diagrams.report.tables import margin_row, report_table


def design_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section IV-A: the design, Table I, the spec verification, tracking."""
    return (_table_one(r, tabs) + _verification(r) + _orders_and_gamma(r.design, tabs)
            + _coupled_feedforward(r.design) + _nominal_tracking(r.design, tabs))


def _table_one_rows(r) -> list[list]:
    """Table I rows: every H_fb of the run beside the paper's, then the PID's R(z)."""
    t1_rows = []
    for i, j in enumerate(r.design.joints):
        t1_rows.append(margin_row(f"H_fb joint {i + 1} (ours, structured)", j.margins))
        t1_rows.append(margin_row(f"H_fb joint {i + 1} (ours, worst over configurations)",
                                  r.verification.worst(i)))
        t1_rows.append(margin_row(f"H_fb joint {i + 1} (paper)", PAPER_TABLE_I[i]))
    for label, d in (("four-block", r.design_four_block), ("four-block, FRF-based W_Delta", r.design_frf)):
        if hasattr(d, "joints"):  # else the route's failure (diagrams.reproduce.RouteFailure)
            t1_rows += [margin_row(f"H_fb joint {i + 1} (ours, {label})", j.margins)
                        for i, j in enumerate(d.joints)]
    t1_rows += [margin_row(f"PID R joint {i + 1} (ours, on G')", mg) for i, mg in enumerate(r.pid_margins)]
    return t1_rows


def _table_one(r, tabs: Path) -> list[str]:
    """The section's heading and Table I (``table1_margins.csv``)."""
    t1_rows = _table_one_rows(r)
    ts, na = r.design.sample_time, r.design.anticipation_samples
    header = [
        "controller",
        "PM (deg)",
        "crossover (Hz)",
        "GM (dB)",
        "delay margin (samples)",
        "max |S_y| (dB)",
        "max |T_y| (dB)",
    ]
    return [
        "## Section IV-A: H-infinity design (Table I)",
        "",
        f"Every controller of the run is discrete at Ts = {ts!r} s (the scenario's sample time, the "
        f"rate of the identification data) with a preview horizon of Na = {na} samples ({na * ts:g} s). "
        "Discrete controllers on the nominal identified model (ZOH G~_0i with the Tustin H_fb). "
        "'structured' is the default of `elastic-hinf design`: a fixed-structure H_fb tuned against "
        f"{spec_name(r.scenario.spec)} on the identified configurations (docs/design.md, 'Structured H_fb'); "
        "its worst row is the worst value over those configurations. 'four-block' is the paper's "
        "synthesis with the hand-tuned weights, on the model's W_Delta (the bound of the "
        "per-configuration grey-box models' spread); the rows 'FRF-based W_Delta' are the same weights "
        "designed with the Section III-D bound from the measured FRFs (shown above), whose "
        "noise-inflated high-frequency part degrades the loops. The PID rows are the inversion-based "
        "controller's R(z) on the nominal arm G' (Section V-A: gains chosen to approach H_fb's "
        "robustness and bandwidth).",
        "",
    ] + _route_failures(r) + report_table(tabs / "table1_margins.csv", header, t1_rows)


def _route_failures(r) -> list[str]:
    """A paragraph per four-block design the run could not make (its rows are left out)."""
    out = []
    for label, d in (("", r.design_four_block), (" with the FRF-based W_Delta", r.design_frf)):
        reason = getattr(d, "reason", None)
        if reason is not None:
            out += [f"The paper's four-block route{label} could not be designed on this model: {reason}. "
                    "Its rows (and, on the model's W_Delta, its Table II row) are left out.", ""]
    return out


def spec_name(spec, article: bool = True) -> str:
    """"the default spec", or the run's spec with the values it changes (``article``: with "the")."""
    default = DesignSpec()
    changed = [f"{f.name} {getattr(spec, f.name):g}" for f in fields(DesignSpec)
               if getattr(spec, f.name) != getattr(default, f.name)]
    name = ("default spec" if not changed else
            "the scenario's spec (" + ", ".join(changed) + " changed from the default)")
    return name if not article or changed else "the " + name


def _verification(r) -> list[str]:
    """The structured H_fb's spec verification: every miss, the MIMO decay and settling."""
    v = r.verification
    L = ["", f"Spec verification of the structured H_fb ({spec_name(r.scenario.spec, article=False)}, "
         f"{len(v.margins)} identified "
         "configurations): "
         + ("every target met." if v.met else f"{len(v.misses)} target(s) missed:"), ""]
    L += [f"- {m.describe(r.model.configurations)}" for m in v.misses]
    L += ["", "MIMO loop: slowest decay above 1 Hz " + ", ".join(f"{x:.3g}" for x in v.min_decay_rate)
          + " 1/s; step input-disturbance settling " + ", ".join(f"{t:.3g}" for t in v.settling_time_s)
          + " s.", ""]
    return L


def _orders_and_gamma(d, tabs: Path) -> list[str]:
    """The controllers' orders and gammas beside the paper's (``design_orders_gamma.csv``)."""
    g_rows = []
    for i, j in enumerate(d.joints):
        g_rows.append(
            [
                f"joint {i + 1}",
                j.gamma.get("feedback_continuous"),
                j.gamma.get("feedback_discrete"),
                paper.GAMMA_DISCRETE[i],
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
    orders = paper.ORDERS
    return [
        f"Orders and gamma (paper: H_fb {orders['feedback'][0]} -> {orders['feedback'][1]}, "
        f"H_ff {orders['feedforward'][0]} -> {orders['feedforward'][1]}; "
        "gamma itself is no target: "
        "scaling the weights scales it):",
        "",
    ] + report_table(tabs / "design_orders_gamma.csv", header, g_rows)


def _coupled_feedforward(d) -> list[str]:
    """The coupled H_ff's orders and gamma (nothing for per-joint H_ff)."""
    if d.coupled is None:
        return []
    return [f"Coupled H_ff (one {len(d.joints)} x {len(d.joints)} system on the full G_0, "
            f"docs/design.md 'Coupled preview H_ff'): synthesis order {d.coupled.full.nstates}, "
            f"reduced to {d.coupled.discrete.nstates} (automatic order; the per-joint orders sum to "
            f"{sum(j.feedforward.nstates for j in d.joints)}), gamma "
            f"{d.coupled.synthesis.gamma_verified:.3g} with each joint's weights divided by its "
            "per-joint gamma (" + ", ".join(f"{g:.3g}" for g in d.coupled.joint_levels) + ").", ""]


def _nominal_tracking(d, tabs: Path) -> list[str]:
    """Nominal linear steady-state error amplitudes per joint (``nominal_tracking.csv``)."""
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
    return (["Nominal linear steady-state error amplitudes (discrete loop):", ""]
            + report_table(tabs / "nominal_tracking.csv", header, tr_rows))
