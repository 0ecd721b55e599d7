"""The report's Section II / III-C: the arm and its compensated model G(s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from diagrams.model_report import model_response, plot_model_bode, write_resonance_table
from diagrams.report.tables import markdown_table


def arm_section(r, figs: Path, tabs: Path) -> list[str]:
    """Section II / III-C: the arm and G(s) at the identification configurations."""
    s = r.scenario
    L: list[str] = []
    m = model_response(r.truth, s.identification_configurations)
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
    L += markdown_table(list(rows[0]), [list(x.values()) for x in rows])
    L += [
        f"First resonance {first[0]:.2f} Hz at (0, 0), spread {np.ptp(first):.2f} Hz over the configurations "
        "(paper: centred around 6 Hz, ca. 1 Hz dispersion); second resonance "
        f"{m.resonances_hz[:, 1].min():.1f}-{m.resonances_hz[:, 1].max():.1f} Hz (paper: 13-30 Hz).",
        "",
    ]
    return L
