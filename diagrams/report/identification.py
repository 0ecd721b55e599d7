"""The report's Section III: identification (Fig. 2, the grey-box fit, W_Delta)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design import paper
from diagrams.identification.plots import fig2_data, fig2_plot, uncertainty_data, uncertainty_plot
from diagrams.plotting import save_figure
from diagrams.report.tables import report_table


def identification_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section III: identification (Fig. 2, the grey-box fit, W_Delta)."""
    s = r.scenario
    plan = s.excitation_plan()  # the plan reproduce ran
    L: list[str] = []
    model = r.model
    fig2 = fig2_plot(fig2_data(model))
    save_figure(fig2, figs / "fig2_frf.png")
    save_figure(uncertainty_plot(uncertainty_data(model)), figs / "w_delta.png")
    L += [
        "## Section III: frequency-domain identification",
        "",
        f"{len(model.configurations)} configurations x {plan.n_realizations} realizations x {plan.n_joints} "
        f"joints ({s.periods} periods each, the first discarded as transient) of odd random-phase "
        f"multisines (N_p = {plan.period_samples}, Ts = {plan.sample_time * 1e3:g} ms, "
        f"{plan.f_min:g}-{plan.f_max:g} Hz) in "
        "closed loop under the PD F_ident, written to `data/` in the documented file format and read back "
        "from the files.",
        "",
        *_data_checks(model),
        "![Fig. 2: FRF, sigma and fitted G_0](figures/fig2_frf.png)",
        "",
        "![Delta_G and W_Delta](figures/w_delta.png)",
        "",
    ]
    return L + _parameter_table(r, tabs)


def _data_checks(model) -> list[str]:
    """The weighted residual test of the fit (:func:`design.identification.checks.fit_residual`),
    one paragraph; none for a model file written before the test."""
    md = model.metadata
    if "fit_residual" not in md:
        return []
    values = ", ".join(f"{v:.3g}" for v in md["fit_residual"])
    return [f"The identification checked its data (realizations distinct, every file the loop of the PD "
            f"F_ident, a nonzero noise estimate) and its fit: the weighted residual of the fitted K, F_v, "
            f"F_vm at the measured FRF (the median log-magnitude misfit over its variance, 0.45 within "
            f"the noise) "
            f"is {values} per configuration, at most {md['fit_residual_limit']:g} accepted.", ""]


def _parameter_table(r, tabs: Path) -> list[str]:
    """The grey-box estimates of K, F_v, F_vm beside the truth and the paper's values."""
    model = r.model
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
                    paper.ELASTIC[field_name][i],
                    true[i],
                    est[i],
                    se[i],
                    100 * (est[i] - true[i]) / true[i],
                ]
            )
    header = ["parameter", "paper (identified)", "our truth", "our estimate", "std. error", "error (%)"]
    return (["Grey-box fit at the nominal configuration (eqs (15)-(16)):", ""]
            + report_table(tabs / "identified_parameters.csv", header, ident_rows))
