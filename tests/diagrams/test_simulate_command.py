"""``elastic-hinf simulate`` on a controller file (the TEST-ONLY fixture design written in the
version-1 format, which still loads)."""

import json

import numpy as np

from diagrams.cli import main
from tests.support.fixture_design import fixture_design


def _write_controller_file(path):
    des = fixture_design()

    def mats(s):
        return {k: np.asarray(getattr(s, k), dtype=float).tolist() for k in "ABCD"}

    doc = {"format": "elastic-hinf/controller", "version": 1, "sample_time": des.sample_time,
           "anticipation_samples": des.anticipation_samples,
           "law": "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by "
                  "anticipation_samples",
           "joints": [{"feedback": mats(fb), "feedforward": mats(ff), "margins": {},
                       "gamma": {}, "weights": {}}
                      for fb, ff in zip(des.feedback, des.feedforward, strict=True)]}
    path.write_text(json.dumps(doc))


def test_simulate_writes_metrics_figures_and_diagrams(tmp_path, capsys):
    design = tmp_path / "design.json"
    _write_controller_file(design)
    out = tmp_path / "out"
    assert main(["simulate", str(design), "--out", str(out), "--experiments", "3"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert {r["controller"] for r in metrics["experiment_3"]} == {"preview_hinf", "inversion_based"}
    assert all(0.0 < r["settling_time"] < 2.0 for r in metrics["experiment_3"])
    assert (out / "figures" / "fig12_output_step.png").stat().st_size > 10_000
    assert "preview_controller" in (out / "diagrams" / "preview_hinf_loop.dot").read_text()
    assert "Joint 1" in capsys.readouterr().out


def test_simulate_rejects_bad_experiment_list(tmp_path, capsys):
    design = tmp_path / "design.json"
    _write_controller_file(design)
    assert main(["simulate", str(design), "--out", str(tmp_path), "--experiments", "4"]) == 2
    assert "--experiments" in capsys.readouterr().err


def test_issue12_simulate_refuses_an_anticipation_longer_than_the_experiments(tmp_path, capsys):
    # Na = 100000 samples (400 s) once gave max |e| ~ 1e-15: the reference never reached the loop.
    # Now the file is refused on loading (Na above design.paper.MAX_ANTICIPATION), and a horizon
    # within that limit but longer than an experiment (Na = 30 at Ts = 0.1 s: 3 s) by simulate.
    design = tmp_path / "design.json"
    _write_controller_file(design)
    doc = json.loads(design.read_text())
    cases = ((100000, doc["sample_time"], "anticipation_samples 100000 samples exceeds the largest"),
             (30, 0.1, "anticipation_samples 30 (3 s) is not shorter than the shortest experiment (2.5 s)"))
    for na, ts, message in cases:
        doc["anticipation_samples"], doc["sample_time"] = na, ts
        design.write_text(json.dumps(doc))
        assert main(["simulate", str(design), "--out", str(tmp_path / "out"), "--experiments", "3"]) == 2
        err = capsys.readouterr().err
        assert message in err, err


def test_issue12_design_refuses_a_huge_anticipation_before_any_work(tmp_path, capsys):
    from design.paper import MAX_ANTICIPATION
    from diagrams.design_inputs import exact_identified_model

    model = tmp_path / "model.json"
    exact_identified_model().save(model)
    assert main(["design", str(model), "--out", str(tmp_path / "d.json"), "--anticipation", "100000"]) == 2
    assert f"exceeds the largest accepted, {MAX_ANTICIPATION}" in capsys.readouterr().err


def test_issue12_simulate_refuses_an_arm_with_another_joint_count(tmp_path, capsys):
    from systems.arm_parameters import ArmParameters, assist_arm

    design = tmp_path / "design.json"
    _write_controller_file(design)
    a = assist_arm()
    three = ArmParameters(*[v + v[-1:] for v in (a.link_lengths, a.masses, a.centers_of_mass, a.inertias,
                                                 a.rotor_inertias, a.stiffness, a.link_friction,
                                                 a.motor_friction)])
    arm = tmp_path / "arm3.json"
    three.save(arm)
    assert main(["simulate", str(design), "--out", str(tmp_path / "out"), "--arm", str(arm)]) == 2
    assert "arm3.json has 3 joints, the controller file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_simulate_keeps_the_payload_the_arm_carries(tmp_path):
    """An ``--arm`` with 0.5 kg mounted: the nominal case of experiment 1 runs that arm as it is
    and the payload case adds 1 kg (1.5 kg in all). It once replaced the arm's payload (0 kg, then
    1 kg), a plausible wrong answer for every arm with a mounted payload. Reference: the same loop
    run here on the arm with 0.5 kg and 1.5 kg (max |e| equal to rounding)."""
    from diagrams.experiments import build_tracking_loop, run_tracking
    from systems.arm_parameters import assist_arm

    design = tmp_path / "design.json"
    _write_controller_file(design)
    arm = assist_arm().with_payload(0.5)
    arm_path = tmp_path / "arm.json"
    arm.save(arm_path)
    out = tmp_path / "out"
    args = ["simulate", str(design), "--arm", str(arm_path), "--out", str(out), "--experiments", "1"]
    assert main(args) == 0
    got = json.loads((out / "metrics.json").read_text())["experiment_1"]
    law = fixture_design()
    for total, key in ((0.5, "preview_hinf_0kg"), (1.5, "preview_hinf_1kg")):
        ref = run_tracking(build_tracking_loop(law, arm), arm.with_payload(total))
        for part, rows in ref.metrics.items():
            for mine, theirs in zip(got[key][part], rows, strict=True):
                np.testing.assert_allclose(mine["max_abs_error"], theirs.max_abs_error, rtol=1e-9)


def test_simulate_runs_the_experiments_of_a_scenario_file(tmp_path, capsys):
    """``--scenario`` with the output step halved (0.05 rad): experiment 3's peak on the other
    joint halves too, to first order (measured ratios 0.488 preview, 0.500 inversion-based;
    asserted 0.5 within 5 %), against the built-in scenario's run. A scenario at another sample
    time is refused."""
    from diagrams.scenario import Scenario

    design = tmp_path / "design.json"
    _write_controller_file(design)
    doc = Scenario().to_dict()
    doc["experiments"]["output_step"]["amplitude"] = 0.05
    half = tmp_path / "half.json"
    half.write_text(json.dumps(doc))
    peaks = []
    for k, extra in enumerate(([], ["--scenario", str(half)])):
        out = tmp_path / f"out{k}"
        assert main(["simulate", str(design), "--out", str(out), "--experiments", "3", *extra]) == 0
        rows = json.loads((out / "metrics.json").read_text())["experiment_3"]
        peaks.append({r["controller"]: r["peak_other_joint"] for r in rows})
    for kind in ("preview_hinf", "inversion_based"):
        np.testing.assert_allclose(peaks[1][kind] / peaks[0][kind], 0.5, rtol=0.05)
    doc["sample_time"] = 0.002
    other = tmp_path / "other.json"
    other.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["simulate", str(design), "--out", str(tmp_path / "o3"), "--scenario", str(other)]) == 2
    assert "sample_time 0.002 s differs from the controller file's 0.004 s" in capsys.readouterr().err
