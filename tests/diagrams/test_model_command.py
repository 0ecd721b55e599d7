"""``elastic-hinf model`` writes the Bode plot and the resonance table of G(s)."""

import csv
import json

import numpy as np
import pytest

from diagrams.cli import main
from systems.arm_parameters import assist_arm


def test_model_command_writes_bode_and_resonance_table(tmp_path, capsys):
    assert main(["model", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "model_bode.png").stat().st_size > 10_000
    rows = list(csv.DictReader(open(tmp_path / "resonances.csv")))
    assert len(rows) == 7
    first = np.array([float(r["resonance_1_hz"]) for r in rows])
    anti = np.array([float(r["antiresonance_G11_1_hz"]) for r in rows])
    assert np.all(anti < first)
    assert "model_bode.png" in (tmp_path / "model.md").read_text()


def test_model_command_reads_an_arm_file_and_reports_bad_ones(tmp_path, capsys):
    arm = tmp_path / "arm.json"
    assist_arm().with_payload(1.0).save(arm)
    assert main(["model", "--out", str(tmp_path / "a"), "--arm", str(arm)]) == 0
    loaded = [float(r["resonance_1_hz"]) for r in csv.DictReader(open(tmp_path / "a" / "resonances.csv"))]
    assert loaded[0] < 5.72 - 0.1  # the payload arm, not the default one
    arm.write_text("{not json")
    assert main(["model", "--out", str(tmp_path / "b"), "--arm", str(arm)]) == 2
    assert "not valid JSON" in capsys.readouterr().err


@pytest.mark.parametrize("field, value, message", [
    # a stiffness of 1e-9 once ended in numpy's "inhomogeneous shape", masses of 1e300 kg in a Drake
    # RuntimeError traceback; both now name the arm's values
    ("stiffness", [1e-9, 645.0], "an elastic mode is lost; check the stiffness (1e-09, 645.0)"),
    ("masses", [1e300, 1.4], "cannot linearize the compensated arm at q0 = [0.0, 0.0] rad"),
])
def test_issue12_implausible_arms_get_one_line_naming_their_values(tmp_path, capsys, field, value, message):
    d = assist_arm().to_dict()
    d[field] = value
    arm = tmp_path / "arm.json"
    arm.write_text(json.dumps(d))
    assert main(["model", "--arm", str(arm), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()
