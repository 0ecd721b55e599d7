"""The pipeline through the files, W_Delta's overbound, the model JSON, the figures and the CLI."""

import math

import numpy as np
import pytest

from design.excitation import ExcitationPlan
from design.identification_data import read_data_folder
from design.identified_model import IdentifiedModel
from design.uncertainty import overbound_ratio
from diagrams.cli import main
from diagrams.identification_model import zoh_frequency_response
from diagrams.identification_pipeline import elastic_vector, run_identification
from diagrams.identification_plots import fig2_data, fig2_plot, uncertainty_data, uncertainty_plot
from systems.arm_parameters import assist_arm

H = math.pi / 2


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """Reduced campaign: 3 configurations, N_p = 1024, 3 realizations, 3 periods (2 discarded)."""
    folder = tmp_path_factory.mktemp("ident")
    arm = assist_arm()
    plan = ExcitationPlan(period_samples=1024, n_realizations=3, seed=17)
    model = run_identification(folder, plant_params=arm, configurations=[[0, 0], [H, 0], [-H, -H]], plan=plan,
                               n_periods=3, discard_periods=2, seed=17, max_workers=2,
                               initial_guess=elastic_vector(arm) * 1.2)
    return folder, model


def test_w_delta_overbounds_every_element_at_every_line(identified):
    _, model = identified
    for a in range(2):
        for b in range(2):
            w = model.w_delta_element(a, b)
            ratio = overbound_ratio(w, model.frequencies, model.delta_g[:, a, b])
            assert np.all(ratio >= 1.0), (a, b, ratio.min())
            assert np.all(w.poles().real < 0) and np.all(w.zeros().real < 0)
            assert len(w.poles()) <= 4
    # Delta_G is the max over the configurations of |G_0 - G_hat_i|, G_0 discretized like the data
    G0 = zoh_frequency_response(model.G0, model.frequencies, model.sample_time)
    np.testing.assert_allclose(model.delta_g, np.max(np.abs(model.frf - G0), axis=0), rtol=1e-9)


def test_model_contents(identified):
    folder, model = identified
    assert model.sample_time == 0.004
    np.testing.assert_array_equal(model.configurations, [[0, 0], [H, 0], [-H, -H]])
    assert model.frf.shape == (3, model.frequencies.size, 2, 2)
    np.testing.assert_allclose(model.stiffness, [699.7, 645.0], rtol=0.05)
    # first resonance near 6 Hz, second within 13-30 Hz (Section III-C-2)
    assert 5.0 < model.resonance_range_hz[0, 0] <= model.resonance_range_hz[0, 1] < 7.0
    assert 13.0 < model.resonance_range_hz[1, 0] <= model.resonance_range_hz[1, 1] < 30.0
    assert model.G0.isctime(strict=True) and model.G0.nstates == 8
    assert model.metadata["noise_seed"] == 17
    assert len(read_data_folder(folder).experiments) == 3 * 3 * 2


def test_model_json_round_trip_is_exact(identified, tmp_path):
    _, model = identified
    model.save(tmp_path / "model.json")
    back = IdentifiedModel.load(tmp_path / "model.json")
    for name in ("configurations", "stiffness", "link_friction", "motor_friction", "stiffness_se",
                 "link_friction_se", "motor_friction_se", "frequencies", "frf", "sigma", "delta_g",
                 "resonance_range_hz", "configuration_parameters", "configuration_standard_errors"):
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name), err_msg=name)
    for x in "ABCD":
        np.testing.assert_array_equal(getattr(back.G0, x), getattr(model.G0, x))
    w = 2j * np.pi * model.frequencies
    for a in range(2):
        for b in range(2):
            np.testing.assert_array_equal(back.w_delta[a][b](w), model.w_delta[a][b](w))
    assert back.metadata == model.metadata


def test_figures(identified, tmp_path):
    _, model = identified
    d = fig2_data(model, n_grid=100)
    assert d.frf_db.shape == model.frf.shape and d.model_db.shape == (100, 2, 2)
    # the fitted G_0 passes through the nominal FRF: diagonal within 1 dB at 95 % of the lines
    G0 = zoh_frequency_response(model.G0, model.frequencies, model.sample_time)
    err_db = np.abs(20 * np.log10(np.abs(model.frf[0] / G0)))
    assert np.quantile(err_db[:, 0, 0], 0.95) < 1.0 and np.quantile(err_db[:, 1, 1], 0.95) < 1.0
    fig = fig2_plot(d)
    fig.savefig(tmp_path / "fig2.png")
    assert len(fig.axes) == 4
    u = uncertainty_data(model, n_grid=100)
    assert np.all(u.w_delta_db.max(axis=0) >= u.delta_db.max(axis=0))
    uncertainty_plot(u).savefig(tmp_path / "w_delta.png")
    assert (tmp_path / "fig2.png").stat().st_size > 10_000


def test_cli_excite_experiment_identify(tmp_path, capsys):
    arm_json = tmp_path / "arm.json"
    assert main(["arm", "--out", str(arm_json)]) == 0
    common = ["--configurations", "nominal", "--realizations", "2", "--period-samples", "1024",
              "--periods", "3", "--discard-periods", "2", "--seed", "4"]
    assert main(["excite", "--out", str(tmp_path / "refs"), *common]) == 0
    refs = read_data_folder(tmp_path / "refs")
    assert refs.manifest.content == "references" and len(refs.experiments) == 4
    assert "crest factors" in capsys.readouterr().out
    assert main(["experiment", "--out", str(tmp_path / "data"), "--workers", "1", *common]) == 0
    data = read_data_folder(tmp_path / "data")
    # the robot plays exactly the references excite wrote
    for e_ref, e in zip(refs.experiments, data.experiments, strict=True):
        np.testing.assert_array_equal(e_ref.r, e.r)
    out = tmp_path / "model.json"
    assert main(["identify", str(tmp_path / "data"), "--out", str(out), "--arm", str(arm_json),
                 "--start-scale", "1.2"]) == 0
    model = IdentifiedModel.load(out)
    np.testing.assert_allclose(model.stiffness, [699.7, 645.0], rtol=0.05)
    assert "K = " in capsys.readouterr().out
    # a bad arm file is reported, not a traceback
    arm_json.write_text('{"format": "elastic-hinf/arm-parameters", "version": 1}')
    assert main(["identify", str(tmp_path / "data"), "--out", str(out), "--arm", str(arm_json)]) == 2
    assert "missing fields" in capsys.readouterr().err
    # identify refuses a reference-only folder
    assert main(["identify", str(tmp_path / "refs"), "--out", str(out)]) == 2
