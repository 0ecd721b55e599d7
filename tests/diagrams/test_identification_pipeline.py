"""The pipeline through the files, W_Delta's routes and overbounds, the model JSON, the figures, the CLI."""

import math

import numpy as np
import pytest

from design.analysis.lti import freqresp
from design.identification.data import read_data_folder
from design.identification.excitation import ExcitationPlan
from design.identification.model import W_DELTA_SOURCE, IdentifiedModel
from design.identification.uncertainty import (
    SPREAD_FLOOR,
    coverage_factor,
    fit_bound,
    hold_gain,
    overbound_ratio,
)
from diagrams.cli import main
from diagrams.commands import design as design_command
from diagrams.identification.model import CompensatedArmModel, elastic_vector, zoh_frequency_response
from diagrams.identification.pipeline import run_identification
from diagrams.identification.plots import fig2_data, fig2_plot, uncertainty_data, uncertainty_plot
from diagrams.reproduce import design_bounds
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


def test_frf_based_w_delta_overbounds_every_element_at_every_line(identified):
    _, model = identified
    for a in range(2):
        for b in range(2):
            w = model.w_delta_frf[a][b]
            ratio = overbound_ratio(w, model.frequencies, model.delta_g_frf[:, a, b])
            assert np.all(ratio >= 1.0), (a, b, ratio.min())
            assert np.all(w.poles().real < 0) and np.all(w.zeros().real < 0)
            assert len(w.poles()) <= 4
    # Delta_G is the max over the configurations of |G_0 - G_hat_i|, G_0 discretized like the data
    G0 = zoh_frequency_response(model.G0, model.frequencies, model.sample_time)
    np.testing.assert_allclose(model.delta_g_frf, np.max(np.abs(model.frf - G0), axis=0), rtol=1e-9)


def _parametric_models(model):
    """Each configuration's grey-box model, linearized here (not through diagrams.design_inputs)."""
    cm = CompensatedArmModel(assist_arm(), model.frequencies, model.sample_time)
    return [cm.continuous(p.ravel(), q) for p, q in zip(model.configuration_parameters, model.configurations,
                                                       strict=True)]


def _mag(tf, f_hz):
    return np.abs(freqresp(tf, 2 * np.pi * np.asarray(f_hz)))[0, 0]


def test_w_delta_is_the_bound_of_the_parametric_spread(identified):
    _, model = identified
    assert model.metadata["w_delta_source"] == W_DELTA_SOURCE
    f = model.spread_frequencies
    assert f[0] == pytest.approx(0.05) and f[-1] == pytest.approx(100.0) and f.size >= 400
    w = 2 * np.pi * f
    models = _parametric_models(model)
    G0 = np.moveaxis(freqresp(models[0], w), 2, 0)
    spread = np.max([np.abs(np.moveaxis(freqresp(m, w), 2, 0) - G0) for m in models], axis=0)
    # the stored spread is this one (same linearization, another code path): to round-off
    np.testing.assert_allclose(model.delta_g_spread, spread, rtol=1e-9, atol=1e-15)
    raised = model.metadata["w_delta_raised_by_frf"]
    for a in range(2):
        for b in range(2):
            w_par = fit_bound(f, np.maximum(spread[:, a, b], SPREAD_FLOOR * np.abs(G0[:, a, b])))
            ratio = _mag(model.w_delta[a][b], f) / _mag(w_par, f)
            if raised[a][b]:  # raised by a factor >= 1 where the FRF needs more
                assert ratio.min() >= 1.0 - 1e-9, (a, b)
            else:  # exactly the parametric bound (the fit is deterministic): 1e-9 relative
                np.testing.assert_allclose(ratio, 1.0, rtol=1e-9, err_msg=f"{a}{b}")
    # on this campaign the noise-subtracted FRF deviation stays below the parametric bound
    assert raised == [[False, False], [False, False]]


def test_w_delta_bounds_every_configurations_parametric_model_on_a_dense_grid(identified):
    _, model = identified
    f = np.geomspace(0.05, 100.0, 5000)  # 12x denser than the bound's own grid
    w = 2 * np.pi * f
    models = _parametric_models(model)
    G0 = freqresp(models[0], w)
    for m in models[1:]:
        dev = np.abs(freqresp(m, w) - G0)
        for a in range(2):
            for b in range(2):
                ratio = _mag(model.w_delta[a][b], f) / dev[a, b]
                # >= 1 at the bound's grid points (0.01 % margin); between them the spread can
                # peak a little higher: measured min 0.993 (element 21), tolerance 2 %
                assert ratio.min() >= 0.98, (a, b, ratio.min())


