"""The report's load drop against the margins (:mod:`diagrams.load_drop_tradeoff`)."""

from __future__ import annotations

from diagrams.load_drop_tradeoff import plot_tradeoff
from diagrams.load_drop_tradeoff import summary as tradeoff_summary
from diagrams.report.tables import report_table


def tradeoff_section(points, figs, tabs) -> list[str]:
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
    out += report_table(tabs / "fig9_tradeoff.csv", header, [[r[k] for k in header] for r in rows])
    return out + [""] + [f"- {line}." for line in tradeoff_summary(points)] + [""]
