"""``elastic-hinf design`` on an identified model built from exact linearizations."""

import csv
import json
import re

import numpy as np
import pytest

from design.analysis.spec import DesignSpec
from design.control.controller_file import load_controllers
from diagrams.cli import main
from diagrams.commands.design import EXIT_TARGETS_MISSED
from diagrams.design_inputs import exact_identified_model


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("model") / "model.json"
    exact_identified_model().save(p)
    return p


def test_design_command_writes_file_and_tables(model_file, tmp_path, capsys):
    out = tmp_path / "design.json"
    status = main(["design", str(model_file), "--out", str(out), "--anticipation", "5",
                   "--feedback", "four-block", "--allow-missed-targets"])
    assert status == 0
    text = capsys.readouterr().out
    assert "Table I" in text and "paper" in text
    # the default H_ff is the coupled one; both structures' errors on the full G_0 are printed
    assert "coupled H_ff: " in text and "decentralized H_ff: 1.0 rad at 0.2 Hz" in text
    cf = load_controllers(out)
    assert cf.anticipation_samples == 5 and len(cf.joints) == 2 and cf.law.structure == "coupled"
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


def _relaxed_spec(path):
    """A spec every reasonable design meets: the exit status then depends on the verification only."""
    DesignSpec(phase_margin_deg=30.0, crossover_hz=5.0, gain_margin_db=3.0, delay_margin_samples=0.5,
               max_sensitivity_db=10.0, max_complementary_db=6.0, disk_margin=0.5, min_decay_rate=0.1,
               settling_time_s=2.9).save(path)
    return path


def test_design_exit_status_says_whether_the_spec_is_met(model_file, tmp_path, capsys):
    out = tmp_path / "design.json"
    relaxed = _relaxed_spec(tmp_path / "relaxed.json")
    # the feedforward structure does not enter the spec: the paper's per-joint H_ff is faster here
    per_joint = ["--structure", "decentralized"]
    assert main(["design", str(model_file), "--out", str(out), "--spec", str(relaxed), *per_joint]) == 0
    text = capsys.readouterr().out
    assert "every target met" in text and "candidates evaluated" in text
    tuning = json.loads((tmp_path / "design_tuning.json").read_text())
    assert tuning["score"] == 0.0 and len(tuning["shapes"]) == 2
    # a disk margin of 1.9 at every configuration is out of reach: the file is written, exit 3
    strict = tmp_path / "strict.json"
    strict.write_text(json.dumps({"disk_margin": 1.9}))
    out.unlink()
    # the exit status, not the search, is under test; --force replaces the first run's side files
    four_block = ["--feedback", "four-block", *per_joint, "--force"]
    assert main(["design", str(model_file), "--out", str(out), "--spec", str(strict), *four_block]) \
        == EXIT_TARGETS_MISSED
    text = capsys.readouterr().out
    assert out.exists() and "disk_margin" in text and "configuration 1 (q = +0, +0 rad)" in text
    assert main(["design", str(model_file), "--out", str(out), "--spec", str(strict), *four_block,
                 "--allow-missed-targets"]) == 0