def test_w_delta_covers_the_noise_subtracted_frf_deviation(identified):
    _, model = identified
    md = model.metadata
    c = np.array(md["noise_coverage"])
    assert c == pytest.approx(coverage_factor(3))  # 3 realizations: c = 5.13
    G0 = zoh_frequency_response(model.G0, model.frequencies, model.sample_time)
    net = np.max(np.maximum(np.abs(model.frf - G0) - c[:, None, None, None] * model.sigma, 0.0), axis=0)
    np.testing.assert_allclose(model.delta_g_frf_noise_subtracted, net, rtol=1e-9, atol=1e-18)
    held = hold_gain(model.frequencies, model.sample_time)
    for a in range(2):
        for b in range(2):
            assert np.all(_mag(model.w_delta[a][b], model.frequencies) * held >= net[:, a, b])
    # the recorded ratios: bands 0.5-10, 10-30, 30-50 Hz, n x n each, finite and >= 0
    (lo1, hi1), (lo2, hi2), (lo3, hi3) = md["frf_bands_hz"]  # first and last line of each band
    assert lo1 == model.frequencies[0] and hi3 == model.frequencies[-1]
    assert hi1 < 10 <= lo2 and hi2 < 30 <= lo3
    for key in ("frf_to_spread", "frf_to_w_parametric"):
        r = np.array(md[key])
        assert r.shape == (3, 2, 2) and np.all(np.isfinite(r)) and np.all(r >= 0), key
    assert np.max(md["frf_to_w_parametric"]) <= 1.0  # nothing raised (see above)


def test_design_command_and_reproduce_use_the_same_w_delta(identified, tmp_path, monkeypatch):
    _, model = identified
    path = tmp_path / "model.json"
    model.save(path)
    seen = {}

    class Stop(Exception):
        pass

    def capture(G0, w_delta, *args, **kwargs):
        seen["w_delta"] = w_delta
        raise Stop

    monkeypatch.setattr(design_command, "design_controllers", capture)
    monkeypatch.setenv("ELASTIC_HINF_TRACEBACK", "1")  # Stop propagates (not a one-line internal error)
    with pytest.raises(Stop):
        main(["design", str(path), "--out", str(tmp_path / "design.json"), "--feedback", "four-block"])
    w_repro, w_frf = design_bounds(IdentifiedModel.load(path))
    s = 2j * np.pi * np.geomspace(0.05, 125.0, 50)
    for a in range(2):
        for b in range(2):
            np.testing.assert_array_equal(seen["w_delta"][a][b](s), w_repro[a][b](s))
            np.testing.assert_array_equal(w_repro[a][b](s), model.w_delta[a][b](s))
            np.testing.assert_array_equal(w_frf[a][b](s), model.w_delta_frf[a][b](s))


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
                 "link_friction_se", "motor_friction_se", "frequencies", "frf", "sigma", "delta_g_frf",
                 "resonance_range_hz", "configuration_parameters", "configuration_standard_errors",
                 "spread_frequencies", "delta_g_spread", "delta_g_frf_noise_subtracted"):
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name), err_msg=name)
    for x in "ABCD":
        np.testing.assert_array_equal(getattr(back.G0, x), getattr(model.G0, x))
    w = 2j * np.pi * model.frequencies
    for a in range(2):
        for b in range(2):
            np.testing.assert_array_equal(back.w_delta[a][b](w), model.w_delta[a][b](w))
            np.testing.assert_array_equal(back.w_delta_frf[a][b](w), model.w_delta_frf[a][b](w))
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
    assert np.all(u.w_delta_frf_db.max(axis=0) >= u.delta_frf_db.max(axis=0))
    assert np.all(u.w_delta_db.max(axis=0) >= u.spread_db.max(axis=0))
    assert u.model_frequencies[0] == pytest.approx(0.05) and u.model_frequencies[-1] == pytest.approx(100.0)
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
    assert main(["identify", str(tmp_path / "data"), "--out", str(out), "--arm", str(arm_json),
                 "--force"]) == 2
    assert "missing fields" in capsys.readouterr().err
    # identify refuses a reference-only folder
    assert main(["identify", str(tmp_path / "refs"), "--out", str(out)]) == 2
