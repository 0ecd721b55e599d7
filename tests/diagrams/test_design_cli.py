"""``elastic-hinf design`` (issue 4) on an identified model built from exact linearizations."""

import csv

import pytest

from design.controller_file import load_controllers
from diagrams.cli import main
from diagrams.design_inputs import exact_identified_model


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("model") / "model.json"
    exact_identified_model().save(p)
    return p


def test_design_command_writes_file_and_tables(model_file, tmp_path, capsys):
    out = tmp_path / "design.json"
    assert main(["design", str(model_file), "--out", str(out), "--anticipation", "5"]) == 0
    text = capsys.readouterr().out
    assert "Table I" in text and "paper" in text
    cf = load_controllers(out)
    assert cf.anticipation_samples == 5 and len(cf.joints) == 2
    assert cf.joints[0].feedback.A[0, 0] == 1.0
    rows = list(csv.DictReader(open(tmp_path / "design_margins.csv")))
    assert [r["source"] for r in rows] == ["ours", "paper", "ours", "paper"]
    assert float(rows[0]["phase_margin_deg"]) > 0
    tr = list(csv.DictReader(open(tmp_path / "design_tracking.csv")))
    assert len(tr) == 4 and all(float(r["preview"]) < float(r["feedback_only"]) for r in tr)


def test_design_command_config_errors(model_file, tmp_path, capsys):
    cfg = tmp_path / "w.json"
    cfg.write_text('{"joints": [{"k9": 1}, {}]}')
    assert main(["design", str(model_file), "--out", str(tmp_path / "d.json"), "--config", str(cfg)]) == 2
    assert "k9" in capsys.readouterr().err
