"""The reproduction report: Markdown + PNG figures + CSV tables, ours beside the paper's numbers.

Every number in ``report.md`` is computed in the run that writes it (:mod:`diagrams.reproduce`);
the paper's values are quoted constants with their table or section. One module per section of
the report, in its order: :mod:`~diagrams.report.overview` (title, run, stage times),
:mod:`~diagrams.report.arm` (Section II), :mod:`~diagrams.report.identification` (Section III),
:mod:`~diagrams.report.design` (Section IV-A, Table I), :mod:`~diagrams.report.experiments`
(Section IV-B, with :mod:`~diagrams.report.tradeoff`), :mod:`~diagrams.report.monte_carlo`
(Section V, Table II), :mod:`~diagrams.report.differences` (where we differ from the paper) and
:mod:`~diagrams.report.drake_diagrams` (the diagrams, the artifacts);
:mod:`~diagrams.report.tables` formats numbers and writes the Markdown and CSV tables.
"""

from __future__ import annotations

import json
from pathlib import Path

from diagrams.report.arm import arm_section
from diagrams.report.design import design_section
from diagrams.report.differences import differences_section
from diagrams.report.drake_diagrams import diagrams_section
from diagrams.report.experiments import experiments_section
from diagrams.report.identification import identification_section
from diagrams.report.monte_carlo import monte_carlo_section
from diagrams.report.overview import overview_section

__all__ = ["write_report"]

SECTIONS = (arm_section, identification_section, design_section, experiments_section,
            monte_carlo_section, differences_section, diagrams_section)
"""The sections after the overview, in the report's order; each ``(r, figs, tabs) -> lines``."""


def write_report(out_dir, r, wall_time_s: float) -> Path:
    """Write ``report.md``, ``figures/`` and ``tables/`` for the results ``r`` of ``run_all``."""
    out = Path(out_dir)
    figs = out / "figures"
    tabs = out / "tables"
    figs.mkdir(parents=True, exist_ok=True)
    tabs.mkdir(parents=True, exist_ok=True)
    s = r.scenario
    L = overview_section(r, tabs, wall_time_s)
    done = getattr(r, "report_lines", {})  # sections already written, e.g. beside other stages
    for section in SECTIONS:
        L += done[section.__name__] if section.__name__ in done else section(r, figs, tabs)
    (out / "settings.json").write_text(
        json.dumps(
            {"quick": s.quick, "seed": s.seed, "anticipation": s.anticipation, "structure": s.structure,
             "stages_s": r.timer.stages, "scenario": s.to_dict()},
            indent=2,
        )
    )
    path = out / "report.md"
    path.write_text("\n".join(L) + "\n")
    return path
