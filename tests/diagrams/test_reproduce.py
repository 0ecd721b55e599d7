"""``elastic-hinf reproduce --quick`` end to end: every file the report links to exists, and the
coupled preview H_ff's experiment-1 targets (issue 10) on the nonlinear arm."""

import csv
import json
import re

import numpy as np
import pytest

from design.analysis.spec import DesignSpec
from design.control.controller_file import load_controllers
from design.identification.model import IdentifiedModel
from diagrams.cli import main


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "run"
    assert main(["reproduce", "--out", str(out), "--quick", "--seed", "3", "--quiet"]) == 0
    return out


def _versus_inversion(out) -> dict:
    """{(controller, payload, part): [ratio joint 1, ratio joint 2]} from the report's table."""
    rows = list(csv.reader(open(out / "tables" / "experiment1_versus_inversion.csv")))
    table = {}
    for r in rows[1:]:
        table.setdefault((r[0], float(r[2]), r[3]), []).append(float(r[5]))
    return table


COUPLED, PER_JOINT = "preview H-inf", "preview H-inf, per-joint H_ff (paper)"


@pytest.mark.slow
def test_coupled_preview_beats_the_inversion_based_loop_at_high_frequency(quick_run):
    """Nominal arm, designed from the identified model: the coupled preview loop's max |e| on the
    2 Hz part is below 0.7x the perfect-model inversion-based loop's (measured 0.14 / 0.14 with the
    spec's soft decay goal), the 0.2 Hz part of joint 1 within 2x (0.64), and the paper's per-joint
    H_ff (Fig. 4 as published, without the remainder feedforward) is worse on both parts and joints
    (measured 4.22 / 70.2 low, 3.43 / 6.65 high)."""
    t = _versus_inversion(quick_run)
    assert max(t[(COUPLED, 0.0, "high")]) <= 0.7, t
    assert t[(COUPLED, 0.0, "low")][0] <= 2.0, t
    for part in ("low", "high"):
        assert all(c < p for c, p in zip(t[(COUPLED, 0.0, part)], t[(PER_JOINT, 0.0, part)], strict=True)), t


@pytest.mark.slow
def test_coupled_preview_low_part_within_twice_the_inversion_based_loop(quick_run):
    """Issue 10's nominal low-part target, per joint: <= 2x the perfect-model inversion-based loop.
    Measured 0.64 / 0.81 with the nonlinear remainder feedforward of the coupled loop (1.42 /
    2.97 without it: the excess was second order in the amplitude,
    tests/diagrams/test_tracking_nonlinearity.py)."""
    assert max(_versus_inversion(quick_run)[(COUPLED, 0.0, "low")]) <= 2.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="issue 10's payload target (high part <= 0.7x the inversion-"
                   "based loop with the same 1 kg) is missed: 1.08 / 1.23 measured; the payload's model "
                   "error reaches e through S_y of the feedback, which no feedforward changes; the PID "
                   "rejects torque disturbances 1.9x / 1.6x better at 2 Hz (docs/design.md)")
def test_coupled_preview_with_payload_beats_the_inversion_based_loop(quick_run):
    assert max(_versus_inversion(quick_run)[(COUPLED, 1.0, "high")]) <= 0.7


LOAD_DROP_TARGETS_S = {0.0: 1.3, 1.0: 2.6}
"""Fig. 9 targets of the design issue (5 % settling of the 1 kg load drop on the nonlinear arm, s):
1.3 s nominal, and faster than the 2.6 s measured before with 1 kg kept on. The nominal 1.3 s
holds when the search reaches the spec's soft decay goal (measured 1.224 s); docs/testing.md."""

DECAY_SETTLING_SLACK = 1.05
"""Room on the decay bound of the nominal load drop's settling, ln(20) / (slowest verified decay):
the load drop runs at a configuration between the identified ones (measured 1.416 s against
ln(20) / 2.12 = 1.413 s when the soft decay goal was missed, on a machine whose search path missed
it). When the soft goal is reached the slowest pole no longer sets the settling alone (measured
1.228 s at a verified decay of 2.62 1/s, against ln(20) / 2.62 = 1.143 s): the 1.3 s target holds
then instead."""


def _slowest_verified_decay(out) -> float:
    """The slowest MIMO decay rate (1/s) over the identified configurations, as the report prints
    the structured H_fb's spec verification."""
    line = re.search(r"MIMO loop: slowest decay above 1 Hz ([^;]*) 1/s;", (out / "report.md").read_text())
    return min(float(x) for x in line.group(1).split(","))


