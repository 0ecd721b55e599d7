"""Number formatting, Markdown tables and CSV files shared by the report's sections."""

from __future__ import annotations

import csv
import math

import numpy as np

MARGIN_FIELDS = ("phase_margin_deg", "crossover_hz", "gain_margin_db", "delay_margin_samples",
                 "max_sensitivity_db", "max_complementary_db")
"""Table I's columns, in order."""


def fmt(x, digits=3):
    """A value as the report prints it: ``digits`` significant digits, "n/a" for None."""
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, (float, np.floating)):
        return (
            f"{x:.{digits}g}" if abs(x) < 1e-2 or abs(x) >= 1e4 else f"{x:.{digits}f}".rstrip("0").rstrip(".")
        )
    return str(x)


def cell(v) -> str:
    """A formatted Markdown table cell."""
    return fmt(v).replace("|", "\\|")  # a literal pipe would split the Markdown cell


def markdown_table(header, rows) -> list[str]:
    """The lines of a Markdown table, followed by an empty line."""
    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return lines + [""]


def margin_row(label: str, margins) -> list:
    """``margins``: a Margins, or a mapping of the same fields (Verification.worst)."""
    get = margins.get if isinstance(margins, dict) else lambda f: getattr(margins, f)
    return [label] + [get(f) for f in MARGIN_FIELDS]


def write_csv(path, header, rows) -> None:
    """Write ``header`` and ``rows`` to the CSV file ``path``."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def report_table(path, header, rows) -> list[str]:
    """A table of the report: ``header`` and ``rows`` written to the CSV file ``path`` and
    returned as the lines of its Markdown table."""
    write_csv(path, header, rows)
    return markdown_table(header, rows)
