"""The report's opening: title, how the run was made (quick, seed, versions) and its stage times."""

from __future__ import annotations

import datetime
import platform
from importlib import metadata
from pathlib import Path

from diagrams.report.tables import markdown_table, write_csv

NUMERIC_PACKAGES = ("numpy", "scipy", "control", "slycot", "drake")
"""The packages whose last bits a run's numbers depend on: the structured search follows its
rounding, so another version can give another design from the same seed (docs/design.md,
"Reproducibility across installs")."""


def package_versions() -> str:
    """``numpy 2.5.5, scipy 1.18.1, ...`` of :data:`NUMERIC_PACKAGES` as installed, and the
    OpenBLAS kernel family this CPU got (the same install rounds differently on another CPU)."""
    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"
    import numpy  # noqa: F401 - loads the OpenBLAS whose kernels are named

    from design.blas import blas_core

    core = blas_core()
    return ", ".join(f"{name} {version(name)}" for name in NUMERIC_PACKAGES) + (
        f" (OpenBLAS kernels {core})" if core else "")


def overview_section(r, tabs: Path, wall_time_s: float) -> list[str]:
    """The title, the run's command, date, Python version, wall time and seeds, and the time per
    stage (``stage_times.csv``)."""
    s = r.scenario
    L: list[str] = []
    L += ["# elastic-hinf: reproduction of Makarov et al. (2016) on the built-in ASSIST-like arm", ""]
    if s.quick:
        L += [
            f"> **Quick run** (`--quick`): {len(s.identification_configurations)} identification "
            f"configurations, {s.realizations} realizations, "
            f"{s.frequency_sets} frequency-domain and {s.time_sets} time-domain Monte Carlo sets. "
            "Numbers are indicative; run without `--quick` for the full study.",
            "",
        ]
    L += [
        f"Generated {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')} by "
        f"`elastic-hinf reproduce{' --quick' if s.quick else ''} --seed {s.seed}`; Python "
        f"{platform.python_version()}; {package_versions()}; total wall time {wall_time_s:.1f} s.",
        "",
    ]
    L += [
        "Seeds: measurement noise, multisine phases and Monte Carlo sets all use seed "
        f"**{s.seed}** (set k of a campaign is drawn from `default_rng([{s.seed}, k])`).",
        "",
    ]
    L += ["## Run time per stage", ""]
    L += markdown_table(["stage", "wall time (s)"], [[k, v] for k, v in r.timer.stages.items()])
    write_csv(tabs / "stage_times.csv", ["stage", "wall_time_s"], list(r.timer.stages.items()))
    return L