@pytest.mark.slow
def test_load_drop_meets_the_fig_9_targets(quick_run):
    """What the spec guarantees on every search path: the nominal load drop settles within 1.3 s
    when the soft decay goal was reached, else within ln(20) / (the slowest verified decay); the
    1 kg-kept-on one within 2.6 s."""
    rows = list(csv.DictReader(open(quick_run / "tables" / "experiment2_load_drop.csv")))
    settle = {float(r["payload kept on (kg)"]): float(r["5 % settling time (s)"])
              for r in rows if r["controller"] == COUPLED}
    assert set(settle) == set(LOAD_DROP_TARGETS_S)
    decay = _slowest_verified_decay(quick_run)
    spec = DesignSpec()  # the quick run's: the default spec
    assert decay >= spec.min_decay_rate * (1 - 5e-3), decay  # the hard bound (3 digits in the report)
    if decay >= spec.soft_decay_rate:  # the soft goal, reached: the Fig. 9 target
        assert settle[0.0] <= LOAD_DROP_TARGETS_S[0.0], (settle, decay)
    else:  # missed: the slowest pole sets the settling
        assert settle[0.0] <= DECAY_SETTLING_SLACK * np.log(20) / decay, (settle, decay)
    assert settle[1.0] <= LOAD_DROP_TARGETS_S[1.0], settle


@pytest.mark.slow
def test_reproduce_quick_writes_every_linked_file(quick_run):
    out = quick_run
    report = (out / "report.md").read_text()
    assert "Quick run" in report and "--seed 3" in report
    # the installed versions the numbers depend on, as the packages themselves report them
    import control
    import numpy
    import scipy
    assert f"numpy {numpy.__version__}, scipy {scipy.__version__}, control {control.__version__}" in report
    # the design is the route of `elastic-hinf design`, verified against the spec in the report
    # the built-in arm designed from its own identified model meets the default spec (measured:
    # also with the full 7-configuration campaign, `reproduce --seed 0`; docs/design.md)
    assert "Spec verification of the structured H_fb (default spec, 3 identified configurations): " \
        "every target met." in report
    assert "(ours, structured)" in report and "(ours, four-block)" in report
    # Table II of the paper's own route (four-block H_fb, per-joint H_ff) on the same sets
    table2 = list(csv.reader(open(out / "tables" / "table2.csv")))
    assert [r[0].split(",")[0] for r in table2[1:]] == ["inversion-based (PID)", "preview H-inf",
                                                         "preview H-inf"]
    assert "the paper's route (four-block H_fb" in table2[3][0]
    links = re.findall(r"\]\(((?:figures|tables)/[^)]+)\)", report)
    assert len(links) >= 15
    for link in links:
        assert (out / link).is_file() and (out / link).stat().st_size > 0, link
    for name in ("table2.csv", "table1_margins.csv", "experiment1_metrics.csv", "identified_parameters.csv"):
        assert (out / "tables" / name).stat().st_size > 50
    assert (out / "data" / "manifest.json").is_file()
    model = IdentifiedModel.load(out / "model.json")
    assert len(model.configurations) == 3
    # the data beside the model, not the run's staging folder (which is renamed at the end)
    assert model.metadata["data_folder"] == "data" and (out / model.metadata["data_folder"]).is_dir()
    design = load_controllers(out / "design.json")
    assert design.anticipation_samples == 7
    settings = json.loads((out / "settings.json").read_text())
    assert settings["quick"] is True and settings["seed"] == 3 and settings["structure"] == "coupled"
    assert design.law.structure == "coupled"
    # every Markdown table row has as many cells as its header
    for block in re.findall(r"((?:^\|.*\|\n)+)", report, flags=re.M):
        rows = [re.split(r"(?<!\\)\|", line)[1:-1] for line in block.strip().splitlines()]
        assert len({len(r) for r in rows}) == 1, block[:200]


def test_reproduce_rejects_a_negative_seed(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--seed", "-1"]) == 2
    assert "--seed must be >= 0" in capsys.readouterr().err
    assert main(["reproduce", "--out", str(tmp_path), "--sets", "0"]) == 2
    assert "--sets must be >= 1, got 0" in capsys.readouterr().err


def test_stage_bar_counts_every_stage_and_prints_one_line_per_stage(capsys):
    from diagrams.reproduce import Timer

    timer = Timer(echo=True, expected=("identification", "design"))
    with timer.stage("identification"):
        pass
    timer.record("design", 1.25)
    assert timer._bar.n == 2 and timer._bar.total == 2
    timer.close()
    err = capsys.readouterr().err
    assert "reproduce: identification done in 0.0 s" in err and "reproduce: design done in 1.2 s" in err
    assert "reproduce stages" in err and "2/2" in err
    quiet = Timer(echo=False, expected=("identification",))
    quiet.record("identification", 1.0)
    assert quiet._bar is None and capsys.readouterr().err == ""
