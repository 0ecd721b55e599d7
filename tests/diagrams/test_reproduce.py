"""``elastic-hinf reproduce --quick`` end to end: every file the report links to exists."""

import json
import re

import pytest

from design.controller_file import load_controllers
from design.identified_model import IdentifiedModel
from diagrams.cli import main


@pytest.mark.slow
def test_reproduce_quick_writes_every_linked_file(tmp_path):
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out), "--quick", "--seed", "3", "--quiet"]) == 0
    report = (out / "report.md").read_text()
    assert "Quick run" in report and "--seed 3" in report
    # the design is the route of `elastic-hinf design`, verified against the spec in the report
    # the built-in arm designed from its own identified model meets the default spec (measured:
    # also with the full 7-configuration campaign, `reproduce --seed 0`; docs/design.md)
    assert "Spec verification of the structured H_fb (default spec, 3 identified configurations): " \
        "every target met." in report
    assert "(ours, structured)" in report and "(ours, four-block)" in report
    links = re.findall(r"\]\(((?:figures|tables)/[^)]+)\)", report)
    assert len(links) >= 15
    for link in links:
        assert (out / link).is_file() and (out / link).stat().st_size > 0, link
    for name in ("table2.csv", "table1_margins.csv", "experiment1_metrics.csv", "identified_parameters.csv"):
        assert (out / "tables" / name).stat().st_size > 50
    assert (out / "data" / "manifest.json").is_file()
    model = IdentifiedModel.load(out / "model.json")
    assert len(model.configurations) == 3
    design = load_controllers(out / "design.json")
    assert design.anticipation_samples == 7
    settings = json.loads((out / "settings.json").read_text())
    assert settings["quick"] is True and settings["seed"] == 3
    # every Markdown table row has as many cells as its header
    for block in re.findall(r"((?:^\|.*\|\n)+)", report, flags=re.M):
        rows = [re.split(r"(?<!\\)\|", line)[1:-1] for line in block.strip().splitlines()]
        assert len({len(r) for r in rows}) == 1, block[:200]


def test_reproduce_rejects_a_negative_seed(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--seed", "-1"]) == 2
    assert "--seed must be >= 0" in capsys.readouterr().err