def test_design_files_do_not_depend_on_the_workers(model_file, tmp_path, capsys):
    # the structured search's joints, the per-joint H_ff and the coupled H_ff's order candidates
    # on a worker process or here: the same four files, bit for bit
    relaxed = _relaxed_spec(tmp_path / "relaxed.json")
    files = ("design.json", "design_tuning.json", "design_margins.csv", "design_tracking.csv")
    runs = {}
    for workers in ("1", "2"):
        out = tmp_path / workers / "design.json"
        out.parent.mkdir()
        assert main(["design", str(model_file), "--out", str(out), "--spec", str(relaxed),
                     "--workers", workers, "--quiet"]) == 0
        runs[workers] = [(out.parent / f).read_bytes() for f in files]
    assert runs["1"] == runs["2"]
    assert main(["design", str(model_file), "--out", str(tmp_path / "d.json"), "--workers", "0"]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err


@pytest.mark.slow
def test_infeasible_sample_time_gets_a_clear_message_and_the_exit_status(tmp_path, capsys):
    # a model identified at Ts = 20 ms: the Nyquist frequency is 25 Hz, so a 20 Hz crossover with
    # 65 deg of phase margin and 1.5 samples (30 ms) of delay margin cannot coexist with the ZOH lag
    # (w Ts/2 = 72 deg at 20 Hz)
    model = tmp_path / "model_20ms.json"
    exact_identified_model(ts=0.02).save(model)
    out = tmp_path / "design.json"
    status = main(["design", str(model), "--out", str(out), "--structure", "decentralized"])
    text = capsys.readouterr().out
    assert status == EXIT_TARGETS_MISSED
    assert "target(s) missed" in text and "exit status 3" in text
    assert "crossover_hz" in text or "phase_margin_deg" in text
    assert out.exists()  # the best controller found is written all the same
    assert load_controllers(out).sample_time == 0.02


def test_issue12_design_runs_at_the_model_sample_time_or_refuses(model_file, tmp_path, capsys):
    # the controllers run at the rate the identification data were taken at: a --config asking for
    # another sample time is refused with a message naming both (exit 2), before any design
    cfg = tmp_path / "ts20.json"
    cfg.write_text(json.dumps({"sample_time": 0.02}))
    assert main(["design", str(model_file), "--out", str(tmp_path / "d.json"), "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "sample_time 0.02 s differs from the model's sample time 0.004 s" in err
    assert not (tmp_path / "d.json").exists()
    from design.identification.model import IdentifiedModel
    from diagrams.commands.design import design_config

    model = IdentifiedModel.load(model_file)
    assert design_config(model).sample_time == model.sample_time == 0.004
    same = tmp_path / "same.json"
    same.write_text(json.dumps({"sample_time": 0.004, "all_joints": {"k1": 0.4}}))
    c = design_config(model, same)
    assert c.sample_time == 0.004 and all(j.k1 == 0.4 for j in c.joints)


def test_spec_command_writes_the_default_spec(tmp_path):
    p = tmp_path / "spec.json"
    assert main(["spec", "--out", str(p)]) == 0
    assert DesignSpec.load(p) == DesignSpec()
    # --spread: the spread item on at the Section V-A spread (3 kg, +/-30 %), Table II's bounds
    q = tmp_path / "spread.json"
    assert main(["spec", "--out", str(q), "--spread"]) == 0
    s = DesignSpec.load(q)
    assert s == DesignSpec().with_spread_item() and s.has_spread
    assert (s.payload_kg, s.parameter_spread) == (3.0, 0.3)
    assert (s.max_sensitivity_spread_db, s.max_complementary_spread_db) == (7.02, 8.46)
    # the cross payload goal on by default with the paper's unmodeled 1 kg (Section IV-B2);
    # --no-payload-goal turns it off
    assert DesignSpec().has_cross_payload_goal and DesignSpec() == DesignSpec().with_payload_goal()
    assert (DesignSpec().tracking_payload_kg, DesignSpec().soft_cross_payload_ratio) == (1.0, 1.5)
    r = tmp_path / "off.json"
    assert main(["spec", "--out", str(r), "--no-payload-goal", "--spread"]) == 0
    s = DesignSpec.load(r)
    assert s == DesignSpec().with_spread_item().without_payload_goal() and not s.has_cross_payload_goal
    assert s.tracking_payload_kg == 0.0


def test_verification_uses_the_rigid_model_identify_recorded(model_file, tmp_path):
    import dataclasses

    from design.identification.model import IdentifiedModel
    from diagrams.commands.design import rigid_model
    from systems.arm_parameters import ArmParameters, assist_arm

    model = IdentifiedModel.load(model_file)
    assert rigid_model(model) == assist_arm()  # nothing recorded: the built-in arm
    heavy = assist_arm().with_payload(0.7)
    recorded = dataclasses.replace(model, metadata={**model.metadata, "rigid_model": heavy.to_dict()})
    assert rigid_model(recorded) == heavy
    p = tmp_path / "arm.json"
    assist_arm().save(p)
    assert rigid_model(recorded, p) == ArmParameters.load(p)  # --arm wins


@pytest.mark.parametrize("edit, match", [
    # one identified configuration: the notch, W_Delta and the verification need a spread
    (lambda d: d.update({k: d[k][:1] for k in ("configurations", "frf_real", "frf_imag", "sigma",
                                               "configuration_parameters", "configuration_standard_errors")}),
     "1 identified configuration; the design needs at least 2"),
    # a resonance range above the Nyquist frequency (125 Hz at 4 ms) was "designed" with PM -150 deg
    (lambda d: d.update(resonance_range_hz=[[500.0, 800.0], [900.0, 1000.0]]),
     r"resonance range 1 \(500, 800\) Hz must lie in \(0, 125\) Hz"),
])
def test_issue12_design_refuses_models_it_cannot_use(model_file, tmp_path, capsys, edit, match):
    d = json.loads(model_file.read_text())
    edit(d)
    bad = tmp_path / "bad_model.json"
    bad.write_text(json.dumps(d))
    out = tmp_path / "d.json"
    assert main(["design", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad_model.json" in err and re.search(match, err), err
    assert not out.exists()


@pytest.mark.parametrize("ts", [0.004, 0.002, 0.02])
def test_feasible_specs_are_never_refused_at_the_model_sample_time(ts):
    """The refusals of ``check_spec_for_model`` are proofs: the default spec, min_decay_rate 2.5
    (the tradeoff's bounds), and each bound's own limit (a delay margin reached by a leading
    crossing at exactly crossover_hz, a settling in exactly two samples) pass; just beyond, refused."""
    from types import SimpleNamespace

    from diagrams.commands.design import check_spec_for_model, delay_margin_bound

    model = SimpleNamespace(sample_time=ts)
    base = DesignSpec(crossover_hz=min(20.0, 0.2 / ts))
    limit = delay_margin_bound(base, ts)
    assert limit == pytest.approx((1 - 65 / 360) / (base.crossover_hz * ts))
    for spec in (base, DesignSpec(min_decay_rate=2.5, crossover_hz=base.crossover_hz),
                 DesignSpec(min_decay_rate=1e6, crossover_hz=base.crossover_hz),  # deadbeat: not provably out
                 DesignSpec(delay_margin_samples=limit, crossover_hz=base.crossover_hz),
                 DesignSpec(settling_time_s=2 * ts, crossover_hz=base.crossover_hz)):
        check_spec_for_model(spec, model, "spec")
    with pytest.raises(ValueError, match=r"spec: delay_margin_samples .* exceeds"):
        check_spec_for_model(DesignSpec(delay_margin_samples=limit * 1.001, crossover_hz=base.crossover_hz),
                             model, "spec")
    with pytest.raises(ValueError, match=rf"spec: settling_time_s .* is below {2 * ts:g} s, two samples"):
        check_spec_for_model(DesignSpec(settling_time_s=1.999 * ts, crossover_hz=base.crossover_hz), model,
                             "spec")


@pytest.mark.parametrize("ts", [0.004, 0.002])
def test_a_crossover_just_below_nyquist_is_not_refused(ts):
    """``crossover_hz`` 120 Hz at 4 ms (Nyquist 125 Hz) is hard, not provably infeasible, so the
    spec check lets it through (measured: 133 s of search at load 5, then exit 4, "the preview
    H_ff synthesis failed on the structured H_fb the search found (it missed the spec ...); no
    controller was written", one line).

    The bound proposed for it, pi f_c Ts > 180 deg - phase_margin_deg ("the ZOH's half-sample
    delay eats the phase margin"), is no proof: the ZOH's lag is a lag of the plant G_d, and a
    sampled controller can give the loop any value at one frequency. For theta = w_c Ts in
    (0, pi) the FIR H(z) = a + b z^-1 with real a, b reaches any complex H(e^{j theta}) (two real
    equations, determinant -sin theta != 0), so L = G_d H can cross 0 dB at f_c with any phase,
    65 deg of margin included. (Below Nyquist pi f_c Ts < 90 deg, so that bound could not bind for
    a phase_margin_deg under 90 deg anyway.) Shown here on the ZOH double integrator, the
    compensated arm's rigid-body part."""
    from types import SimpleNamespace

    from diagrams.commands.design import check_spec_for_model

    fc = 0.48 / ts  # 96 % of Nyquist
    check_spec_for_model(DesignSpec(crossover_hz=fc), SimpleNamespace(sample_time=ts), "spec")
    theta = 2 * np.pi * fc * ts
    z = np.exp(1j * theta)
    g = ts**2 * (z + 1) / (2 * (z - 1) ** 2)  # ZOH of 1/s^2
    pm = np.deg2rad(65.0)
    want = np.exp(1j * (pm - np.pi)) / g  # |L| = 1 at f_c, arg L = -180 deg + PM
    a, b = np.linalg.solve([[1.0, np.cos(theta)], [0.0, -np.sin(theta)]], [want.real, want.imag])
    L = g * (a + b / z)
    assert abs(L) == pytest.approx(1.0, rel=1e-12)
    assert np.pi - abs(np.angle(L)) == pytest.approx(pm, rel=1e-12)


@pytest.mark.parametrize("field, value, ok", [
    ("max_sensitivity_spread_db", -0.1, False), ("max_complementary_spread_db", -0.1, False),
    ("max_sensitivity_spread_db", 0.0, True), ("max_complementary_spread_db", 0.0, True)])
def test_spread_bounds_below_0_db_are_refused_when_the_item_is_on(field, value, ok):
    # sigma_max(S) >= |det S|^(1/n) and the mean of ln|det S| is >= 0 (Bode); T(1) = I (integrator)
    from dataclasses import replace

    from diagrams.commands.design import check_spec_for_model

    model = exact_identified_model(ts=0.004)
    on = replace(DesignSpec().with_spread_item(), **{field: value})
    off = replace(DesignSpec(), **{field: value})
    check_spec_for_model(off, model, "spec.json")  # the item off: its bounds are not used
    if ok:
        check_spec_for_model(on, model, "spec.json")
    else:
        with pytest.raises(ValueError, match=f"spec.json: {field} -0.1 dB is infeasible"):
            check_spec_for_model(on, model, "spec.json")


def test_preview_synthesis_failure_after_a_failed_search_is_a_failed_run(tmp_path, capsys):
    # regression: at Ts = 20 ms with the spread item the structured search ends with unstable
    # loops, and the preview H_ff synthesis on that H_fb finds no stabilizing controller; that was
    # "error: no stabilizing H-infinity controller ... the weights ... are incompatible" with the
    # bad-input status 2, although no input was bad. Now: the run failed (4), one line that says
    # the search missed, and no controller file.
    from diagrams.cli import EXIT_RUN_FAILED

    model = tmp_path / "model_20ms.json"
    exact_identified_model(ts=0.02).save(model)
    spec = tmp_path / "spread.json"
    DesignSpec().with_spread_item().save(spec)
    out = tmp_path / "design.json"
    status = main(["design", str(model), "--out", str(out), "--structure", "decentralized",
                   "--spec", str(spec), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == EXIT_RUN_FAILED, err
    assert len(err) == 1 and "the preview H_ff synthesis failed on the structured H_fb" in err[0]
    assert "it missed the spec, search score" in err[0] and "no controller was written" in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_minimax_engine_designs_a_controller_that_meets_the_spec(model_file, tmp_path, capsys):
    """``design --engine minimax``: every target of the default spec met (exit 0 without
    --allow-missed-targets), the tuning file records the engine and its largest normalized goal
    (<= 1), and the controller file's H_fb has the exact integrator (the diagonal met the spec, so
    no cross terms were tried)."""
    out = tmp_path / "design.json"
    status = main(["design", str(model_file), "--out", str(out), "--engine", "minimax", "--quiet"])
    text = capsys.readouterr().out
    assert status == 0, text
    assert "by the minimax engine" in text
    tuning = json.loads((tmp_path / "design_tuning.json").read_text())
    assert tuning["engine"] == "minimax"
    assert tuning["worst_goal"] <= 1.0 and tuning["score"] == 0.0
    assert tuning["stages"][-1]["worst"] == pytest.approx(tuning["worst_goal"], rel=1e-12)  # the kept stage
    cf = load_controllers(out)
    assert cf.law.cross_feedback is None
    assert all(j.feedback.A[0, 0] == 1.0 for j in cf.joints)  # the exact integrator, state 0
