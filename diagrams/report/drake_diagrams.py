"""The report's closing sections: the Drake diagrams (Graphviz) and the artifacts of the run."""

from __future__ import annotations

from pathlib import Path

from diagrams.experiments import build_tracking_loop
from diagrams.graphviz import write_diagram_graphviz


def diagrams_section(r, figs: Path, tabs: Path) -> list[str]:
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
